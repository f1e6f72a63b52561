# The apps' tests, one folder per app (and apps/common's shared code).
add_subdirectory(common)
add_subdirectory(powerflow)
add_subdirectory(opf)
if(VVC_BUILD_PYTHON)
  add_subdirectory(report)  # report runs on the vvc Python package
endif()
if(VVC_WITH_TORCH)
  if(NOT VVC_BUILD_PYTHON)
    message(FATAL_ERROR "the trainer's tests draw reports, which need the Python package: configure with "
                        "-DVVC_BUILD_PYTHON=ON, or -DVVC_BUILD_TESTS=OFF")
  endif()
  add_subdirectory(trainer)  # the trainer needs the LibTorch learners
endif()
