# Helpers shared by every library, app and test of the project.

# Warnings for project targets (not for third-party headers).
function(vvc_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow
                                           -Wnon-virtual-dtor -Wno-unused-parameter)
endfunction()

# vvc_add_library(<name> SOURCES ... DEPS ...): builds the shared library
# vvc_<name>, aliased vvc::<name> (the name an installed package exports it
# under, cmake/vvcConfig.cmake.in), with public headers in <dir>/include.
# Installed with its headers (cmake --install).
function(vvc_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(vvc_${name} SHARED ${ARG_SOURCES})
  add_library(vvc::${name} ALIAS vvc_${name})
  target_include_directories(vvc_${name} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(vvc_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_target_properties(vvc_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME ${name})
  vvc_set_warnings(vvc_${name})
  install(TARGETS vvc_${name} EXPORT vvcTargets
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/include)
    install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  endif()
endfunction()

# vvc_add_app(<name> SOURCES ... DEPS ...): an executable in build/bin,
# installed into <prefix>/bin.
function(vvc_add_app name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  vvc_set_warnings(${name})
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endfunction()

# vvc_add_test(<name> SOURCES ... DEPS ... [LABELS ...]): a GoogleTest binary
# registered with CTest. Tests run from the source tree's tests/ folder so they
# can reach the reference data as ${VVC_SHARED_DATA}.
function(vvc_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
  target_compile_definitions(${name} PRIVATE
    VVC_SHARED_DATA="${VVC_SHARED_DATA}" VVC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    VVC_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  vvc_set_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120
                       PROPERTIES LABELS "${ARG_LABELS}")
endfunction()
