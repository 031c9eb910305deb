# GoogleTest suite; files mirror the source tree.
include(GoogleTest)
add_executable(terraloc_common_tests
  common/gyro_noise_test.cpp
  common/sensor_catalog_test.cpp
  common/allan_deviation_test.cpp
  common/noise_estimate_test.cpp
  common/gyro_log_test.cpp
)
target_link_libraries(terraloc_common_tests PRIVATE terraloc::common GTest::gtest_main)
gtest_discover_tests(terraloc_common_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
