# Sensors: the two cantilevers under the tray (force -> sensor voltages).
add_library(seedsim_sensors sensor_pair.cc noise.cc)
seedsim_component(seedsim_sensors)
target_link_libraries(seedsim_sensors PUBLIC seedsim_spice)
seedsim_test(sensor_pair_test SOURCES sensor_pair_test.cc LIBS seedsim_sensors LABELS sensors)
