# The command-line conventions of trolleyctl, trolley-log, trolley-sim and trolley-process
# (config/cli/cli.hpp): --help exits 0 on the program and every subcommand, a usage error exits 2 with
# the reason on stderr; the progress bar stays off when stderr is not a terminal.
trolley_test(test_cli_conventions SOURCES test_cli_conventions.cpp DEPS trolley::cli LABELS integration TIMEOUT 300)
add_dependencies(test_cli_conventions trolleyctl trolley-log trolley-sim trolley-process)
