vvc_add_test(opf_tests
  SOURCES test_formulation.cpp test_reference_points.cpp test_solver.cpp test_reference_cache.cpp
          test_reference_records.cpp test_cli.cpp
  DEPS vvc::opf
  LABELS opf)
add_dependencies(opf_tests opf)
