# GoogleTest suite; files mirror the source tree.
include(GoogleTest)
add_executable(terraloc_common_tests
  common/gyro_noise_test.cpp
  common/sensor_catalog_test.cpp
  common/ukf_test.cpp
  common/allan_deviation_test.cpp
  common/noise_estimate_test.cpp
  common/gyro_log_test.cpp
)
target_link_libraries(terraloc_common_tests PRIVATE terraloc::common GTest::gtest_main)
gtest_discover_tests(terraloc_common_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# Separate executable: EIGEN_RUNTIME_NO_MALLOC must apply to every Eigen
# instantiation it links, so it cannot share a binary with other tests.
add_executable(terraloc_nomalloc_tests common/ukf_nomalloc_test.cpp)
target_link_libraries(terraloc_nomalloc_tests PRIVATE terraloc::common GTest::gtest_main)
gtest_discover_tests(terraloc_nomalloc_tests DISCOVERY_TIMEOUT 60)

# Server session manager (no DDS).
add_executable(terraloc_session_tests server/session_manager_test.cpp)
target_link_libraries(terraloc_session_tests PRIVATE terraloc_session GTest::gtest_main)
gtest_discover_tests(terraloc_session_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

add_subdirectory(integration)

add_executable(terraloc_server_config_tests server/server_config_test.cpp)
target_link_libraries(terraloc_server_config_tests PRIVATE terraloc_server_config GTest::gtest_main)
gtest_discover_tests(terraloc_server_config_tests DISCOVERY_TIMEOUT 60)
