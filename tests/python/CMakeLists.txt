# The Python package's tests (Debian's python3-pytest), one CTest test per
# file so that `ctest -j` runs them side by side. They import the package from
# <build>/python and read the reference data in ${VVC_SHARED_DATA}.
execute_process(COMMAND ${VVC_PYTHON} -c "import pytest"
                RESULT_VARIABLE vvc_pytest_ok OUTPUT_QUIET ERROR_QUIET)
if(NOT vvc_pytest_ok EQUAL 0)
  message(FATAL_ERROR "the Python tests need pytest for ${VVC_PYTHON}; run scripts/setup.sh "
                      "(Debian package python3-pytest) or configure with -DVVC_BUILD_PYTHON=OFF")
endif()
file(GLOB VVC_PYTHON_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
foreach(test_file ${VVC_PYTHON_TESTS})
  get_filename_component(name ${test_file} NAME_WE)
  add_test(NAME python_${name}
           COMMAND ${VVC_PYTHON} -m pytest -q -p no:cacheprovider ${test_file}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(python_${name} PROPERTIES LABELS python TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${VVC_PYTHON_DIR};VVC_SHARED_DATA=${VVC_SHARED_DATA};VVC_SOURCE_DIR=${PROJECT_SOURCE_DIR};VVC_BIN_DIR=${CMAKE_RUNTIME_OUTPUT_DIRECTORY};PYTHONDONTWRITEBYTECODE=1")
endforeach()
