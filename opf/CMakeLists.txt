# The OPF library and its worker program.
#
# The sources are compiled once (an object library) into the vvc_opf library
# and into vvc-opf-worker, the process the reference-action cache starts for
# jobs > 1 (reference_solver.h). vvc_opf depends on the worker, so whatever
# links vvc::opf gets a worker built in <build>/bin; the library finds it
# beside the running executable, or in ../bin from its own file
# (<build>/lib, or an installed <prefix>/lib).
set(VVC_OPF_SOURCES
  src/options.cpp src/loss_min_opf.cpp src/multiphase_opf.cpp src/ipopt_solver.cpp src/records.cpp src/reference_format.cpp
  src/reference_solver.cpp src/reference_worker.cpp src/reference_cache.cpp)
add_library(vvc_opf_objects OBJECT ${VVC_OPF_SOURCES})
target_include_directories(vvc_opf_objects PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(vvc_opf_objects PUBLIC vvc::grid vvc::core Eigen3::Eigen
                                      PRIVATE PkgConfig::IPOPT Threads::Threads)
set_target_properties(vvc_opf_objects PROPERTIES POSITION_INDEPENDENT_CODE ON)
vvc_set_warnings(vvc_opf_objects)

vvc_add_library(opf
  SOURCES $<TARGET_OBJECTS:vvc_opf_objects>
  DEPS vvc::grid vvc::core Eigen3::Eigen
  PRIVATE_DEPS PkgConfig::IPOPT Threads::Threads ${CMAKE_DL_LIBS})

vvc_add_app(vvc_opf_worker SOURCES worker/main.cpp DEPS vvc_opf_objects PkgConfig::IPOPT Threads::Threads)
set_target_properties(vvc_opf_worker PROPERTIES OUTPUT_NAME vvc-opf-worker)
add_dependencies(vvc_opf vvc_opf_worker)
