# report: a Python script on Debian's python3-matplotlib and python3-yaml
# (scripts/setup.sh), run by /usr/bin/python3 explicitly (another python3 on
# the PATH may lack them). Installed as <build>/bin/report.
set(VVC_REPORT_PYTHON /usr/bin/python3)
execute_process(COMMAND ${VVC_REPORT_PYTHON} -c "import matplotlib, yaml"
                RESULT_VARIABLE vvc_report_python_ok OUTPUT_QUIET ERROR_QUIET)
if(NOT vvc_report_python_ok EQUAL 0)
  message(FATAL_ERROR "report needs ${VVC_REPORT_PYTHON} with matplotlib and yaml; run scripts/setup.sh "
                      "(Debian packages python3-matplotlib, python3-yaml)")
endif()
set(VVC_REPORT_OUT ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/report)
add_custom_command(OUTPUT ${VVC_REPORT_OUT}
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/report.py ${VVC_REPORT_OUT}
  COMMAND chmod 755 ${VVC_REPORT_OUT}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/report.py
  COMMENT "report: installing the report script as bin/report")
add_custom_target(report ALL DEPENDS ${VVC_REPORT_OUT})
