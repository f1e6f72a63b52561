# The opf command line against the MATPOWER references.
vvc_add_test(opf_cli_tests SOURCES test_opf_cli.cpp DEPS vvc::opf LABELS apps)
target_include_directories(opf_cli_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/opf)
add_dependencies(opf_cli_tests opf)
