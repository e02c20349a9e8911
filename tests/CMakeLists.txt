# Cross-layer tests: the API against a live server, and the web client in real Chromium.
foreach(dir api browser)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
