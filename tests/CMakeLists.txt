# Unit tests. Each library has a folder; tests may read ../shared/data.
add_subdirectory(core)
add_subdirectory(grid)
add_subdirectory(opf)
add_subdirectory(env)
if(VVC_WITH_TORCH)
  add_subdirectory(agents)  # the LibTorch learners
endif()
add_subdirectory(apps)
add_subdirectory(trainer)
if(VVC_BUILD_PYTHON)
  add_subdirectory(python)  # pytest, on the Python package
endif()
