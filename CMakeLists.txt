cmake_minimum_required(VERSION 3.22)
project(glint LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(GLINT_BUILD_TESTS "Build the test suite" ON)
option(GLINT_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
# Where ../shared/data lives; tests that need it skip with a message when it is absent.
set(GLINT_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Shared real test data")

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(GLINT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d mcc)  # mcc: core/calib's ColorChecker
find_package(ZLIB REQUIRED)  # reading .npz depth maps (core/sim/depth_relief)
find_package(OpenMesh REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Ceres REQUIRED)  # only the bench-ceres comparison links it

include(cmake/glint.cmake)

add_subdirectory(core)
add_subdirectory(proto)
add_subdirectory(server)

if(GLINT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
