# The pipeline: scene -> force -> sensors -> circuit -> measurement -> outputs,
# with content-hash caches.
add_library(seedsim_pipeline pipeline.cc stage_inputs.cc stage_results.cc manifest.cc reading_block.cc content_cache.cc cache_limit.cc)
seedsim_component(seedsim_pipeline)
target_link_libraries(seedsim_pipeline PUBLIC seedsim_scene seedsim_circuit seedsim_sensors seedsim_dem seedsim_progress
                      PRIVATE seedsim_analysis PkgConfig::SODIUM)
seedsim_test(pipeline_test SOURCES pipeline_test.cc LIBS seedsim_pipeline LABELS pipeline)
seedsim_test(cache_limit_test SOURCES cache_limit_test.cc LIBS seedsim_pipeline LABELS pipeline)
seedsim_test(reading_block_test SOURCES reading_block_test.cc LIBS seedsim_pipeline LABELS pipeline)
# Forged and symlinked cache entries, eviction that stays inside the cache,
# a scene's cap limited to its own entries, the key file (issue 25 item 3).
seedsim_test(cache_security_test SOURCES cache_security_test.cc LIBS seedsim_pipeline LABELS security)
# Typed stage inputs and results: every member keyed and stored, every scene
# key read by a stage or marked, the circuit entry's round trip (issue 27).
seedsim_test(stage_inputs_test SOURCES stage_inputs_test.cc LIBS seedsim_pipeline LABELS pipeline)
seedsim_test(stage_results_test SOURCES stage_results_test.cc LIBS seedsim_pipeline LABELS pipeline)
