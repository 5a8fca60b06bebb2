# One GoogleTest executable per module, each in its own folder (tests/<module>/CMakeLists.txt).
# Tests that take more than a few seconds carry the CTest label "long" and are excluded by the
# default test command (ctest -LE long).
foreach(sub pbm dem coupling apps)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
