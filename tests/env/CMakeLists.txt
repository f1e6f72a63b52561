# Environment, scenarios and the concurrent pieces (core RNG streams, thread
# pool, rate limiter, replay buffer, rollout pool).
#
# env_concurrent_tests holds every test that runs threads; it carries the
# label "concurrent" so that a ThreadSanitizer build can run only those
# (scripts/test.sh: ctest -L concurrent in build-tsan).
vvc_add_test(env_tests
  SOURCES test_rng.cpp test_npy.cpp test_profiles.cpp test_environment.cpp test_replay_sampling.cpp
          alloc_counter.cpp
  DEPS vvc::grid
  LABELS env)
vvc_add_test(env_concurrent_tests
  SOURCES test_replay_stress.cpp test_rate_limiter.cpp test_thread_pool.cpp test_rollout.cpp
  DEPS vvc::grid
  LABELS concurrent)  # one label: vvc_add_test passes a single LABELS value through
