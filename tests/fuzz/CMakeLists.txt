# libFuzzer harnesses (clang only): configure a separate build with
#   CC=clang CXX=clang++ cmake -B build-fuzz -DVVC_FUZZ=ON -DVVC_WITH_TORCH=OFF ...
# and run scripts/fuzz.sh. Each harness feeds arbitrary bytes to a reader of
# user input; the only acceptable outcomes are a result or core::InputError.
# The sweep spec reader is the trainer's (apps/trainer/sweep_spec.cpp),
# compiled into its harness.
set(VVC_FUZZ_SWEEP_SPEC_EXTRA ${PROJECT_SOURCE_DIR}/apps/trainer/sweep_spec.cpp)
foreach(name matpower npy config sweep_spec opendss)
  if(name STREQUAL "sweep_spec")
    add_executable(fuzz_${name} fuzz_${name}.cpp ${VVC_FUZZ_SWEEP_SPEC_EXTRA})
  else()
    add_executable(fuzz_${name} fuzz_${name}.cpp)
  endif()
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
target_link_libraries(fuzz_matpower PRIVATE vvc::grid)
target_link_libraries(fuzz_npy PRIVATE vvc::grid)
target_link_libraries(fuzz_opendss PRIVATE vvc::grid)
target_link_libraries(fuzz_config PRIVATE vvc_app_common)
target_link_libraries(fuzz_sweep_spec PRIVATE vvc_app_common)
target_include_directories(fuzz_sweep_spec PRIVATE ${PROJECT_SOURCE_DIR}/apps/trainer)
