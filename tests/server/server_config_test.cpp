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

// A float or out-of-range number for an integer key was cast by nlohmann's
// get<T>() (undefined behaviour for 1e300, -1 wrapped into a size_t). Seen
// while writing tests/fuzz/fuzz_server_config; the UBSan report reproduced.
TEST(ServerConfig, IntegerKeysRejectFloatsAndOutOfRangeValues) {
  struct Case { const char* text; ConfigFormat format; const char* key; };
  for (const Case& k : {Case{R"({"sessions": {"workers": 1e300}})", ConfigFormat::kJson, "workers"},
                        Case{R"({"sessions": {"queue_capacity": -1}})", ConfigFormat::kJson, "queue_capacity"},
                        Case{R"({"dds": {"domain": 4294967296}})", ConfigFormat::kJson, "domain"},
                        Case{R"({"http": {"port": 8642.5}})", ConfigFormat::kJson, "port"},
                        Case{"dds:\n  domain: -1\n", ConfigFormat::kYaml, "domain"},
                        Case{"tracker:\n  max_hypotheses: 1e30\n", ConfigFormat::kYaml, "max_hypotheses"}}) {
    auto c = parse_server_config(k.text, k.format, ServerConfig{}, "config 'x'");
    ASSERT_FALSE(c.ok()) << k.text;
    EXPECT_NE(c.error().find(std::string("'") + k.key + "' must be an integer"), std::string::npos) << c.error();
    EXPECT_EQ(c.error().rfind("config 'x': ", 0), 0u) << c.error();
  }
  auto ok = parse_server_config(R"({"dds": {"domain": 232}, "http": {"port": 0}})", ConfigFormat::kJson,
                                ServerConfig{});
  ASSERT_TRUE(ok.ok()) << ok.error();
  EXPECT_EQ(ok->transport.domain, 232u);
}

TEST(ServerConfig, WrongTypeOfVendorNamesTheKey) {
  auto c = parse_server_config(R"({"dds": {"vendor": 3}})", ConfigFormat::kJson, ServerConfig{});
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("'vendor' has the wrong type"), std::string::npos) << c.error();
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
