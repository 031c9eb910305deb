// Operator endpoint sources from plain views (no DDS, no HTTP): the metrics
// carry the manager's and the optional parts' figures only when those are on,
// the documents name this server.
#include "app/ops_sources.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "ha/hot_standby.hpp"

namespace terraloc::service {
namespace {

OpsInputs base_inputs() {
  OpsInputs in;
  in.ready = [] { return true; };
  in.counters = [] {
    MetricsSnapshot m;
    m.estimates_published = 11;
    return m;
  };
  in.summary = [] {
    SessionManagerSummary s;
    s.dropped_queue_full = 3;
    s.dropped_bad_id = 4;
    s.handovers_out = 5;
    s.sessions_restored = 6;
    s.sessions_opened = 9;
    return s;
  };
  in.sessions = [] {
    SessionInfo a, b, c;
    a.vehicle_id = "a";
    a.status = 1;
    b.vehicle_id = "b";
    b.status = 1;
    c.vehicle_id = "c";
    c.status = 3;
    return std::vector<SessionInfo>{a, b, c};
  };
  in.session = [](const std::string& id) -> std::optional<SessionInfo> {
    if (id != "a") return std::nullopt;
    SessionInfo a;
    a.vehicle_id = "a";
    return a;
  };
  in.uptime_s = [] { return 12.5; };
  in.process = [] {
    ProcSample p;
    p.cpu_s = 2.0;
    p.rss_kb = 10.0;
    return std::optional<ProcSample>(p);
  };
  return in;
}

TEST(OpsSources, MetricsCarryTheManagersFiguresAndSessionsByStatus) {
  const MetricsSnapshot m = assemble_metrics(base_inputs());
  EXPECT_EQ(m.estimates_published, 11u);
  EXPECT_EQ(m.dropped_queue_full, 3u);
  EXPECT_EQ(m.dropped_bad_id, 4u);
  EXPECT_EQ(m.sessions_restored, 6u);
  EXPECT_EQ(m.sessions_by_status[1], 2u);
  EXPECT_EQ(m.sessions_by_status[3], 1u);
  EXPECT_DOUBLE_EQ(m.process_resident_bytes, 10240.0);
  EXPECT_DOUBLE_EQ(m.uptime_s, 12.5);
}

TEST(OpsSources, OptionalPartsAddNothingWhenOff) {
  const MetricsSnapshot m = assemble_metrics(base_inputs());
  EXPECT_FALSE(m.sharded);
  EXPECT_EQ(m.handovers_out, 0u);  // not copied unsharded
  EXPECT_FALSE(m.batch);
  EXPECT_EQ(m.checkpoints, 0u);
  const std::string text = metrics_text(base_inputs());
  EXPECT_EQ(text.find("terraloc_ha_"), std::string::npos);
  EXPECT_EQ(text, format_prometheus(m));
}

TEST(OpsSources, ShardBatchCheckpointAndHaFiguresWhenOn) {
  OpsInputs in = base_inputs();
  in.regions_served = [] { return std::vector<std::uint32_t>{0, 2}; };
  in.batches = [] {
    FleetBatchCounters b;
    b.batches_in = 7;
    b.batches_malformed = 1;
    return b;
  };
  in.checkpoints = [] {
    CheckpointStats c;
    c.transactions = 8;
    c.sessions_written = 20;
    return c;
  };
  in.ha = [] {
    HaCounters h;
    h.active = false;
    h.takeovers = 2;
    h.live_peers = 1;
    return h;
  };
  const MetricsSnapshot m = assemble_metrics(in);
  EXPECT_TRUE(m.sharded);
  EXPECT_EQ(m.handovers_out, 5u);
  EXPECT_EQ(m.regions_served, (std::vector<std::uint32_t>{0, 2}));
  EXPECT_TRUE(m.batch);
  EXPECT_EQ(m.attitude_batches, 7u);
  EXPECT_EQ(m.batches_malformed, 1u);
  EXPECT_EQ(m.checkpoints, 8u);
  EXPECT_EQ(m.checkpoint_sessions, 20u);
  const std::string text = metrics_text(in);
  EXPECT_EQ(text, format_prometheus(m) + format_ha_prometheus(false, 2, 0, 0, 1));
}

TEST(OpsSources, ServerDocumentNamesThisServer) {
  OpsIdentity id;
  id.server_id = "srv-1";
  id.vendor = "cyclone";
  id.domain = 7;
  id.map = "builtin";
  id.state_db = "/tmp/x.db";
  const ServerInfo i = server_info(base_inputs(), id);
  EXPECT_EQ(i.server_id, "srv-1");
  EXPECT_EQ(i.version, "0.1.0");
  EXPECT_EQ(i.sessions, 3u);
  EXPECT_TRUE(i.ha_active);  // no hot standby: always publishing
  EXPECT_EQ(i.sessions_opened, 9u);
  EXPECT_EQ(i.sessions_restored, 6u);
  EXPECT_DOUBLE_EQ(i.uptime_s, 12.5);
  OpsSources src = make_ops_sources(base_inputs(), id, "{\"map\":1}");
  const auto doc = nlohmann::json::parse(src.server_json());
  EXPECT_EQ(doc.at("server_id"), "srv-1");
  EXPECT_EQ(src.map_json(), "{\"map\":1}");
  EXPECT_TRUE(src.ready());
}

TEST(OpsSources, SessionDocumentOnlyForAKnownVehicle) {
  OpsIdentity id;
  id.server_id = "srv-1";
  OpsSources src = make_ops_sources(base_inputs(), id, "{}");
  EXPECT_FALSE(src.session_json("nobody"));
  const auto one = src.session_json("a");
  ASSERT_TRUE(one);
  EXPECT_NE(one->find("\"a\""), std::string::npos);
  const auto all = nlohmann::json::parse(src.sessions_json());
  EXPECT_EQ(all.at("sessions").size(), 3u);
}

}  // namespace
}  // namespace terraloc::service
