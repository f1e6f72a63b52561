# Every required dependency fails loudly when missing: no silent fallbacks.
# Install them with scripts/setup.sh (Debian packages).

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)

# SuiteSparse KLU (Debian ships no CMake config for it).
find_path(KLU_INCLUDE_DIR klu.h PATH_SUFFIXES suitesparse)
find_library(KLU_LIBRARY klu)
find_library(AMD_LIBRARY amd)
find_library(COLAMD_LIBRARY colamd)
find_library(BTF_LIBRARY btf)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig)
foreach(var KLU_INCLUDE_DIR KLU_LIBRARY AMD_LIBRARY COLAMD_LIBRARY BTF_LIBRARY
            SUITESPARSECONFIG_LIBRARY)
  if(NOT ${var})
    message(FATAL_ERROR "SuiteSparse KLU not found (${var}); run scripts/setup.sh "
                        "(Debian package libsuitesparse-dev)")
  endif()
endforeach()
add_library(vvc_klu INTERFACE)
add_library(SuiteSparse::KLU ALIAS vvc_klu)
target_include_directories(vvc_klu SYSTEM INTERFACE ${KLU_INCLUDE_DIR})
target_link_libraries(vvc_klu INTERFACE ${KLU_LIBRARY} ${AMD_LIBRARY} ${COLAMD_LIBRARY}
                                        ${BTF_LIBRARY} ${SUITESPARSECONFIG_LIBRARY})

# Ipopt 3.11 (Debian coinor-libipopt-dev, sequential MUMPS).
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)

find_package(yaml-cpp REQUIRED)

if(VVC_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  # The checkout's sibling folder "shared" (as CI lays it out).
  get_filename_component(VVC_PARENT_DIR "${PROJECT_SOURCE_DIR}" DIRECTORY)
  set(VVC_SHARED_DATA "${VVC_PARENT_DIR}/shared/data" CACHE PATH
      "Reference data for tests (read-only; the product never needs it)")
endif()
if(VVC_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()
if(VVC_WITH_TORCH)
  find_package(Torch REQUIRED)
  # oneDNN (Debian libdnnl-dev; the library LibTorch itself loads): the
  # learners' float32 GEMMs (agents/include/vvc/agents/linear.h).
  find_path(DNNL_INCLUDE_DIR oneapi/dnnl/dnnl.h)
  find_library(DNNL_LIBRARY dnnl)
  if(NOT DNNL_INCLUDE_DIR OR NOT DNNL_LIBRARY)
    message(FATAL_ERROR "oneDNN not found; run scripts/setup.sh (Debian package libdnnl-dev)")
  endif()
  add_library(vvc_dnnl INTERFACE)
  add_library(oneDNN::dnnl ALIAS vvc_dnnl)
  target_include_directories(vvc_dnnl SYSTEM INTERFACE ${DNNL_INCLUDE_DIR})
  target_link_libraries(vvc_dnnl INTERFACE ${DNNL_LIBRARY})
endif()

if(VVC_SANITIZER STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(VVC_SANITIZER STREQUAL "thread")
  add_compile_options(-fsanitize=thread)
  add_link_options(-fsanitize=thread)
elseif(NOT VVC_SANITIZER STREQUAL "")
  message(FATAL_ERROR "VVC_SANITIZER must be '', address or thread, not '${VVC_SANITIZER}'")
endif()
