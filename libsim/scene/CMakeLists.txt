# Scenes: TOML job descriptions, validated against a documented schema.
add_library(seedsim_scene scene.cc param_name.cc)
seedsim_component(seedsim_scene)
target_link_libraries(seedsim_scene PUBLIC seedsim_sensors PRIVATE tomlplusplus::tomlplusplus)
seedsim_test(scene_test SOURCES scene_test.cc LIBS seedsim_scene LABELS scene)
seedsim_test(param_name_test SOURCES param_name_test.cc LIBS seedsim_scene LABELS security)
