# trolley::filters — reconstruction (4.1)-(4.2), MAD blunder labels (5.2)-(5.4), polynomial FIR
# filters with derivatives (5.5)-(5.17), local polynomials, synchronisation (5.18).
trolley_library(filters SOURCES filters.cpp noise.cpp DEPS Eigen3::Eigen)
