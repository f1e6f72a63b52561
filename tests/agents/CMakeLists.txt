vvc_add_test(agents_map_tests SOURCES test_action_map.cpp DEPS vvc::agents LABELS agents)
vvc_add_test(agents_training_tests SOURCES test_training.cpp test_baselines.cpp DEPS vvc::agents LABELS agents)
vvc_add_test(agents_tests SOURCES test_nets.cpp test_learners.cpp test_linear.cpp DEPS vvc::agents LABELS agents)
