# The long-running service: the session manager (no DDS), one transport
# adapter per DDS vendor, and terraloc-server composing them.
find_package(Threads REQUIRED)

add_library(terraloc_session STATIC
  session/vehicle_session.cpp
  session/session_manager.cpp
)
target_include_directories(terraloc_session PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(terraloc_session PUBLIC terraloc::common Threads::Threads)
