vvc_add_library(opf
  SOURCES src/options.cpp src/loss_min_opf.cpp src/ipopt_solver.cpp src/reference_cache.cpp
  DEPS vvc::grid vvc::core Eigen3::Eigen
  PRIVATE_DEPS PkgConfig::IPOPT Threads::Threads)
