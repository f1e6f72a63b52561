vvc_add_library(core
  SOURCES src/append_file.cpp src/atomic_file.cpp src/blas_threads.cpp src/binary_record.cpp src/dir_lock.cpp src/error.cpp src/owned_files.cpp src/provenance.cpp src/thread_pool.cpp src/replay_buffer.cpp
  DEPS Threads::Threads ${CMAKE_DL_LIBS})

# What built this copy (core/provenance.h): the commit at configure time.
find_package(Git QUIET)
set(VVC_GIT_COMMIT unknown)
if(GIT_FOUND AND EXISTS ${PROJECT_SOURCE_DIR}/.git)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short=12 HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                  OUTPUT_VARIABLE vvc_commit OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE vvc_git_rc)
  if(vvc_git_rc EQUAL 0)
    execute_process(COMMAND ${GIT_EXECUTABLE} status --porcelain --untracked-files=no
                    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE vvc_dirty ERROR_QUIET)
    set(VVC_GIT_COMMIT ${vvc_commit})
    if(NOT vvc_dirty STREQUAL "")
      set(VVC_GIT_COMMIT ${vvc_commit}-dirty)
    endif()
  endif()
endif()
configure_file(${PROJECT_SOURCE_DIR}/cmake/build_info.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/vvc/core/build_info.h)
target_include_directories(vvc_core PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
