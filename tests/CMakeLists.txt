# Unit and end-to-end tests: one folder per library (tests/<library>/) and
# per app (tests/apps/<app>/), mirroring the sources; shared helpers in
# tests/common. Tests may read ../shared/data. A test that needs a part of
# the build is only added when that part is configured: nothing skips at run
# time because a program is missing.
add_subdirectory(core)
add_subdirectory(grid)
add_subdirectory(opf)
if(VVC_WITH_TORCH)
  add_subdirectory(agents)  # the LibTorch learners
endif()
add_subdirectory(experiment)
add_subdirectory(apps)
if(VVC_BUILD_PYTHON)
  add_subdirectory(python)  # pytest, on the Python package
endif()
