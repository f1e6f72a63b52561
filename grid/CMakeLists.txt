vvc_add_library(grid
  SOURCES src/network.cpp src/matpower.cpp src/builtin.cpp src/builtin_feeders_data.cpp
          src/admittance.cpp src/sparse_lu.cpp src/powerflow.cpp src/scenario.cpp
          src/npy.cpp src/profiles.cpp src/environment.cpp src/rollout.cpp src/replicate.cpp src/dense_qp.cpp
          src/q_sensitivity.cpp src/safety_layer.cpp src/model_error.cpp src/branch_list.cpp src/local_control.cpp src/topology.cpp src/opendss_script.cpp
          src/multiphase_powerflow.cpp src/opendss.cpp src/three_phase.cpp src/environment_multiphase.cpp src/builtin_opendss_data.cpp
  DEPS vvc::core Eigen3::Eigen
  PRIVATE_DEPS SuiteSparse::KLU)
