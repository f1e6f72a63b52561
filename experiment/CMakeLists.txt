# vvc::experiment_core: the LibTorch-free part of the experiment library
# (ExperimentOptions and their rules, building the network, scenario and
# reference-action caches, the summary's figures, the run directory's
# formats, reader and ownership). The trainer's configuration
# code, its tests and the fuzzers use it without LibTorch.
vvc_add_library(experiment_core
  SOURCES src/options.cpp src/summary.cpp src/run_directory.cpp src/build.cpp
  DEPS vvc::agents_options vvc::opf vvc::grid vvc::core)

# vvc::experiment: the experiment as a library call (experiment.h) and its
# run-directory session (session.h), between the learners and the apps.
if(VVC_WITH_TORCH)
  vvc_add_library(experiment
    SOURCES src/experiment.cpp src/session.cpp
    DEPS vvc::experiment_core vvc::agents vvc::opf vvc::grid vvc::core)
endif()
