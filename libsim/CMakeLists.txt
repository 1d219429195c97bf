# libsim: one library target per concept. Data flow:
#   dem/ (forces) -> sensors/ -> spice/ (circuit) -> measurement -> calibration
add_subdirectory(spice)
add_subdirectory(circuit)
add_subdirectory(sensors)
add_subdirectory(scene)
add_subdirectory(analysis)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dem/CMakeLists.txt)
  add_subdirectory(dem)
endif()
if(TARGET seedsim_dem)
  add_subdirectory(pipeline)
endif()
add_subdirectory(calibration)
