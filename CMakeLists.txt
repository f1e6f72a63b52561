cmake_minimum_required(VERSION 3.25)
project(vvc VERSION 0.1.0 LANGUAGES C CXX)

# Reproduction and extension of "Reducing Action Space: Reference-Model-Assisted
# Deep Reinforcement Learning for Inverter-based Volt-Var Control".
# All dependencies come from Debian packages (scripts/setup.sh); nothing is
# downloaded at configure or build time, and a missing dependency is an error.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(VVC_BUILD_TESTS "Build the unit tests" ON)
option(VVC_BUILD_BENCH "Build the bench app (Google Benchmark)" ON)
option(VVC_WITH_TORCH "Build the LibTorch learners and the trainer" ON)
option(VVC_BUILD_PYTHON "Build the Python package vvc (pybind11) into <build>/python" ON)
set(VVC_SANITIZER "" CACHE STRING "Sanitizer build: '', address, thread")
option(VVC_FUZZ "Build the libFuzzer harnesses (clang only; see scripts/fuzz.sh)" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
# Installed programs find the installed libraries (lib/ beside bin/).
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
include(VvcHelpers)
include(VvcDependencies)

# A fuzzing build instruments the libraries too (libFuzzer's coverage and the
# sanitizers), not only the harnesses: otherwise the fuzzer is blind to the
# readers it feeds.
if(VVC_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(core)
add_subdirectory(grid)
add_subdirectory(opf)
add_subdirectory(agents)  # the LibTorch learners only with VVC_WITH_TORCH
add_subdirectory(experiment)  # the experiment as a library (its LibTorch part only with VVC_WITH_TORCH)
add_subdirectory(apps)
if(VVC_BUILD_PYTHON)
  if(NOT VVC_WITH_TORCH OR NOT VVC_SANITIZER STREQUAL "")
    message(FATAL_ERROR "VVC_BUILD_PYTHON needs VVC_WITH_TORCH (vvc.train) and no VVC_SANITIZER (python3 "
                        "cannot load a sanitized module); configure with -DVVC_BUILD_PYTHON=OFF")
  endif()
  add_subdirectory(python)  # the Python package vvc (docs/PYTHON.md)
endif()

# The installable package: `cmake --install <build> --prefix <dir>` puts the
# libraries, their headers, the programs (the OPF worker among them) and an
# exported CMake package there; find_package(vvc CONFIG) gives vvc::core,
# vvc::grid, vvc::opf, vvc::agents, vvc::experiment, ... (examples/cpp).
include(CMakePackageConfigHelpers)
install(EXPORT vvcTargets NAMESPACE vvc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vvc)
configure_package_config_file(cmake/vvcConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/vvcConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vvc)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/vvcConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/vvcConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/vvcConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vvc)

if(VVC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(VVC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "VVC_FUZZ needs clang (libFuzzer): CC=clang CXX=clang++")
  endif()
  add_subdirectory(tests/fuzz)
endif()
