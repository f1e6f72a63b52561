# report: a Python script on Debian's python3-matplotlib (scripts/setup.sh)
# and the vvc package (it reads run directories through vvc's reader), run by
# /usr/bin/python3 explicitly (another python3 on the PATH may lack them).
# Installed as <build>/bin/report, beside <build>/python.
set(VVC_REPORT_PYTHON /usr/bin/python3)
execute_process(COMMAND ${VVC_REPORT_PYTHON} -c "import matplotlib"
                RESULT_VARIABLE vvc_report_python_ok OUTPUT_QUIET ERROR_QUIET)
if(NOT vvc_report_python_ok EQUAL 0)
  message(FATAL_ERROR "report needs ${VVC_REPORT_PYTHON} with matplotlib; run scripts/setup.sh "
                      "(Debian package python3-matplotlib)")
endif()
set(VVC_REPORT_OUT ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/report)
add_custom_command(OUTPUT ${VVC_REPORT_OUT}
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/report.py ${VVC_REPORT_OUT}
  COMMAND chmod 755 ${VVC_REPORT_OUT}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/report.py
  COMMENT "report: installing the report script as bin/report")
add_custom_target(report ALL DEPENDS ${VVC_REPORT_OUT})
add_dependencies(report vvc_python)
