# The Python package `vvc` (docs/PYTHON.md): the extension module vvc._vvc
# (pybind11, Debian's pybind11-dev) over the grid, OPF and agents libraries
# and the trainer's run, and the package's pure-Python part (spaces, the
# Gymnasium-style environments), laid out in <build>/python/vvc so that
# PYTHONPATH=<build>/python finds it.
#
# Built for Debian's /usr/bin/python3 (the one with python3-numpy; another
# python3 on the PATH, e.g. pyenv's, may lack numpy), as the report script.
set(VVC_PYTHON /usr/bin/python3 CACHE FILEPATH "Python interpreter the package is built for")
set(Python_EXECUTABLE ${VVC_PYTHON})
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(COMMAND ${Python_EXECUTABLE} -c "import numpy"
                RESULT_VARIABLE vvc_numpy_ok OUTPUT_QUIET ERROR_QUIET)
if(NOT vvc_numpy_ok EQUAL 0)
  message(FATAL_ERROR "the Python package needs numpy for ${Python_EXECUTABLE}; run scripts/setup.sh "
                      "(Debian package python3-numpy) or configure with -DVVC_BUILD_PYTHON=OFF")
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG)
if(NOT pybind11_FOUND)
  message(FATAL_ERROR "pybind11 not found; run scripts/setup.sh (Debian package pybind11-dev) "
                      "or configure with -DVVC_BUILD_PYTHON=OFF")
endif()

set(VVC_PYTHON_DIR ${CMAKE_BINARY_DIR}/python CACHE INTERNAL "The Python package's folder (PYTHONPATH)")

# The bindings reach the experiment library and the doors' shared code
# (apps/common: the configuration loader, run hooks); none includes LibTorch's headers.
pybind11_add_module(vvc_python MODULE NO_EXTRAS
  src/module.cpp src/bind_grid.cpp src/bind_opf.cpp src/bind_env.cpp src/bind_train.cpp)
target_include_directories(vvc_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(vvc_python PRIVATE vvc_app_common vvc::experiment vvc::agents vvc::agents_options vvc::opf
                                         vvc::grid vvc::core ${CMAKE_DL_LIBS})
set_target_properties(vvc_python PROPERTIES OUTPUT_NAME _vvc LIBRARY_OUTPUT_DIRECTORY ${VVC_PYTHON_DIR}/vvc)
vvc_set_warnings(vvc_python)
# The reference cache's worker program (jobs > 1) is found in this build's bin.
add_dependencies(vvc_python vvc_opf_worker)

# The pure-Python files, copied beside the module.
set(VVC_PYTHON_SOURCES __init__.py _names.py spaces.py grid.py envs.py sb3.py training.py)
set(vvc_python_copies "")
foreach(f ${VVC_PYTHON_SOURCES})
  add_custom_command(OUTPUT ${VVC_PYTHON_DIR}/vvc/${f}
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/vvc/${f} ${VVC_PYTHON_DIR}/vvc/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/vvc/${f})
  list(APPEND vvc_python_copies ${VVC_PYTHON_DIR}/vvc/${f})
endforeach()
add_custom_target(vvc_python_files ALL DEPENDS ${vvc_python_copies})
add_dependencies(vvc_python vvc_python_files)
target_compile_definitions(vvc_python PRIVATE VVC_VERSION="${PROJECT_VERSION}")
