# Each test folder is owned by the folder it tests; add the ones present.
include(GoogleTest)
foreach(dir core io cli tools convert server deploy load fuzz fitting)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
