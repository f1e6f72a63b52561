# vvc::agents_options: the LibTorch-free part of agents (the paper's action
# maps, the methods, the learners' and the training loop's options and their
# checks). The trainer's configuration code and the fuzzers use it without
# LibTorch.
vvc_add_library(agents_options
  SOURCES src/action_map.cpp src/options.cpp
  DEPS vvc::core vvc::grid)

# vvc::agents: LibTorch learners (SAC, TD3), checkpoints and TorchScript
# export, the residual policy and the training loop (training.h).
# learner.cpp, residual_policy.cpp and training.cpp need no LibTorch headers;
# the rest keep them to as few translation units as possible.
if(VVC_WITH_TORCH)
  vvc_add_library(agents
    SOURCES src/learner.cpp src/nets.cpp src/learner_common.cpp src/linear.cpp src/sac.cpp src/td3.cpp
            src/export.cpp src/residual_policy.cpp src/training.cpp
            src/baselines.cpp src/evaluation.cpp src/scripted_policy.cpp src/provenance.cpp
            src/tensor_allocator.cpp
    DEPS vvc::agents_options vvc::core vvc::grid vvc::opf
    # No public header includes LibTorch's: programs that link vvc::agents
    # need neither its headers nor find_package(Torch).
    PRIVATE_DEPS ${TORCH_LIBRARIES} ${CMAKE_DL_LIBS} oneDNN::dnnl)
  # Lets the Adam loop's sqrt vectorise (no errno to set); results are unchanged.
  # No contraction into FMA: the element-wise kernels' AVX-512 clones (which
  # bring FMA with them) must round as their AVX2 and baseline clones do.
  set_source_files_properties(src/nets.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-ffp-contract=off")
  set_source_files_properties(src/linear.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
endif()
