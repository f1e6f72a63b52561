vvc_add_test(grid_tests
  SOURCES test_matpower.cpp test_network.cpp test_powerflow.cpp test_sparse_lu.cpp test_cli.cpp
          test_replicate.cpp
  DEPS vvc::grid
  LABELS grid)
add_dependencies(grid_tests powerflow)
