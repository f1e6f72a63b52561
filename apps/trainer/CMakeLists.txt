# trainer: the command line over the experiment library (experiment/), the
# shared configuration and run hooks (apps/common), the sweep driver and the
# MPI cache build. YAML is read only by the apps (STYLE.md principle 5).
file(GLOB VVC_SWEEP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sweep*.cpp)
vvc_add_app(trainer SOURCES main.cpp commands.cpp stop_signals.cpp build_cache.cpp ${VVC_SWEEP_SOURCES}
  DEPS vvc_app_common vvc::experiment vvc::agents vvc::opf vvc::grid CLI11::CLI11)
target_include_directories(trainer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
find_package(MPI REQUIRED COMPONENTS CXX)  # Debian's Open MPI (scripts/setup.sh)
target_link_libraries(trainer PRIVATE MPI::MPI_CXX)
