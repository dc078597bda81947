# glint_add_library(NAME SRCS ... PUBLIC_DEPS ... PRIVATE_DEPS ...)
# One target per module; include paths are rooted at the repository so that
# headers are included as "core/fit/fitter.h".
function(glint_add_library name)
  cmake_parse_arguments(ARG "" "" "SRCS;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} ${ARG_SRCS})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
endfunction()

# glint_add_test(NAME SRCS ... DEPS ...): one gtest executable, registered with ctest;
# its tests carry the executable's name as a label (ctest -L '^mesh_io_test$').
function(glint_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SRCS;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SRCS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} glint_test_support GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "GLINT_SHARED_DATA_DIR=${GLINT_SHARED_DATA_DIR}" LABELS "${name}")
endfunction()
