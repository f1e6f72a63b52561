# The trainer: configuration checks (unit) and end-to-end runs of the real
# binary (learning, resume, kill -9, NaN handling, bad input).
vvc_add_test(trainer_config_tests SOURCES test_config.cpp DEPS vvc_trainer_config LABELS trainer)
if(TARGET trainer)
  vvc_add_test(trainer_run_tests SOURCES test_trainer_run.cpp DEPS vvc::core LABELS trainer)
  add_dependencies(trainer_run_tests trainer)
  # The hardening pass's attacks on paths, links and files vvc did not write.
  vvc_add_test(trainer_path_safety_tests SOURCES test_path_safety.cpp DEPS vvc::core LABELS trainer)
  add_dependencies(trainer_path_safety_tests trainer report)
endif()
if(TARGET vvc_trainer_tensorboard)
  # TensorBoard event files: CRC32C, framing, the writer, and a run's tb/ read
  # back by the test's own wire-format reader.
  vvc_add_test(trainer_tensorboard_tests SOURCES test_tensorboard.cpp
    DEPS vvc_trainer_tensorboard vvc::core LABELS trainer)
  add_dependencies(trainer_tensorboard_tests trainer)
endif()
