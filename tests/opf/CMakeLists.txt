# The OPF library: the formulation's derivatives, the Ipopt solver against
# MATPOWER's optima, the reference-action cache and its records.
vvc_add_test(opf_tests
  SOURCES test_formulation.cpp test_multiphase_opf.cpp test_reference_points.cpp test_solver.cpp test_reference_cache.cpp
          test_reference_records.cpp
  DEPS vvc::opf
  LABELS opf)
add_dependencies(opf_tests vvc_opf_worker)
