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

std::string write_temp(const std::string& text, const char* suffix = "") {
  char name[] = "/tmp/terraloc-config-XXXXXX";
  const int fd = mkstemp(name);
  EXPECT_GE(fd, 0);
  close(fd);
  std::remove(name);
  const std::string path = std::string(name) + suffix;
  std::ofstream(path) << text;
  return path;
}

TEST(ServerConfig, YamlFileIsReadLikeJson) {
  const auto path = write_temp(
      "map: builtin\n"
      "dds:\n  vendor: fastdds\n  domain: 9\n"
      "sessions:\n  workers: 2\n  inactivity_timeout_s: 12.5\n  default_sensor: Landmark30\n"
      "tracker:\n  estimate_bias: true\n",
      ".yaml");
  auto c = load_server_config(path, ServerConfig{});
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->transport.vendor, DdsVendor::kFastDds);
  EXPECT_EQ(c->transport.domain, 9u);
  EXPECT_EQ(c->sessions.workers, 2u);
  EXPECT_DOUBLE_EQ(c->sessions.inactivity_timeout_s, 12.5);
  EXPECT_EQ(c->sessions.defaults.sensor_profile, "Landmark30");
  std::remove(path.c_str());
}

TEST(ServerConfig, YamlWrongTypeAndSyntaxErrorsNameTheProblem) {
  const auto bad_type = write_temp("sessions:\n  workers: many\n", ".yml");
  auto c = load_server_config(bad_type, ServerConfig{});
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("workers"), std::string::npos) << c.error();
  const auto bad_syntax = write_temp("dds: [unclosed\n", ".yaml");
  auto d = load_server_config(bad_syntax, ServerConfig{});
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().find("YAML"), std::string::npos) << d.error();
  std::remove(bad_type.c_str());
  std::remove(bad_syntax.c_str());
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

TEST(ServerConfig, StateSectionIsReadAndChecked) {
  const auto path = write_temp("state:\n  path: /var/lib/terraloc/state.db\n  checkpoint_interval_s: 0.5\n"
                               "  synchronous: full\n  move_aside_bad_file: true\n",
                               ".yaml");
  auto c = load_server_config(path, ServerConfig{});
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->state.path, "/var/lib/terraloc/state.db");
  EXPECT_EQ(c->state.checkpoint_interval_s, 0.5);
  EXPECT_EQ(c->state.synchronous, "full");
  EXPECT_TRUE(c->state.move_aside_bad_file);
  std::remove(path.c_str());
  const auto typo = write_temp(R"({"state": {"checkpoint_interval": 1}})");
  auto bad = load_server_config(typo, ServerConfig{});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("state.checkpoint_interval"), std::string::npos) << bad.error();
  std::remove(typo.c_str());
  ServerConfig v;
  v.state.synchronous = "sometimes";
  std::string why;
  EXPECT_FALSE(v.IsValid(&why));
  EXPECT_NE(why.find("state: synchronous"), std::string::npos) << why;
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
