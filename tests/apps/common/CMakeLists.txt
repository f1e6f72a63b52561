# apps/common: the configuration schema (YAML <-> the experiment's options,
# checked against configs/README.md) and TensorBoard's event files.
vvc_add_test(app_common_tests SOURCES test_config.cpp test_tensorboard.cpp DEPS vvc_app_common LABELS apps)
