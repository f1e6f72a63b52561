# libFuzzer harnesses (clang only): configure a separate build with
#   CC=clang CXX=clang++ cmake -B build-fuzz -DVVC_FUZZ=ON -DVVC_WITH_TORCH=OFF ...
# and run scripts/fuzz.sh. Each harness feeds arbitrary bytes to a reader of
# user input; the only acceptable outcomes are a result or core::InputError.
foreach(name matpower npy config)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
target_link_libraries(fuzz_matpower PRIVATE vvc::grid)
target_link_libraries(fuzz_npy PRIVATE vvc::grid)
target_link_libraries(fuzz_config PRIVATE vvc_app_common)
