vvc_add_test(core_tests SOURCES test_atomic_file.cpp test_dir_lock.cpp DEPS vvc::core LABELS core)
