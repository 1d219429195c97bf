# libFuzzer targets (configure with clang and -DSEEDSIM_FUZZ=ON; run by
# tests/fuzz/run_fuzzers.sh). Each compiles only the sources it exercises,
# with AddressSanitizer and UndefinedBehaviorSanitizer.
set(FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)
function(seedsim_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  # libsim/base (log sink, number formatter, documented environment): every layer uses it.
  set(base ${PROJECT_SOURCE_DIR}/libsim/base)
  add_executable(${name} ${F_SOURCES} ${base}/log.cc ${base}/number_format.cc ${base}/user_env.cc)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/libsim ${SEEDSIM_BUILD_INCLUDE_DIR})
  target_compile_options(${name} PRIVATE ${FUZZ_FLAGS})
  target_link_options(${name} PRIVATE ${FUZZ_FLAGS})
  target_link_libraries(${name} PRIVATE ${F_LIBS})
endfunction()
set(L ${PROJECT_SOURCE_DIR}/libsim)
seedsim_fuzzer(fuzz_scene SOURCES fuzz_scene.cc ${L}/scene/scene.cc ${L}/scene/param_name.cc
               LIBS tomlplusplus::tomlplusplus)
seedsim_fuzzer(fuzz_param_name SOURCES fuzz_param_name.cc ${L}/scene/param_name.cc)
seedsim_fuzzer(fuzz_calibration_tables SOURCES fuzz_calibration_tables.cc ${L}/calibration/tables.cc
               ${L}/calibration/fit.cc ${L}/calibration/interp.cc LIBS GSL::gsl)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FUZZ_SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
seedsim_fuzzer(fuzz_merge_record SOURCES fuzz_merge_record.cc ${L}/montecarlo/store.cc
               LIBS nlohmann_json::nlohmann_json PkgConfig::FUZZ_SQLITE3)
# The netlist reader with the differential check against libngspice: the
# spice sources (the engine loads its private copy of libngspice with dlopen).
seedsim_fuzzer(fuzz_netlist_reader SOURCES fuzz_netlist_reader.cc ${L}/spice/netlist_reader.cc ${L}/spice/engine.cc
               ${L}/spice/private_folder.cc ${L}/spice/step_limiter.cc LIBS ${CMAKE_DL_LIBS} Threads::Threads)
target_include_directories(fuzz_netlist_reader PRIVATE ${NGSPICE_INCLUDE_DIR})
target_compile_definitions(fuzz_netlist_reader PRIVATE SEEDSIM_NGSPICE_SHARED_OBJECT="${NGSPICE_SHARED_OBJECT}"
                           SEEDSIM_FUZZ_NETLISTS="${PROJECT_SOURCE_DIR}/netlists")
seedsim_fuzzer(fuzz_cache_entry SOURCES fuzz_cache_entry.cc ${L}/pipeline/content_cache.cc ${L}/dem/cache_auth.cc
               ${L}/dem/force_cache.cc LIBS PkgConfig::SODIUM nlohmann_json::nlohmann_json)
