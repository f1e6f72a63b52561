# trainer: the experiment runner. YAML is read only here (STYLE.md principle 5).
# The configuration code is a small library of its own so tests can use it
# without LibTorch.
add_library(vvc_trainer_config STATIC yaml_reader.cpp config.cpp progress.cpp)
target_include_directories(vvc_trainer_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vvc_trainer_config PUBLIC vvc::core yaml-cpp)
vvc_set_warnings(vvc_trainer_config)

file(GLOB VVC_SWEEP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sweep*.cpp)
vvc_add_app(trainer SOURCES main.cpp run.cpp ${VVC_SWEEP_SOURCES}
  DEPS vvc_trainer_config vvc::agents vvc::opf vvc::grid spdlog::spdlog CLI11::CLI11)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sweep.cpp)
  target_compile_definitions(trainer PRIVATE VVC_TRAINER_HAS_SWEEP=1)
  find_package(MPI REQUIRED COMPONENTS CXX)  # Debian's Open MPI (scripts/setup.sh)
  target_link_libraries(trainer PRIVATE MPI::MPI_CXX)
  target_compile_definitions(trainer PRIVATE VVC_WITH_MPI=1)
endif()
