# GoogleTest suite; files mirror the source tree.
include(GoogleTest)
add_executable(terraloc_common_tests
  common/gyro_noise_test.cpp
  common/sensor_catalog_test.cpp
  common/map_lookup_test.cpp
  common/map_store_test.cpp
  common/map_synth_test.cpp
  common/map_survey_test.cpp
)
target_link_libraries(terraloc_common_tests PRIVATE terraloc::common GTest::gtest_main
  SQLite::SQLite3 GeographicLib::GeographicLib)
target_compile_definitions(terraloc_common_tests PRIVATE TERRALOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(terraloc_common_tests DISCOVERY_TIMEOUT 60)
