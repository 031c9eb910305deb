// The effective configuration: flags parsed as terraloc-server parses them
// win over the configuration file, absent flags leave it, bad values are
// refused with the line the server logs; the service's own defaults last.
#include "app/cli_overrides.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include "app/command_line.hpp"

namespace terraloc::service {
namespace {

/// Parses `args` (without the program name) with the server's flags.
CommandLine parse(std::vector<std::string> args) {
  CommandLine line;
  CLI::App app;
  add_server_flags(app, line);
  std::vector<const char*> argv{"terraloc-server"};
  for (const auto& a : args) argv.push_back(a.c_str());
  app.parse(static_cast<int>(argv.size()), argv.data());
  return line;
}

std::string write_config(const std::string& text) {
  const auto p =
      std::filesystem::temp_directory_path() / ("terraloc-cli-test-" + std::to_string(getpid()) + ".json");
  std::ofstream(p) << text;
  return p.string();
}

TEST(CliOverrides, NoFlagsLeaveTheConfiguration) {
  ServerConfig file;
  file.transport.domain = 9;
  file.sessions.workers = 5;
  file.http.port = 9000;
  auto c = apply_cli_overrides(parse({}), file);
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->transport.domain, 9u);
  EXPECT_EQ(c->sessions.workers, 5u);
  EXPECT_EQ(c->http.port, 9000);
  EXPECT_TRUE(c->http.enabled);
  EXPECT_FALSE(c->ha.enabled);
}

TEST(CliOverrides, GivenFlagsWinOverTheFile) {
  const std::string path = write_config(R"({"dds": {"vendor": "fastdds", "domain": 7},
    "sessions": {"workers": 3, "inactivity_timeout_s": 5}, "http": {"port": 9100}, "server_id": "from-file"})");
  auto c = effective_server_config(
      parse({"--config", path, "--domain", "12", "--workers", "4", "--dds", "cyclone", "--inactivity-timeout",
             "0", "--server-id", "from-flag", "--http-port", "0", "--checkpoint-interval", "2.5"}));
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->transport.vendor, DdsVendor::kCyclone);
  EXPECT_EQ(c->transport.domain, 12u);
  EXPECT_EQ(c->sessions.workers, 4u);
  EXPECT_EQ(c->sessions.inactivity_timeout_s, 0.0);
  EXPECT_EQ(c->server_id, "from-flag");
  EXPECT_EQ(c->http.port, 0);
  EXPECT_DOUBLE_EQ(c->state.checkpoint_interval_s, 2.5);
  EXPECT_DOUBLE_EQ(c->sessions.checkpoint_interval_s, 2.5);  // the manager's copy follows
  std::remove(path.c_str());
}

TEST(CliOverrides, FileValuesStandWhereNoFlagIsGiven) {
  const std::string path =
      write_config(R"({"dds": {"vendor": "fastdds", "domain": 7}, "server_id": "from-file"})");
  auto c = effective_server_config(parse({"--config", path, "--workers", "4"}));
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->transport.vendor, DdsVendor::kFastDds);
  EXPECT_EQ(c->transport.domain, 7u);
  EXPECT_EQ(c->server_id, "from-file");
  std::remove(path.c_str());
}

TEST(CliOverrides, SwitchesAndListsApply) {
  auto c = apply_cli_overrides(parse({"--no-http", "--batch", "--ha-role", "standby", "--regions", "4",
                                      "--own", "0", "1", "--backup", "2", "--state-db", "/tmp/s.db",
                                      "--state-move-aside", "--map", "m.db", "--http-address", "0.0.0.0"}),
                               ServerConfig{});
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_FALSE(c->http.enabled);
  EXPECT_TRUE(c->transport.batch);
  EXPECT_TRUE(c->ha.enabled);
  EXPECT_EQ(c->ha.role, HaRole::kStandby);
  EXPECT_EQ(c->shard.regions, 4u);
  EXPECT_EQ(c->shard.own, (std::vector<std::uint32_t>{0, 1}));
  EXPECT_EQ(c->shard.backup, (std::vector<std::uint32_t>{2}));
  EXPECT_EQ(c->state.path, "/tmp/s.db");
  EXPECT_TRUE(c->state.move_aside_bad_file);
  EXPECT_EQ(c->map, "m.db");
  EXPECT_EQ(c->http.address, "0.0.0.0");
}

TEST(CliOverrides, BadVendorAndRoleAreTheLinesTheServerLogs) {
  auto v = apply_cli_overrides(parse({"--dds", "opensplice"}), ServerConfig{});
  ASSERT_FALSE(v.ok());
  EXPECT_EQ(v.error(), "--dds must be cyclone or fastdds, not 'opensplice'");
  auto r = apply_cli_overrides(parse({"--ha-role", "leader"}), ServerConfig{});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error(), "--ha-role must be primary or standby, not 'leader'");
}

TEST(CliOverrides, FlagRangesAreCheckedAtParse) {
  EXPECT_THROW(parse({"--domain", "233"}), CLI::ParseError);
  EXPECT_THROW(parse({"--workers", "0"}), CLI::ParseError);
  EXPECT_THROW(parse({"--inactivity-timeout", "nan"}), CLI::ParseError);
  EXPECT_THROW(parse({"--checkpoint-interval", "0.01"}), CLI::ParseError);
  EXPECT_THROW(parse({"--log-level", "loud"}), CLI::ParseError);
}

TEST(CliOverrides, ServiceDefaultsComeLast) {
  ServerConfig c;
  complete_server_config(c, "host-42");
  EXPECT_EQ(c.server_id, "host-42");
  EXPECT_EQ(c.transport.role, TransportRole::kServer);
  EXPECT_FALSE(c.transport.hot_standby);
  EXPECT_DOUBLE_EQ(c.transport.lease_duration_s, kServerLeaseDuration_s);
  ServerConfig given;
  given.server_id = "mine";
  given.ha.enabled = true;
  given.transport.lease_duration_s = 7.0;
  complete_server_config(given, "host-42");
  EXPECT_EQ(given.server_id, "mine");
  EXPECT_TRUE(given.transport.hot_standby);
  EXPECT_DOUBLE_EQ(given.transport.lease_duration_s, 7.0);
}

TEST(CliOverrides, DefaultServerIdIsHostAndPid) {
  auto c = effective_server_config(parse({}));
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->server_id, host_server_id());
  EXPECT_NE(c->server_id.find("-" + std::to_string(getpid())), std::string::npos);
}

TEST(CliOverrides, InvalidResultIsRefusedWithItsReason) {
  auto c = effective_server_config(parse({"--regions", "2", "--own", "5"}));
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error().rfind("invalid configuration: ", 0), 0u) << c.error();
}

TEST(CliOverrides, UnreadableConfigFileIsRefused) {
  auto c = effective_server_config(parse({"--config", "/nonexistent/terraloc.yaml"}));
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("/nonexistent/terraloc.yaml"), std::string::npos) << c.error();
}

}  // namespace
}  // namespace terraloc::service
