// ServerConfig: JSON keys override defaults; unknown keys and bad values are
// errors that name the key.
#include "server_config.hpp"

#include <gtest/gtest.h>

#include <stdlib.h>
#include <unistd.h>
#include <cstdio>
#include <fstream>

namespace terraloc::service {
namespace {

std::string write_temp(const std::string& text) {
  char name[] = "/tmp/terraloc-config-XXXXXX";
  const int fd = mkstemp(name);
  EXPECT_GE(fd, 0);
  close(fd);
  std::ofstream(name) << text;
  return name;
}

TEST(ServerConfig, FileOverridesDefaults) {
  const auto path = write_temp(R"({"dds": {"vendor": "fastdds", "domain": 7},
    "sessions": {"workers": 3, "inactivity_timeout_s": 5, "default_sensor": "ADIS16367"}})");
  auto c = load_server_config(path, ServerConfig{});
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->transport.vendor, DdsVendor::kFastDds);
  EXPECT_EQ(c->transport.domain, 7u);
  EXPECT_EQ(c->sessions.workers, 3u);
  EXPECT_EQ(c->sessions.defaults.sensor_profile, "ADIS16367");
  std::string why;
  EXPECT_TRUE(c->IsValid(&why)) << why;
  std::remove(path.c_str());
}

TEST(ServerConfig, UnknownKeyIsNamed) {
  const auto path = write_temp(R"({"sessions": {"wrokers": 3}})");
  auto c = load_server_config(path, ServerConfig{});
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("sessions.wrokers"), std::string::npos) << c.error();
  std::remove(path.c_str());
}

TEST(ServerConfig, RejectsBadVendorAndInvalidValues) {
  const auto path = write_temp(R"({"dds": {"vendor": "opendds"}})");
  EXPECT_FALSE(load_server_config(path, ServerConfig{}).ok());
  std::remove(path.c_str());
  ServerConfig c;
  c.sessions.workers = 0;
  std::string why;
  EXPECT_FALSE(c.IsValid(&why));
  EXPECT_NE(why.find("workers"), std::string::npos);
  EXPECT_FALSE(load_server_config("/nonexistent/terraloc.json", ServerConfig{}).ok());
}

TEST(ServerConfig, DefaultDocumentRoundTrips) {
  const auto path = write_temp(default_config_json());
  auto c = load_server_config(path, ServerConfig{});
  ASSERT_TRUE(c.ok()) << c.error();
  std::string why;
  EXPECT_TRUE(c->IsValid(&why)) << why;
  std::remove(path.c_str());
}

}  // namespace
}  // namespace terraloc::service
