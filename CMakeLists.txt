cmake_minimum_required(VERSION 3.22)
# Debian's VTK 9.1 config needs the C language enabled.
project(facework VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(FACEWORK_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(FACEWORK_BUILD_TESTS "Build the GoogleTest suites" ON)
option(FACEWORK_BUILD_BENCH "Build the benchmark programs in bench/" ON)
option(FACEWORK_FUZZ "Build the libFuzzer targets of fuzz/ (clang; see fuzz/run.sh)" OFF)

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
include(FaceworkHelpers)

# Third-party dependencies: Debian 12 packages only (scripts/setup.sh installs them).
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d aruco)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)

# Where the shared reference data lives (tests skip with a message when it is absent).
set(FACEWORK_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the shared reference data (C3D files, face meshes)")

if(FACEWORK_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
endif()

# The module dependency layers, written once. Each folder builds facework_<folder>
# (alias facework::<folder>) and may only use the folders to its left:
#
#   core -> segmentation -> {capture, hmm} -> fitting -> samples -> cli
#
# core: value types (time base, trajectories, cameras, errors, jobs);
# segmentation: tiers and label formats; capture: sessions, calibration, beads;
# hmm: trajectory HMMs and phasing; fitting: face models; samples: the
# virtual speaker; cli: the facework command. Only gui/ (to come) sees Qt/VTK.
add_subdirectory(core)
add_subdirectory(segmentation)
add_subdirectory(capture)
add_subdirectory(hmm)
add_subdirectory(fitting)
add_subdirectory(samples)
add_subdirectory(cli)
if(FACEWORK_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(FACEWORK_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(FACEWORK_FUZZ)
  add_subdirectory(fuzz)
endif()
