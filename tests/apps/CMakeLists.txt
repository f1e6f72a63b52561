# Tests of the apps' sweep driver and report.
#
# The sweep sources are compiled here directly (the trainer target needs
# LibTorch), with a driver binary and a fake trainer script, so the driver's
# scheduling, resumability and MPI path are tested without training anything.
# The tests that run the real trainer skip when ${VVC_BIN_DIR}/trainer does
# not exist.
find_package(MPI REQUIRED COMPONENTS CXX)  # Debian's Open MPI (scripts/setup.sh)

set(VVC_TRAINER_DIR ${PROJECT_SOURCE_DIR}/apps/trainer)
file(GLOB VVC_SWEEP_TEST_SOURCES CONFIGURE_DEPENDS ${VVC_TRAINER_DIR}/sweep*.cpp)
add_library(vvc_sweep_for_tests STATIC ${VVC_SWEEP_TEST_SOURCES} ${VVC_TRAINER_DIR}/owned_directory.cpp)
target_include_directories(vvc_sweep_for_tests PUBLIC ${VVC_TRAINER_DIR})
target_link_libraries(vvc_sweep_for_tests PUBLIC vvc_trainer_config MPI::MPI_CXX)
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

# The report script on synthetic run directories, and the real trainer's
# sweep end to end (skipped until build/bin/trainer exists).
vvc_add_test(report_tests SOURCES test_report.cpp DEPS vvc::core LABELS apps)
if(TARGET report)
  add_dependencies(report_tests report)
endif()
vvc_add_test(trainer_sweep_tests SOURCES test_trainer_sweep.cpp DEPS vvc_sweep_for_tests LABELS apps)
if(TARGET report)
  add_dependencies(trainer_sweep_tests report)
endif()
target_compile_definitions(trainer_sweep_tests PRIVATE VVC_MPIEXEC="${MPIEXEC_EXECUTABLE}")
