# Benchmarks: never run by ctest. Each one is reproduced by a single command documented in
# docs/accuracy.md or docs/performance.md.
foreach(sub pbm dem coupling)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
