# The powerflow command line against the MATPOWER references.
vvc_add_test(powerflow_cli_tests SOURCES test_powerflow_cli.cpp DEPS vvc::grid LABELS apps)
target_include_directories(powerflow_cli_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/grid)
add_dependencies(powerflow_cli_tests powerflow)
