# Installation and packaging of seedsim: one exported target per libsim
# component (seedsim::spice, seedsim::circuit, ..., seedsim::montecarlo),
# seedsim::seedsim for all of them, seedsimConfig.cmake +
# seedsimConfigVersion.cmake, seedsim.pc, the public headers under
# include/seedsim/<component>/ and the data (netlists, models, fitted
# parameters, calibration tables, scenes) under share/seedsim.
#
# Public headers include each other as <seedsim/<component>/x.h>, installed and
# in the build tree alike: the build tree's include folder
# ${CMAKE_BINARY_DIR}/generated holds seedsim/version.h and, per component, a
# symbolic link seedsim/<component> -> libsim/<component>. Sources inside
# libsim may still include "<component>/x.h" (libsim/ is on their path too).
# Only SEEDSIM_PUBLIC_HEADERS are installed; the rest are internals.
include(CMakePackageConfigHelpers)

set(SEEDSIM_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/seedsim")
set(SEEDSIM_INSTALL_DATADIR "${CMAKE_INSTALL_DATADIR}/seedsim")
set(SEEDSIM_BUILD_INCLUDE_DIR "${CMAKE_BINARY_DIR}/generated")

# The installed API, one or a few headers per concept (README, "Installing").
set(SEEDSIM_PUBLIC_HEADERS
  base/log.h
  spice/engine.h spice/ngspice_version.h
  circuit/chain.h circuit/reading.h circuit/data_dir.h
  sensors/sensor_pair.h
  scene/scene.h
  analysis/scatter.h
  dem/force_model.h dem/reduced_model.h
  pipeline/pipeline.h pipeline/manifest.h
  progress/progress.h
  calibration/calibrate.h calibration/fit.h calibration/interp.h
  montecarlo/counter_rng.h montecarlo/tolerance.h montecarlo/sample.h montecarlo/runner.h
  montecarlo/results.h montecarlo/store.h montecarlo/record.h
  plot/svg_chart.h)

# seedsim/version.h, generated from the project version, and the git commit
# (seedsim::GitCommit(), recorded at every build by cmake/git_commit.cmake).
if(NOT DEFINED NGSPICE_VERSION OR NGSPICE_VERSION STREQUAL "")
  set(NGSPICE_VERSION "unknown")
endif()
configure_file(${CMAKE_CURRENT_LIST_DIR}/version.h.in ${SEEDSIM_BUILD_INCLUDE_DIR}/seedsim/version.h @ONLY)
set(SEEDSIM_GIT_COMMIT_SOURCE ${CMAKE_BINARY_DIR}/generated/git_commit.cc)
set(seedsim_git_commit_args -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${SEEDSIM_GIT_COMMIT_SOURCE}
    -P ${CMAKE_CURRENT_LIST_DIR}/git_commit.cmake)
execute_process(COMMAND ${CMAKE_COMMAND} ${seedsim_git_commit_args})
add_custom_target(seedsim_git_commit COMMAND ${CMAKE_COMMAND} ${seedsim_git_commit_args}
                  BYPRODUCTS ${SEEDSIM_GIT_COMMIT_SOURCE} COMMENT "seedsim: recording the git commit" VERBATIM)
add_library(seedsim_version STATIC ${SEEDSIM_GIT_COMMIT_SOURCE})
add_dependencies(seedsim_version seedsim_git_commit)
target_include_directories(seedsim_version PUBLIC
  $<BUILD_INTERFACE:${SEEDSIM_BUILD_INCLUDE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(seedsim_version PUBLIC cxx_std_20)
set_target_properties(seedsim_version PROPERTIES EXPORT_NAME version POSITION_INDEPENDENT_CODE ON)
install(TARGETS seedsim_version EXPORT seedsimTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES ${SEEDSIM_BUILD_INCLUDE_DIR}/seedsim/version.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/seedsim)

# seedsim_component(TARGET): a libsim library that is part of the installed
# package. Sets its include directories (build tree: libsim/ and the generated
# folder above; installed: <prefix>/include), exports it as
# seedsim::<name without "seedsim_"> and installs the calling folder's public
# headers as include/seedsim/<folder>/.
function(seedsim_component target)
  get_filename_component(folder ${CMAKE_CURRENT_SOURCE_DIR} NAME)
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/..>
    $<BUILD_INTERFACE:${SEEDSIM_BUILD_INCLUDE_DIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(${target} PUBLIC cxx_std_20)
  target_link_libraries(${target} PUBLIC seedsim_version)
  string(REGEX REPLACE "^seedsim_" "" export_name ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export_name} POSITION_INDEPENDENT_CODE ON)
  install(TARGETS ${target} EXPORT seedsimTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  get_property(done GLOBAL PROPERTY SEEDSIM_HEADER_FOLDERS)
  if(NOT folder IN_LIST done)
    set_property(GLOBAL APPEND PROPERTY SEEDSIM_HEADER_FOLDERS ${folder})
    file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR} ${SEEDSIM_BUILD_INCLUDE_DIR}/seedsim/${folder} SYMBOLIC)
    set(headers "")
    foreach(h IN LISTS SEEDSIM_PUBLIC_HEADERS)
      if(h MATCHES "^${folder}/")
        list(APPEND headers ${CMAKE_CURRENT_SOURCE_DIR}/../${h})
      endif()
    endforeach()
    if(headers)
      install(FILES ${headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/seedsim/${folder})
    endif()
  endif()
  set_property(GLOBAL APPEND PROPERTY SEEDSIM_COMPONENTS ${target})
endfunction()

# Called once at the end of the top-level CMakeLists.txt.
function(seedsim_finish_install)
  get_property(components GLOBAL PROPERTY SEEDSIM_COMPONENTS)
  add_library(seedsim_all INTERFACE)
  target_link_libraries(seedsim_all INTERFACE ${components})
  set_target_properties(seedsim_all PROPERTIES EXPORT_NAME seedsim)
  add_library(seedsim::seedsim ALIAS seedsim_all)
  install(TARGETS seedsim_all EXPORT seedsimTargets)
  install(EXPORT seedsimTargets NAMESPACE seedsim:: DESTINATION ${SEEDSIM_INSTALL_CMAKEDIR})
  configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/seedsimConfig.cmake.in
    ${CMAKE_BINARY_DIR}/seedsimConfig.cmake
    INSTALL_DESTINATION ${SEEDSIM_INSTALL_CMAKEDIR}
    PATH_VARS SEEDSIM_INSTALL_DATADIR)
  # 0.x: a minor version may break the API.
  write_basic_package_version_file(${CMAKE_BINARY_DIR}/seedsimConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_BINARY_DIR}/seedsimConfig.cmake ${CMAKE_BINARY_DIR}/seedsimConfigVersion.cmake
          DESTINATION ${SEEDSIM_INSTALL_CMAKEDIR})

  # seedsim.pc: static libraries, listed dependents first.
  set(libs "")
  foreach(t seedsim_budget seedsim_montecarlo seedsim_calibration seedsim_calfit seedsim_pipeline seedsim_plot seedsim_analysis
            seedsim_scene seedsim_dem seedsim_sensors seedsim_circuit seedsim_spice seedsim_datadir seedsim_progress)
    if(t IN_LIST components)
      string(APPEND libs " -l${t}")
      list(REMOVE_ITEM components ${t})
    endif()
  endforeach()
  foreach(t IN LISTS components)  # any component not in the list above
    string(APPEND libs " -l${t}")
  endforeach()
  string(APPEND libs " -lseedsim_version")
  set(SEEDSIM_PC_LIBS "${libs}")
  file(RELATIVE_PATH SEEDSIM_PC_UP "/p/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/p")
  configure_file(${PROJECT_SOURCE_DIR}/cmake/seedsim.pc.in ${CMAKE_BINARY_DIR}/seedsim.pc @ONLY)
  install(FILES ${CMAKE_BINARY_DIR}/seedsim.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

  # Data found at run time from <prefix>/share/seedsim (libsim/circuit/data_dir.h).
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/netlists ${PROJECT_SOURCE_DIR}/models ${PROJECT_SOURCE_DIR}/scenes
          DESTINATION ${SEEDSIM_INSTALL_DATADIR})
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/calibration DESTINATION ${SEEDSIM_INSTALL_DATADIR}
          FILES_MATCHING PATTERN "*.csv" PATTERN "*.toml")
endfunction()
