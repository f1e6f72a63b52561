vvc_add_test(opf_tests
  SOURCES test_reference_points.cpp
  DEPS vvc::opf
  LABELS opf)
