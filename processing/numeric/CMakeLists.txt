# trolley::numeric — small numeric helpers every processing module shares: pi, the two angle
# wrappings, median step, running median, linear interpolation, strided local polynomials.
trolley_library(numeric SOURCES numeric.cpp DEPS Eigen3::Eigen)
