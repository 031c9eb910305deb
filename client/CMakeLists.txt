# Command-line tools for people: the `terraloc` front end and its subcommands.
find_package(Threads REQUIRED)

add_library(terraloc_cli_support STATIC
  cli/plot.cpp
  cli/allan_report.cpp
  cli/study_io.cpp
  cli/study_report.cpp
  cli/sensor_options.cpp
  cli/map_source.cpp
  cli/security_options.cpp
  cli/flag_checks.cpp
)
target_include_directories(terraloc_cli_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(terraloc_cli_support
  PUBLIC terraloc::common terraloc::client CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)

add_executable(terraloc
  cli/main.cpp
  cli/cmd_imu.cpp
  cli/cmd_track.cpp
  cli/track_log.cpp
  cli/cmd_study.cpp
  cli/cmd_allan.cpp
  cli/cmd_map.cpp
  cli/cmd_map_plot.cpp
  cli/cmd_sim.cpp
  cli/cmd_replay.cpp
  cli/fleet_sim.cpp
  cli/cmd_load.cpp
  cli/cmd_ctl.cpp
)
# ctl speaks the operator topics through the wire layer's operator endpoint
# (terraloc::wire; the client library keeps its DDS private) and reads server
# info over HTTP.
target_link_libraries(terraloc PRIVATE terraloc_cli_support terraloc::client terraloc::wire PkgConfig::HTTPLIB
  Threads::Threads)

# terraloc::client — the library vehicles link (shared, DDS kept private),
# installed with a CMake package config: find_package(terraloc).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
add_library(terraloc_client SHARED lib/src/vehicle_client.cpp)
add_library(terraloc::client ALIAS terraloc_client)
set_target_properties(terraloc_client PROPERTIES EXPORT_NAME client VERSION ${PROJECT_VERSION} SOVERSION 0)
target_include_directories(terraloc_client PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/lib/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(terraloc_client PUBLIC cxx_std_17)
# The public header uses Result/Status (core/status.hpp): in the tree from
# terraloc_status, installed as terraloc/core/status.hpp beside the header.
target_link_libraries(terraloc_client PUBLIC $<BUILD_INTERFACE:terraloc_status>
  PRIVATE terraloc::wire terraloc::options)
install(TARGETS terraloc_client EXPORT terralocTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY lib/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_SOURCE_DIR}/common/core/status.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/terraloc/core)
install(EXPORT terralocTargets NAMESPACE terraloc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/terraloc)
configure_package_config_file(lib/terralocConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/terralocConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/terraloc)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/terralocConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/terralocConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/terralocConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/terraloc)
