# trolley::estimation — the 13-state absolute model (5.43)-(5.78): EKF forward and backward
# filters, two-filter smoother (5.41)-(5.42) and RTS smoother.
trolley_library(estimation SOURCES absolute_model.cpp wrong_fix.cpp DEPS Eigen3::Eigen)
