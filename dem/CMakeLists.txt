# millsim_dem: the DEM engine (no file I/O). See docs/ARCHITECTURE.md, section "dem".
# The step path is one translation unit, step/step_loop.cpp, which includes its parts
# (step/*.hpp): see its opening.
add_library(millsim_dem
  scene.cpp
  simulation.cpp
  insertion.cpp
  step/step_loop.cpp
  partition.cpp
  events.cpp
  ledger.cpp
  state.cpp
  run.cpp
)
millsim_target_defaults(millsim_dem)
target_link_libraries(millsim_dem PUBLIC OpenMP::OpenMP_CXX)
