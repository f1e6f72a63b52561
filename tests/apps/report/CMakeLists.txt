# The report script on synthetic run directories.
vvc_add_test(report_tests SOURCES test_report.cpp DEPS vvc::core LABELS apps)
add_dependencies(report_tests report)
