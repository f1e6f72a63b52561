# The trainer: its sweep driver (compiled here with a driver binary and a
# fake trainer script, so that scheduling, resumability and the MPI path are
# tested without training anything), and end-to-end runs of the real binary
# (learning, resume, kill -9, NaN handling, bad input, path safety, sweeps,
# TensorBoard files).
find_package(MPI REQUIRED COMPONENTS CXX)  # Debian's Open MPI (scripts/setup.sh)
set(VVC_TRAINER_DIR ${PROJECT_SOURCE_DIR}/apps/trainer)
file(GLOB VVC_SWEEP_TEST_SOURCES CONFIGURE_DEPENDS ${VVC_TRAINER_DIR}/sweep*.cpp)
add_library(vvc_sweep_for_tests STATIC ${VVC_SWEEP_TEST_SOURCES})
target_include_directories(vvc_sweep_for_tests PUBLIC ${VVC_TRAINER_DIR})
target_link_libraries(vvc_sweep_for_tests PUBLIC vvc_app_common MPI::MPI_CXX)
vvc_set_warnings(vvc_sweep_for_tests)

add_executable(sweep_test_driver sweep_test_driver.cpp)
target_link_libraries(sweep_test_driver PRIVATE vvc_sweep_for_tests)

vvc_add_test(sweep_tests
  SOURCES test_sweep_spec.cpp test_sweep_index.cpp test_sweep_eta.cpp test_shipped_configs.cpp test_sweep_run.cpp
  DEPS vvc_sweep_for_tests
  LABELS apps)
target_compile_definitions(sweep_tests PRIVATE
  VVC_SWEEP_DRIVER="$<TARGET_FILE:sweep_test_driver>"
  VVC_FAKE_TRAINER="${CMAKE_CURRENT_SOURCE_DIR}/fake_trainer.sh"
  VVC_MPIEXEC="${MPIEXEC_EXECUTABLE}")
add_dependencies(sweep_tests sweep_test_driver)

vvc_add_test(trainer_run_tests SOURCES test_trainer_run.cpp test_trainer_tensorboard.cpp
  DEPS vvc_app_common vvc::core LABELS trainer)
target_include_directories(trainer_run_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/apps/common)  # tb_reader.h
add_dependencies(trainer_run_tests trainer)
# The hardening pass's attacks on paths, links and files vvc did not write.
vvc_add_test(trainer_path_safety_tests SOURCES test_path_safety.cpp DEPS vvc::core LABELS trainer)
# Unbounded inputs, sizes, checkpoint integrity and identity, resume semantics, provenance.
vvc_add_test(trainer_hardening_tests SOURCES test_hardening.cpp DEPS vvc::core LABELS trainer)
add_dependencies(trainer_hardening_tests trainer)
add_dependencies(trainer_path_safety_tests trainer report)
vvc_add_test(trainer_sweep_tests SOURCES test_trainer_sweep.cpp DEPS vvc_sweep_for_tests LABELS apps)
add_dependencies(trainer_sweep_tests trainer report)
target_compile_definitions(trainer_sweep_tests PRIVATE VVC_MPIEXEC="${MPIEXEC_EXECUTABLE}")
# The trainer's stop signals: what a second SIGTERM or SIGINT does.
vvc_add_test(trainer_stop_signals_tests SOURCES test_stop_signals.cpp ${VVC_TRAINER_DIR}/stop_signals.cpp
  LABELS apps)
target_include_directories(trainer_stop_signals_tests PRIVATE ${VVC_TRAINER_DIR})
