# GoogleTest suite; files mirror the source tree.
include(GoogleTest)
add_executable(terraloc_common_tests
  common/status_test.cpp
  common/gyro_noise_test.cpp
  common/sensor_catalog_test.cpp
  common/ukf_test.cpp
  common/allan_deviation_test.cpp
  common/noise_estimate_test.cpp
  common/gyro_log_test.cpp
  common/attitude_log_test.cpp
  common/text_file_test.cpp
  common/map_lookup_test.cpp
  common/map_store_test.cpp
  common/map_regions_test.cpp
  common/map_synth_test.cpp
  common/map_perturb_test.cpp
  common/map_survey_test.cpp
  common/study_stats_test.cpp
  common/study_trend_test.cpp
  common/track_survey_test.cpp
  common/terrain_tracker_test.cpp
  common/tracker_models_test.cpp
  common/tracker_snapshot_test.cpp
  common/tracker_resume_test.cpp
  common/window_matcher_test.cpp
  common/guard_filter_test.cpp
  common/recorded_run_test.cpp
  common/byte_codec_test.cpp
  common/seq_window_test.cpp
  common/route_path_test.cpp
  common/particle_cloud_test.cpp
  common/particle_localizer_test.cpp
)
target_link_libraries(terraloc_common_tests PRIVATE terraloc::common GTest::gtest_main
  SQLite::SQLite3 GeographicLib::GeographicLib)
