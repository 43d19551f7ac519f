# trolley::geometry — alignment elements (lines, arcs, clothoids), stationing, vertical and cant
# profiles. Pure C++ (no Linux headers); used by trolley-sim and processing.
trolley_library(geometry SOURCES alignment.cpp)
