# Environment, scenarios, profiles, .npy files and the rollout pool (the core
# components' tests are in tests/core).
#
# env_concurrent_tests holds every test that runs threads; it carries the
# label "concurrent" so that a ThreadSanitizer build can run only those
# (scripts/test.sh: ctest -L concurrent in build-tsan).
vvc_add_test(env_tests
  SOURCES test_npy.cpp test_profiles.cpp test_environment.cpp alloc_counter.cpp
  DEPS vvc::grid
  LABELS env)
vvc_add_test(env_concurrent_tests
  SOURCES test_rollout.cpp
  DEPS vvc::grid
  LABELS concurrent)  # one label: vvc_add_test passes a single LABELS value through
