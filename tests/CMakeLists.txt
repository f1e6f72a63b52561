# Unit tests. Each library has a folder; tests may read ../shared/data.
add_subdirectory(core)
add_subdirectory(grid)
foreach(dir opf env agents apps trainer)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
