// Compiles and links against the installed client library only; with no
// server on the domain, Connection::create must fail cleanly with a reason.
#include <terraloc/vehicle_client.hpp>

#include <cstdio>

int main() {
  const auto conn = terraloc::client::Connection::create({"cyclone", 231, std::chrono::milliseconds(300)});
  std::printf("connection: %s (%s)\n", conn ? "up" : "none", conn ? "" : conn.error().c_str());
  return conn ? 1 : 0;
}
