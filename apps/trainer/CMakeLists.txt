# trainer: the experiment runner. YAML is read only by the apps (STYLE.md
# principle 5); the configuration code is vvc_trainer_config (apps/CMakeLists.txt).

# TensorBoard event files (tensorboard.h): the project's own Event/Summary
# .proto compiled by protoc (Debian's protobuf-compiler, scripts/setup.sh).
find_package(Protobuf REQUIRED)
add_library(vvc_tensorboard_proto STATIC)
protobuf_generate(TARGET vvc_tensorboard_proto LANGUAGE cpp
  PROTOS proto/tensorboard_event.proto)  # -> <binary dir>/proto/tensorboard_event.pb.{h,cc}
target_include_directories(vvc_tensorboard_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(vvc_tensorboard_proto PUBLIC protobuf::libprotobuf-lite)
add_library(vvc_trainer_tensorboard STATIC tensorboard.cpp)
target_include_directories(vvc_trainer_tensorboard PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vvc_trainer_tensorboard PUBLIC vvc::core PRIVATE vvc_tensorboard_proto)
vvc_set_warnings(vvc_trainer_tensorboard)

# One run (run.h) as a library: the trainer and the Python package's
# vvc.train (python/) call it. Position-independent, as everything that goes
# into the Python extension module.
add_library(vvc_trainer_run STATIC run.cpp owned_directory.cpp stop_signals.cpp sweep_index.cpp)
target_include_directories(vvc_trainer_run PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vvc_trainer_run PUBLIC vvc_trainer_config vvc_trainer_tensorboard vvc::agents vvc::opf
                                             vvc::grid spdlog::spdlog)
set_target_properties(vvc_trainer_run vvc_trainer_tensorboard vvc_tensorboard_proto
                      PROPERTIES POSITION_INDEPENDENT_CODE ON)
vvc_set_warnings(vvc_trainer_run)

file(GLOB VVC_SWEEP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sweep*.cpp)
list(REMOVE_ITEM VVC_SWEEP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/sweep_index.cpp)  # in vvc_trainer_run
vvc_add_app(trainer SOURCES main.cpp build_cache.cpp ${VVC_SWEEP_SOURCES}
  DEPS vvc_trainer_run vvc_trainer_config vvc::agents vvc::opf vvc::grid spdlog::spdlog CLI11::CLI11)
target_compile_definitions(trainer PRIVATE VVC_TRAINER_HAS_SWEEP=1)
find_package(MPI REQUIRED COMPONENTS CXX)  # Debian's Open MPI (scripts/setup.sh)
target_link_libraries(trainer PRIVATE MPI::MPI_CXX)
target_compile_definitions(trainer PRIVATE VVC_WITH_MPI=1)
