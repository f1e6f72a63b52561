# bench: speed measurements recorded in docs/BENCHMARKS.md.
# Each subcommand lives in its own file and registers itself in main.cpp.
set(VVC_BENCH_SOURCES main.cpp bench_pf.cpp)
set(VVC_BENCH_DEPS vvc::grid CLI11::CLI11)
vvc_add_app(bench SOURCES ${VVC_BENCH_SOURCES} DEPS ${VVC_BENCH_DEPS})
