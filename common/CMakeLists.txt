# terraloc_common: the science (sensor models, Allan analysis, terrain map,
# estimators, tracker, study). Plain C++ and Eigen — never DDS.
add_library(terraloc_common STATIC
  core/proc_stats.cpp
  sensor/gyro_noise.cpp
  sensor/attitude_sensor.cpp
  sensor/sensor_catalog.cpp
  map/attitude_map.cpp
  map/map_builder.cpp
  map/road_roughness.cpp
  map/synth_profile.cpp
  map/synth_network.cpp
  map/survey_import.cpp
  map/map_store.cpp
  map/map_regions.cpp
  track/particle_localizer.cpp
  track/recorded_run.cpp
  track/resume_run.cpp
  track/road_model.cpp
  track/sensor_model.cpp
  track/global_matcher.cpp
  track/particle_cloud.cpp
  track/guard_filter.cpp
  track/terrain_tracker.cpp
  track/tracker_models.cpp
  track/tracker_guard.cpp
  track/tracker_standstill.cpp
  track/tracker_rematch.cpp
  track/tracker_restore.cpp
  track/tracker_snapshot.cpp
  track/window_matcher.cpp
  track/drive_sim.cpp
  track/tracking_run.cpp
  study/study_plan.cpp
  study/study_stats.cpp
  allan/confidence.cpp
  allan/allan_deviation.cpp
  allan/correlation_time.cpp
  allan/noise_estimate.cpp
  io/gyro_log.cpp
  io/attitude_log.cpp
  io/text_file.cpp
)
add_library(terraloc::common ALIAS terraloc_common)
# The error convention alone (core/status.hpp, header-only), for the layers
# that do not link the science: the wire and the hot standby.
add_library(terraloc_status INTERFACE)
target_include_directories(terraloc_status INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
terraloc_embed(terraloc_common terraloc_sensors_json ${CMAKE_CURRENT_SOURCE_DIR}/data/sensors.json)
target_include_directories(terraloc_common PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
target_link_libraries(terraloc_common
  PUBLIC terraloc::options Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json fmt::fmt SQLite::SQLite3 GeographicLib::GeographicLib)
