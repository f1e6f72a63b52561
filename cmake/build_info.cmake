# Writes build_info.h (cmake/build_info.h.in) with the source tree's commit,
# at every build (core/CMakeLists.txt's vvc_build_info target); the file
# changes, and what includes it rebuilds, only when the commit does.
# In: SOURCE_DIR, OUTPUT, PROJECT_VERSION, CMAKE_BUILD_TYPE, COMPILER.
set(VVC_GIT_COMMIT unknown)
find_package(Git QUIET)
if(GIT_FOUND AND EXISTS ${SOURCE_DIR}/.git)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short=12 HEAD WORKING_DIRECTORY ${SOURCE_DIR}
                  OUTPUT_VARIABLE commit OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE rc)
  if(rc EQUAL 0)
    execute_process(COMMAND ${GIT_EXECUTABLE} status --porcelain --untracked-files=no
                    WORKING_DIRECTORY ${SOURCE_DIR} OUTPUT_VARIABLE dirty ERROR_QUIET)
    set(VVC_GIT_COMMIT ${commit})
    if(NOT dirty STREQUAL "")
      set(VVC_GIT_COMMIT ${commit}-dirty)
    endif()
  endif()
endif()
set(CMAKE_CXX_COMPILER_ID_AND_VERSION ${COMPILER})
configure_file(${SOURCE_DIR}/cmake/build_info.h.in ${OUTPUT})
