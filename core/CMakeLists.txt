vvc_add_library(core
  SOURCES src/append_file.cpp src/atomic_file.cpp src/blas_threads.cpp src/binary_record.cpp src/dir_lock.cpp src/error.cpp src/owned_files.cpp src/provenance.cpp src/thread_pool.cpp src/replay_buffer.cpp
  DEPS Threads::Threads ${CMAKE_DL_LIBS})

# What built this copy (core/provenance.h): the commit, refreshed at every build.
set(vvc_build_info_h ${CMAKE_CURRENT_BINARY_DIR}/generated/vvc/core/build_info.h)
add_custom_target(vvc_build_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${vvc_build_info_h}
          -DPROJECT_VERSION=${PROJECT_VERSION} -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}
          "-DCOMPILER=${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}"
          -P ${PROJECT_SOURCE_DIR}/cmake/build_info.cmake
  BYPRODUCTS ${vvc_build_info_h}
  COMMENT "" VERBATIM)
add_dependencies(vvc_core vvc_build_info)
target_include_directories(vvc_core PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
