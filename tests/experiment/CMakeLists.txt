# The experiment library: its options' rules, the summary's figures, the run
# directory's formats and reader (LibTorch-free: experiment_core_tests), and
# experiments run through the library alone (experiment_tests).
vvc_add_test(experiment_core_tests SOURCES test_options.cpp test_summary.cpp test_run_directory.cpp
  DEPS vvc::experiment_core LABELS experiment)
if(VVC_WITH_TORCH)
  vvc_add_test(experiment_tests SOURCES test_experiment.cpp ${PROJECT_SOURCE_DIR}/tests/common/compute_threads.cpp DEPS vvc::experiment LABELS experiment)
  add_dependencies(experiment_tests vvc_opf_worker)
endif()
