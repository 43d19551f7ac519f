# trolley::cli — what every program's front end shares: CLI11 with the project's conventions
# (help layout, usage errors exit 2 with the reason on stderr) and the terminal progress bar.
# A leaf: it includes nothing of the project, so trolleyd (daq/), trolley-process (processing/)
# and the tools may all use it without an include against the layering.
trolley_library(cli
  SOURCES cli.cpp progress.cpp
  DEPS CLI11::CLI11)
