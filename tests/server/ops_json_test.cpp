// Tests of the operator API documents and the http configuration keys.
#include "ops/ops_json.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "map/synth_network.hpp"
#include "server_config.hpp"

namespace terraloc::service {
namespace {

using nlohmann::json;

TEST(OpsJson, AVehicleIdThatIsNotUtf8DoesNotBreakTheSessionList) {
  SessionInfo bad, good;
  bad.vehicle_id = "v\xff\xfe";
  good.vehicle_id = "v-2";
  const json j = json::parse(sessions_json({bad, good}, "srv"));
  ASSERT_EQ(j["count"], 2);
  EXPECT_EQ(j["sessions"][0]["vehicle_id"], "v\xef\xbf\xbd\xef\xbf\xbd");  // U+FFFD twice
  EXPECT_EQ(j["sessions"][1]["vehicle_id"], "v-2");
}

TEST(OpsJson, UnplacedSessionHasNullPositionAndNoNaN) {
  SessionInfo s;
  s.vehicle_id = "v-1";
  s.sensor_profile = "HG1700";
  s.last_sample_t_s = NAN;
  s.counters.rejected[static_cast<std::size_t>(RejectReason::kBadSpeed)] = 2;
  const json j = json::parse(session_json(s, "srv", false));
  EXPECT_TRUE(j["segment"].is_null());
  EXPECT_TRUE(j["s_m"].is_null());
  EXPECT_TRUE(j["last_sample_t_s"].is_null());
  EXPECT_EQ(j["samples"]["rejected_by_reason"]["bad_speed"], 2);
  EXPECT_EQ(j["server_id"], "srv");
  EXPECT_FALSE(j.contains("pitch_trace"));
}

TEST(OpsJson, SingleSessionCarriesItsPitchTrace) {
  SessionInfo s;
  s.vehicle_id = "v-2";
  s.segment = 3;
  s.trace = {{1.0, 0.5, 0.4}, {1.1, 0.6, NAN}};
  const json j = json::parse(session_json(s, "srv", true));
  ASSERT_EQ(j["pitch_trace"].size(), 2u);
  EXPECT_TRUE(j["pitch_trace"][1]["map_deg"].is_null());
  EXPECT_EQ(j["segment"], 3);
}

TEST(OpsJson, MapDrawsEachTwoWayRoadOnceWithinItsBounds) {
  const AttitudeMap m = default_map();
  const json j = json::parse(map_json(m));
  ASSERT_GT(j["segments"].size(), 0u);
  EXPECT_LT(j["segments"].size(), m.segment_count() + 1);
  const auto& b = j["bounds"];
  for (const auto& s : j["segments"])
    for (const auto& p : s["points"]) {
      EXPECT_GE(p[0].get<double>(), b["x_min"].get<double>() - 0.1);
      EXPECT_LE(p[1].get<double>(), b["y_max"].get<double>() + 0.1);
    }
}

TEST(OpsJson, ServerInfoCarriesTheHotStandbyState) {
  ServerInfo single;
  EXPECT_EQ(json::parse(server_info_json(single))["ha"], json({{"active", true}}));
  ServerInfo standby;
  standby.ha_enabled = true;
  standby.ha_active = false;
  standby.ha_role = "standby";
  standby.ha_priority = 1;
  standby.ha_takeovers = 0;
  const json j = json::parse(server_info_json(standby))["ha"];
  EXPECT_EQ(j["role"], "standby");
  EXPECT_EQ(j["active"], false);
  EXPECT_EQ(j["priority"], 1);
  EXPECT_EQ(j["takeovers"], 0);
}

TEST(ServerConfigHttp, ReadsHttpKeysAndRejectsUnknownOnes) {
  const std::string path = ::testing::TempDir() + "ops_http_config.json";
  { std::ofstream(path) << R"({"http": {"port": 9100, "enabled": false}, "server_id": "a"})"; }
  auto c = load_server_config(path, ServerConfig{});
  ASSERT_TRUE(c) << c.error();
  EXPECT_EQ(c->http.port, 9100);
  EXPECT_FALSE(c->http.enabled);
  EXPECT_EQ(c->server_id, "a");
  { std::ofstream(path) << R"({"http": {"prot": 1}})"; }
  auto bad = load_server_config(path, ServerConfig{});
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("http.prot"), std::string::npos);
  ServerConfig out_of_range;
  out_of_range.http.port = 70000;
  EXPECT_FALSE(out_of_range.IsValid());
  std::remove(path.c_str());
}

}  // namespace
}  // namespace terraloc::service
