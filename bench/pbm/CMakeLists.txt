# pbm_accuracy: CVODE error against the matrix exponential and wall time, for N = 20, 60, 200
# and rtol 1e-3 .. 1e-11, beside the cost of the matrix exponential and of Reid's formula.
# Run: build/bench/pbm/pbm_accuracy   (table + CSV on stdout; see docs/accuracy.md)
add_executable(pbm_accuracy pbm_accuracy.cpp)
millsim_target_defaults(pbm_accuracy)
target_link_libraries(pbm_accuracy PRIVATE millsim_pbm)
