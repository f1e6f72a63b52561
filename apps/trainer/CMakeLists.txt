# trainer: the experiment runner. YAML is read only by the apps (STYLE.md
# principle 5); the configuration code is vvc_trainer_config (apps/CMakeLists.txt).

file(GLOB VVC_SWEEP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sweep*.cpp)
vvc_add_app(trainer SOURCES main.cpp run.cpp stop_signals.cpp ${VVC_SWEEP_SOURCES}
  DEPS vvc_trainer_config vvc::agents vvc::opf vvc::grid spdlog::spdlog CLI11::CLI11)
target_compile_definitions(trainer PRIVATE VVC_TRAINER_HAS_SWEEP=1)
find_package(MPI REQUIRED COMPONENTS CXX)  # Debian's Open MPI (scripts/setup.sh)
target_link_libraries(trainer PRIVATE MPI::MPI_CXX)
target_compile_definitions(trainer PRIVATE VVC_WITH_MPI=1)
