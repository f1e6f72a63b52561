# bench: speed measurements recorded in docs/BENCHMARKS.md.
# Each subcommand lives in its own file (bench_<name>.cpp) and is registered in
# main.cpp by its definition; the SAC one needs the LibTorch learners
# (VVC_WITH_TORCH).
set(VVC_BENCH_SOURCES main.cpp bench_pf.cpp bench_opf.cpp bench_env.cpp bench_safety.cpp bench_local.cpp)
set(VVC_BENCH_DEPS vvc::grid vvc::opf vvc::agents_options CLI11::CLI11)
set(VVC_BENCH_DEFS VVC_BENCH_OPF VVC_BENCH_ENV)
if(VVC_WITH_TORCH)
  list(APPEND VVC_BENCH_SOURCES bench_sac.cpp)
  list(APPEND VVC_BENCH_DEPS vvc::agents ${TORCH_LIBRARIES})  # bench_sac times ATen itself
  list(APPEND VVC_BENCH_DEFS VVC_BENCH_SAC)
endif()
vvc_add_app(bench SOURCES ${VVC_BENCH_SOURCES} DEPS ${VVC_BENCH_DEPS})
target_compile_definitions(bench PRIVATE ${VVC_BENCH_DEFS})
