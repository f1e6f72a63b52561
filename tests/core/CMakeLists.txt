# Tests of the core library (standard library only): files, locks, binary
# records, RNG streams, the replay buffer, the thread pool.
#
# core_concurrent_tests holds every test that runs threads; it carries the
# label "concurrent" so that a ThreadSanitizer build can run only those
# (scripts/test.sh: ctest -L concurrent in build-tsan).
vvc_add_test(core_tests
  SOURCES test_atomic_file.cpp test_binary_record.cpp test_dir_lock.cpp test_owned_files.cpp test_rng.cpp test_replay_sampling.cpp
  DEPS vvc::core
  LABELS core)
vvc_add_test(core_concurrent_tests
  SOURCES test_replay_stress.cpp test_thread_pool.cpp
  DEPS vvc::core
  LABELS concurrent)  # one label: vvc_add_test passes a single LABELS value through
