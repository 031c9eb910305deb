# The long-running service: the session manager (no DDS) and terraloc-server
# composing it with the wire layer's server endpoint (idl/, terraloc_wire).
find_package(Threads REQUIRED)

add_library(terraloc_session STATIC
  session/vehicle_session.cpp
  session/session_manager.cpp
  session/session_manager_shard.cpp
  session/metrics.cpp
  session/region_ownership.cpp
  session/session_snapshot.cpp
  session/log_text.cpp
)
target_include_directories(terraloc_session PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(terraloc_session PUBLIC terraloc::common terraloc_wire_messages Threads::Threads PRIVATE nlohmann_json::nlohmann_json)

# Operator endpoint: JSON documents, the cpp-httplib server, the dashboard
# page compiled in (no files needed at run time).
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/ops/dashboard.html DASHBOARD_HTML)
configure_file(ops/dashboard.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/dashboard.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ops/dashboard.html)
add_library(terraloc_ops STATIC ops/ops_json.cpp ops/ops_http.cpp ops/http_connections.cpp ${CMAKE_CURRENT_BINARY_DIR}/dashboard.cpp)
target_include_directories(terraloc_ops PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(terraloc_ops PUBLIC terraloc_session PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json Threads::Threads)

# Hot standby: failover rule and estimate gate (no DDS; heartbeats travel on the transport).
add_library(terraloc_ha STATIC ha/hot_standby.cpp)
target_include_directories(terraloc_ha PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(terraloc_ha PUBLIC terraloc::options terraloc_status terraloc_wire_messages Threads::Threads)
# State database: checkpoints of every session (SQLite, WAL) and their writer thread.
add_library(terraloc_state STATIC state/state_store.cpp state/checkpointer.cpp)
target_include_directories(terraloc_state PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(terraloc_state PUBLIC terraloc_session PRIVATE SQLite::SQLite3 fmt::fmt nlohmann_json::nlohmann_json)

find_package(spdlog REQUIRED)
# The region registry (sharded mode): etcd v3 through its JSON gateway, and
# the lease/compare-and-swap loop deciding the regions held (no DDS).
add_library(terraloc_coord STATIC coord/etcd_client.cpp coord/region_coordinator.cpp)
target_include_directories(terraloc_coord PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(terraloc_coord PUBLIC terraloc_session
  PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json spdlog::spdlog fmt::fmt Threads::Threads)
add_library(terraloc_server_config STATIC server_config.cpp)
find_package(yaml-cpp REQUIRED)
target_link_libraries(terraloc_server_config PUBLIC terraloc_session terraloc_wire terraloc_ops terraloc_ha terraloc_state PRIVATE nlohmann_json::nlohmann_json yaml-cpp)
# libsystemd: sd_notify readiness/watchdog under the systemd unit (deploy/systemd).
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
# The application's parts (app/, no DDS): session-status diff, peer status
# cache (resume hints), malloc_trim policy, operator endpoint sources, state
# database recovery. Each unit-tested alone (tests/server/app/).
add_library(terraloc_app_parts STATIC
  app/status_publisher.cpp
  app/peer_status_cache.cpp
  app/memory_trim_policy.cpp
  app/ops_sources.cpp
  app/state_recovery.cpp
)
target_link_libraries(terraloc_app_parts PUBLIC terraloc_session terraloc_ops terraloc_ha terraloc_state
  PRIVATE spdlog::spdlog fmt::fmt)
# ServerApp (start/run/stop) composing the parts with one transport, the
# command line and its overrides over the configuration file.
add_library(terraloc_app STATIC app/server_app.cpp app/cli_overrides.cpp app/command_line.cpp)
target_link_libraries(terraloc_app PUBLIC terraloc_app_parts terraloc_server_config terraloc_coord
  PRIVATE CLI11::CLI11 spdlog::spdlog fmt::fmt PkgConfig::SYSTEMD)
add_executable(terraloc-server main.cpp)
target_link_libraries(terraloc-server PRIVATE terraloc_app CLI11::CLI11 spdlog::spdlog)
install(TARGETS terraloc-server RUNTIME DESTINATION bin)
