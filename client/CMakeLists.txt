# Command-line tools for people: the `terraloc` front end and its subcommands.
find_package(Threads REQUIRED)

add_library(terraloc_cli_support STATIC
  cli/plot.cpp
  cli/allan_report.cpp
  cli/study_io.cpp
  cli/study_report.cpp
  cli/sensor_options.cpp
  cli/map_source.cpp
)
target_include_directories(terraloc_cli_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(terraloc_cli_support
  PUBLIC terraloc::common CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)

add_executable(terraloc
  cli/main.cpp
  cli/cmd_imu.cpp
  cli/cmd_track.cpp
  cli/cmd_study.cpp
  cli/cmd_allan.cpp
  cli/cmd_map.cpp
  cli/cmd_map_plot.cpp
)
target_link_libraries(terraloc PRIVATE terraloc_cli_support Threads::Threads)
