# Installation and packaging of seedsim: one exported target per libsim
# component (seedsim::spice, seedsim::circuit, ...), seedsim::seedsim for all
# of them, seedsimConfig.cmake + seedsimConfigVersion.cmake, seedsim.pc, the
# public headers under include/seedsim/<component>/ and the data (netlists,
# models, fitted parameters, calibration tables, scenes) under share/seedsim.
#
# Headers keep the source tree's layout: inside libsim a header is included as
# "circuit/chain.h". Installed, the include path holds both <prefix>/include
# (so consumers write <seedsim/circuit/chain.h>) and <prefix>/include/seedsim
# (so the installed headers' own "circuit/..." includes still resolve).
include(CMakePackageConfigHelpers)

set(SEEDSIM_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/seedsim")
set(SEEDSIM_INSTALL_DATADIR "${CMAKE_INSTALL_DATADIR}/seedsim")

# seedsim/version.h, generated from the project version.
if(NOT DEFINED NGSPICE_VERSION OR NGSPICE_VERSION STREQUAL "")
  set(NGSPICE_VERSION "unknown")
endif()
configure_file(${CMAKE_CURRENT_LIST_DIR}/version.h.in ${CMAKE_BINARY_DIR}/generated/seedsim/version.h @ONLY)
add_library(seedsim_version INTERFACE)
target_include_directories(seedsim_version INTERFACE
  $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(seedsim_version PROPERTIES EXPORT_NAME version)
install(TARGETS seedsim_version EXPORT seedsimTargets)
install(FILES ${CMAKE_BINARY_DIR}/generated/seedsim/version.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/seedsim)

# seedsim_component(TARGET): a libsim library that is part of the installed
# package. Sets its include directories (build tree: libsim/; installed: see
# above), exports it as seedsim::<name without "seedsim_"> and installs the
# headers of the calling folder as include/seedsim/<folder>/.
function(seedsim_component target)
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/..>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/seedsim>)
  target_link_libraries(${target} PUBLIC seedsim_version)
  string(REGEX REPLACE "^seedsim_" "" export_name ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export_name} POSITION_INDEPENDENT_CODE ON)
  install(TARGETS ${target} EXPORT seedsimTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  get_filename_component(folder ${CMAKE_CURRENT_SOURCE_DIR} NAME)
  get_property(done GLOBAL PROPERTY SEEDSIM_HEADER_FOLDERS)
  if(NOT folder IN_LIST done)
    set_property(GLOBAL APPEND PROPERTY SEEDSIM_HEADER_FOLDERS ${folder})
    file(GLOB headers ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
    list(FILTER headers EXCLUDE REGEX "_test\\.h$")
    install(FILES ${headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/seedsim/${folder})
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
  foreach(t seedsim_calibration seedsim_calfit seedsim_pipeline seedsim_plot seedsim_analysis seedsim_scene
            seedsim_dem seedsim_sensors seedsim_circuit seedsim_spice seedsim_datadir seedsim_progress)
    if(t IN_LIST components)
      string(APPEND libs " -l${t}")
      list(REMOVE_ITEM components ${t})
    endif()
  endforeach()
  foreach(t IN LISTS components)  # any component not in the list above
    string(APPEND libs " -l${t}")
  endforeach()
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
