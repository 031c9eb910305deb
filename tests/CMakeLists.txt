# GoogleTest suite; files mirror the source tree.
include(GoogleTest)
add_executable(terraloc_common_tests
  common/gyro_noise_test.cpp
  common/sensor_catalog_test.cpp
)
target_link_libraries(terraloc_common_tests PRIVATE terraloc::common GTest::gtest_main)
gtest_discover_tests(terraloc_common_tests DISCOVERY_TIMEOUT 60)
