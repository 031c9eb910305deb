// Compiles and links against the installed client library only; with no
// server on the domain, Connection::create must fail cleanly with a reason.
#include <terraloc/vehicle_client.hpp>

#include <cstdio>

int main() {
  std::string why;
  auto conn = terraloc::client::Connection::create({"cyclone", 231, std::chrono::milliseconds(300)}, &why);
  std::printf("connection: %s (%s)\n", conn ? "up" : "none", why.c_str());
  return conn ? 1 : 0;
}
