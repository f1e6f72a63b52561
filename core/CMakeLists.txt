vvc_add_library(core
  SOURCES src/atomic_file.cpp src/error.cpp
  DEPS Threads::Threads)
