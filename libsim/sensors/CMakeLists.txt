# Sensors: the two cantilevers under the tray (force -> sensor voltages).
add_library(seedsim_sensors sensor_pair.cc)
target_include_directories(seedsim_sensors PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(seedsim_sensors PUBLIC seedsim_spice)
seedsim_test(sensor_pair_test SOURCES sensor_pair_test.cc LIBS seedsim_sensors LABELS sensors)
