vvc_add_test(agents_map_tests SOURCES test_action_map.cpp DEPS vvc::agents ${TORCH_LIBRARIES} LABELS agents)
vvc_add_test(agents_training_tests SOURCES test_training.cpp test_baselines.cpp ${PROJECT_SOURCE_DIR}/tests/common/compute_threads.cpp DEPS vvc::agents ${TORCH_LIBRARIES} LABELS agents)
vvc_add_test(agents_tests SOURCES test_nets.cpp test_learners.cpp test_linear.cpp ${PROJECT_SOURCE_DIR}/tests/common/compute_threads.cpp DEPS vvc::agents ${TORCH_LIBRARIES} LABELS agents)
