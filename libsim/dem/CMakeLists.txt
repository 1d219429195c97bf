# seedsim_dem: full multi-sphere DEM, reduced-order model, force cache.
add_library(seedsim_dem STATIC
  clump.cc contact.cc dem_world.cc force_recorder.cc full_model.cc waveform.cc reduced_model.cc force_cache.cc cache_auth.cc)
seedsim_component(seedsim_dem)
target_link_libraries(seedsim_dem PUBLIC Threads::Threads seedsim_datadir seedsim_progress
                      PRIVATE nlohmann_json::nlohmann_json PkgConfig::SODIUM)

seedsim_test(dem_warmup_test SOURCES warmup_test.cc LIBS seedsim_dem LABELS dem)
seedsim_test(dem_physics_test SOURCES contact_test.cc clump_test.cc LIBS seedsim_dem LABELS dem)
seedsim_test(dem_bed_test SOURCES bed_test.cc LIBS seedsim_dem LABELS dem)
seedsim_test(dem_cache_test SOURCES cache_test.cc LIBS seedsim_dem LABELS dem)
seedsim_test(dem_waveform_test SOURCES waveform_test.cc LIBS seedsim_dem LABELS dem)
seedsim_test(dem_reduced_test SOURCES reduced_test.cc LIBS seedsim_dem LABELS dem)
option(SEEDSIM_LONG_TESTS "register the long reduced-vs-full-DEM validation (label dem_long)" OFF)
if(SEEDSIM_LONG_TESTS)
  seedsim_test(dem_reduced_long_test SOURCES reduced_long_test.cc LIBS seedsim_dem LABELS dem_long)
endif()
# The step's square roots never see negative arguments: without errno they
# compile to bare sqrtsd (IEEE-exact either way, so results do not change).
set_source_files_properties(dem_world.cc PROPERTIES COMPILE_OPTIONS -fno-math-errno)
