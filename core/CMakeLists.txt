vvc_add_library(core
  SOURCES src/atomic_file.cpp src/error.cpp src/thread_pool.cpp src/rate_limiter.cpp src/replay_buffer.cpp
  DEPS Threads::Threads)
