vvc_add_library(core
  SOURCES src/append_file.cpp src/atomic_file.cpp src/blas_threads.cpp src/binary_record.cpp src/dir_lock.cpp src/error.cpp src/owned_files.cpp src/thread_pool.cpp src/replay_buffer.cpp
  DEPS Threads::Threads ${CMAKE_DL_LIBS})
