# Command-line apps; executables land in <build>/bin.

# What the doors share (apps/common): YAML <-> the experiment's options
# (config.h, yaml_reader.h), terminal progress, TensorBoard event files. No
# LibTorch: the configuration tests and the fuzzers use it without. The
# trainer and the Python package link it.
find_package(Protobuf REQUIRED)  # TensorBoard's Event .proto (Debian's protobuf-compiler)
add_library(vvc_tensorboard_proto STATIC)
protobuf_generate(TARGET vvc_tensorboard_proto LANGUAGE cpp
  PROTOS common/proto/tensorboard_event.proto)  # -> <binary dir>/common/proto/tensorboard_event.pb.{h,cc}
target_include_directories(vvc_tensorboard_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/common)
target_link_libraries(vvc_tensorboard_proto PUBLIC protobuf::libprotobuf-lite)
add_library(vvc_app_common STATIC common/yaml_reader.cpp common/config.cpp common/progress.cpp
                                  common/tensorboard.cpp common/run_hooks.cpp)
target_include_directories(vvc_app_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(vvc_app_common PUBLIC vvc::experiment_core vvc::core yaml-cpp
                                     PRIVATE vvc_tensorboard_proto)
set_target_properties(vvc_app_common vvc_tensorboard_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
vvc_set_warnings(vvc_app_common)

add_subdirectory(powerflow)
if(VVC_BUILD_BENCH)
  add_subdirectory(bench)
endif()
add_subdirectory(opf)
if(VVC_WITH_TORCH)
  add_subdirectory(trainer)  # needs the LibTorch learners
endif()
if(VVC_BUILD_PYTHON)
  add_subdirectory(report)  # the report script (python3-matplotlib and the vvc package)
endif()
