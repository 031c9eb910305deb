// ServerApp without DDS: --check-config's outcomes (it loads the map and
// checks the state database, never creates a transport).
#include "app/server_app.hpp"

#include <gtest/gtest.h>

#include <filesystem>

namespace terraloc::service {
namespace {

TEST(ServerApp, CheckConfigAcceptsTheDefaults) {
  ServerApp app(ServerConfig{});
  testing::internal::CaptureStdout();
  EXPECT_EQ(app.check_config(""), kExitOk);
  const std::string out = testing::internal::GetCapturedStdout();
  EXPECT_NE(out.find("configuration ok: defaults; map builtin"), std::string::npos) << out;
  EXPECT_NE(out.find("state off"), std::string::npos) << out;
}

TEST(ServerApp, CheckConfigRefusesAMissingMap) {
  ServerConfig c;
  c.map = "/nonexistent/terraloc-map.db";
  ServerApp app(c);
  EXPECT_EQ(app.check_config(""), kExitBadConfig);
}

TEST(ServerApp, CheckConfigRefusesAStateDatabaseThatIsADirectory) {
  ServerConfig c;
  c.state.path = std::filesystem::temp_directory_path().string();
  c.state.move_aside_bad_file = true;  // never for a directory
  ServerApp app(c);
  EXPECT_EQ(app.check_config(""), kExitBadConfig);
}

TEST(ServerApp, CheckConfigSplitsTheMapForAShard) {
  ServerConfig c;
  c.shard.regions = 2;
  c.shard.own = {0};
  ServerApp app(c);
  testing::internal::CaptureStdout();
  EXPECT_EQ(app.check_config("x.yaml"), kExitOk);
  EXPECT_NE(testing::internal::GetCapturedStdout().find("configuration ok: x.yaml"), std::string::npos);
  EXPECT_EQ(app.config().transport.regions, 2u);
}

}  // namespace
}  // namespace terraloc::service
