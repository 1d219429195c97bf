# libsim: one library target per concept. Data flow:
#   scene -> dem/ (forces) -> sensors/ -> circuit/ (ngspice via spice/) -> measurement -> calibration/
add_subdirectory(progress)
add_subdirectory(spice)
add_subdirectory(circuit)
add_subdirectory(sensors)
add_subdirectory(scene)
add_subdirectory(analysis)
add_subdirectory(dem)
add_subdirectory(pipeline)
add_subdirectory(plot)
add_subdirectory(calibration)
add_subdirectory(montecarlo)
add_subdirectory(budget)
