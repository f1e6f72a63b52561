# Command-line apps; executables land in <build>/bin.

# The trainer's configuration code (YAML -> structs, onto the libraries'
# Options) needs no LibTorch, so it is a library of its own: the tests and the
# fuzzers use it without LibTorch.
add_library(vvc_trainer_config STATIC trainer/yaml_reader.cpp trainer/config.cpp trainer/progress.cpp)
target_include_directories(vvc_trainer_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/trainer)
target_link_libraries(vvc_trainer_config PUBLIC vvc::core vvc::grid vvc::agents_options yaml-cpp)
set_target_properties(vvc_trainer_config PROPERTIES POSITION_INDEPENDENT_CODE ON)  # in the Python module too
vvc_set_warnings(vvc_trainer_config)

add_subdirectory(powerflow)
if(VVC_BUILD_BENCH)
  add_subdirectory(bench)
endif()
add_subdirectory(opf)
if(VVC_WITH_TORCH)
  add_subdirectory(trainer)  # needs the LibTorch learners
endif()
add_subdirectory(report)  # the report script (python3-matplotlib)
