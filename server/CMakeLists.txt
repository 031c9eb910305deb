# The long-running service: the session manager (no DDS), one transport
# adapter per DDS vendor, and terraloc-server composing them.
find_package(Threads REQUIRED)

add_library(terraloc_session STATIC
  session/vehicle_session.cpp
  session/session_manager.cpp
)
target_include_directories(terraloc_session PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(terraloc_session PUBLIC terraloc::common Threads::Threads)

# DDS transports (both vendors behind one interface). Position-independent:
# the shared client library links it too.
add_library(terraloc_dds STATIC
  dds/transport.cpp
  dds/cyclone_convert.cpp
  dds/cyclone_transport.cpp
  dds/fastdds_convert.cpp
  dds/fastdds_transport.cpp
)
target_include_directories(terraloc_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(terraloc_dds
  PUBLIC terraloc::options Threads::Threads
  PRIVATE terraloc_idl_cyclone terraloc_idl_fastdds)
set_target_properties(terraloc_dds PROPERTIES POSITION_INDEPENDENT_CODE ON)

find_package(spdlog REQUIRED)
add_library(terraloc_server_config STATIC server_config.cpp)
find_package(yaml-cpp REQUIRED)
target_link_libraries(terraloc_server_config PUBLIC terraloc_session terraloc_dds PRIVATE nlohmann_json::nlohmann_json yaml-cpp)
add_executable(terraloc-server main.cpp)
target_link_libraries(terraloc-server PRIVATE terraloc_server_config CLI11::CLI11 spdlog::spdlog)
install(TARGETS terraloc-server RUNTIME DESTINATION bin)