target_compile_definitions(terraloc_common_tests PRIVATE TERRALOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(terraloc_common_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
gtest_discover_tests(terraloc_common_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# Separate executable: EIGEN_RUNTIME_NO_MALLOC must apply to every Eigen
# instantiation it links, so it cannot share a binary with other tests.
add_executable(terraloc_nomalloc_tests common/ukf_nomalloc_test.cpp)
target_link_libraries(terraloc_nomalloc_tests PRIVATE terraloc::common GTest::gtest_main)
gtest_discover_tests(terraloc_nomalloc_tests DISCOVERY_TIMEOUT 60)

# Smoke tests of the `terraloc map` CLI.
add_test(NAME cli.map_info_builtin COMMAND terraloc map info --json)
add_test(NAME cli.map_synth_loop COMMAND terraloc map synth --network loop --length 1000 --roughness C
         --out ${CMAKE_CURRENT_BINARY_DIR}/cli_loop.db --json)
# Real drives from ../shared/data (not part of the project): skipped (exit 77)
# with a message where they are absent.
set(TERRALOC_SHARED_DATA ${PROJECT_SOURCE_DIR}/../shared/data)
add_test(NAME cli.map_import_survey COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/with_shared_data.sh
         ${TERRALOC_SHARED_DATA}/lti-test-track $<TARGET_FILE:terraloc> map import-survey
         ${TERRALOC_SHARED_DATA}/lti-test-track/drive1.csv ${TERRALOC_SHARED_DATA}/lti-test-track/drive2.csv
         --out ${CMAKE_CURRENT_BINARY_DIR}/cli_lti.db --json)
set_tests_properties(cli.map_import_survey PROPERTIES SKIP_RETURN_CODE 77)
# The road as driven: the surveyed preset runs, an unknown name is refused.
add_test(NAME cli.track_road_surveyed COMMAND terraloc track --road surveyed --sensor HG1700 --duration 20 --json)
add_test(NAME cli.track_road_rejects_unknown COMMAND terraloc track --road smooth --duration 20)
set_tests_properties(cli.track_road_rejects_unknown PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.map_rejects_bad_file COMMAND terraloc map info --map ${PROJECT_SOURCE_DIR}/docs/FORMATS.md)
set_tests_properties(cli.map_rejects_bad_file PROPERTIES WILL_FAIL TRUE)

# Server session manager (no DDS).
add_executable(terraloc_session_tests server/session_manager_test.cpp server/metrics_test.cpp
  server/input_validation_test.cpp server/shard_test.cpp server/estimate_release_test.cpp
  server/recorded_session_test.cpp)
target_link_libraries(terraloc_session_tests PRIVATE terraloc_session GTest::gtest_main)
target_compile_definitions(terraloc_session_tests PRIVATE TERRALOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(terraloc_session_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
gtest_discover_tests(terraloc_session_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# The region registry against a throwaway etcd per test (free loopback ports).
add_executable(terraloc_coord_tests server/coord/region_coordinator_test.cpp)
target_link_libraries(terraloc_coord_tests PRIVATE terraloc_coord GTest::gtest_main)
gtest_discover_tests(terraloc_coord_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 LABELS server)

# Outside text in log lines: escaping, the one-line formatter, a forged id (no DDS).
find_package(spdlog REQUIRED)
add_executable(terraloc_log_tests server/log_text_test.cpp)
target_link_libraries(terraloc_log_tests PRIVATE terraloc_session spdlog::spdlog GTest::gtest_main)
gtest_discover_tests(terraloc_log_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 60 LABELS server)

# Fleet batches: per-sample checks inside a batch, answer batching, options (no DDS traffic).
add_executable(terraloc_batching_tests server/batching_test.cpp)
target_link_libraries(terraloc_batching_tests PRIVATE terraloc_wire terraloc_session GTest::gtest_main)
gtest_discover_tests(terraloc_batching_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 60 LABELS server)

# Hot standby: failover rule and estimate gate (no DDS).
add_executable(terraloc_ha_tests server/hot_standby_test.cpp)
target_link_libraries(terraloc_ha_tests PRIVATE terraloc_ha terraloc_session GTest::gtest_main)
gtest_discover_tests(terraloc_ha_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 60 LABELS unit)

# State database, session snapshots and checkpoints (no DDS).
add_executable(terraloc_state_tests server/state_store_test.cpp)
target_link_libraries(terraloc_state_tests PRIVATE terraloc_state SQLite::SQLite3 GTest::gtest_main)
gtest_discover_tests(terraloc_state_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 LABELS server)

add_subdirectory(integration)

add_executable(terraloc_server_config_tests server/server_config_test.cpp server/security_files_test.cpp)
target_link_libraries(terraloc_server_config_tests PRIVATE terraloc_server_config GTest::gtest_main)
gtest_discover_tests(terraloc_server_config_tests DISCOVERY_TIMEOUT 60)

# An interrupted study resumes without redoing runs and matches a fresh one.
add_test(NAME cli.study_resume COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/study_resume.sh $<TARGET_FILE:terraloc>)

# Hostile offline inputs (issue 21): refused fast, bounded, with named errors.
add_test(NAME cli.hostile_inputs COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/hostile_inputs.sh $<TARGET_FILE:terraloc>)
set_tests_properties(cli.hostile_inputs PROPERTIES TIMEOUT 300)

# Operator API documents and configuration keys; the HTTP endpoint over loopback (no DDS).
add_executable(terraloc_ops_tests server/ops_json_test.cpp server/ops_http_test.cpp)
target_link_libraries(terraloc_ops_tests PRIVATE terraloc_server_config terraloc_ops PkgConfig::HTTPLIB nlohmann_json::nlohmann_json GTest::gtest_main)
gtest_discover_tests(terraloc_ops_tests DISCOVERY_TIMEOUT 60)

# The client includes and links no server code (the wire layer is idl/).
add_test(NAME layout.client_independent_of_server
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/layout/client_independent_of_server.sh ${PROJECT_SOURCE_DIR})

# The wire's topic/QoS plan (no DDS entities).
add_executable(terraloc_wire_plan_tests idl/topic_plan_test.cpp)
target_link_libraries(terraloc_wire_plan_tests PRIVATE terraloc_wire GTest::gtest_main)
gtest_discover_tests(terraloc_wire_plan_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

# Fast DDS type support that refuses undecodable payloads (no DDS entities).
add_executable(terraloc_fastdds_type_tests idl/fastdds_type_support_test.cpp)
target_link_libraries(terraloc_fastdds_type_tests PRIVATE terraloc_wire terraloc_idl_fastdds GTest::gtest_main)
gtest_discover_tests(terraloc_fastdds_type_tests DISCOVERY_TIMEOUT 60)

# The server application's parts alone (no DDS): session-status diff, peer
# status cache and resume hints, malloc_trim policy, operator endpoint
# sources, state database recovery.
add_executable(terraloc_app_parts_tests server/app/status_publisher_test.cpp server/app/peer_status_cache_test.cpp
  server/app/memory_trim_policy_test.cpp server/app/ops_sources_test.cpp server/app/state_recovery_test.cpp)
target_link_libraries(terraloc_app_parts_tests PRIVATE terraloc_app_parts nlohmann_json::nlohmann_json GTest::gtest_main)
gtest_discover_tests(terraloc_app_parts_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 LABELS unit)

# The command line over the configuration file (the flags as terraloc-server
# parses them), and ServerApp::check_config (no DDS entities).
add_executable(terraloc_app_cli_tests server/app/cli_overrides_test.cpp server/app/server_app_test.cpp)
target_link_libraries(terraloc_app_cli_tests PRIVATE terraloc_app CLI11::CLI11 GTest::gtest_main)
gtest_discover_tests(terraloc_app_cli_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 60 LABELS unit)
