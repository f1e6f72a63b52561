# The trainer: configuration checks (unit) and end-to-end runs of the real
# binary (learning, resume, kill -9, NaN handling, bad input).
vvc_add_test(trainer_config_tests SOURCES test_config.cpp DEPS vvc_trainer_config LABELS trainer)
if(TARGET trainer)
  vvc_add_test(trainer_run_tests SOURCES test_trainer_run.cpp DEPS vvc::core LABELS trainer)
  add_dependencies(trainer_run_tests trainer)
endif()
