# millsim_pbm: the population-balance library (size grid, rate laws, breakage distributions,
# CVODE integration of Eq. 1, reference solutions, PSD outputs). Never reads or writes files.
# The only target of the project that links SUNDIALS.
add_library(millsim_pbm
  grid.cpp rates.cpp breakage.cpp model.cpp solver.cpp reference.cpp psd.cpp)
millsim_target_defaults(millsim_pbm)
target_link_libraries(millsim_pbm
  PUBLIC Eigen3::Eigen
  PRIVATE SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense)
