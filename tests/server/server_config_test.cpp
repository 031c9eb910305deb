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
  EXPECT_EQ(c->IsValid().error(), "");
  std::remove(path.c_str());
}

TEST(ServerConfig, EstimateDepthIsReadAndChecked) {
  auto c = parse_server_config(R"({"dds": {"estimate_depth": 32, "history_depth": 500}})", ConfigFormat::kJson,
                               ServerConfig{});
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->transport.estimate_depth, 32);
  EXPECT_EQ(c->transport.history_depth, 500);
  std::string why;
  EXPECT_EQ(c->IsValid().error(), "");
  c->transport.estimate_depth = -1;
  why = c->IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("estimate_depth"), std::string::npos) << why;
  c->transport.estimate_depth = 0;  // default: the history depth, on both vendors
  EXPECT_EQ(c->transport.estimate_writer_depth(), 500);
  c->transport.vendor = DdsVendor::kFastDds;
  EXPECT_EQ(c->transport.estimate_writer_depth(), 500);
  // writer_max_instances x depth is the writer's sample limit (a 32-bit count).
  c->transport.estimate_depth = 100;
  c->transport.writer_max_instances = 5000000;  // x 500 > 2^31
  why = c->IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("writer_max_instances"), std::string::npos) << why;
  EXPECT_FALSE(parse_server_config(R"({"dds": {"estimate_depth": 1.5}})", ConfigFormat::kJson, ServerConfig{}).ok());
}

TEST(ServerConfig, TrackerGuardAndWindowMatchAreReadCheckedAndPrinted) {
  // Both on by default (the product's accuracy); an operator trading
  // accuracy for capacity turns them off or shrinks the guard.
  const ServerConfig d;
  EXPECT_TRUE(d.sessions.defaults.tracker.guard.enabled);
  EXPECT_TRUE(d.sessions.defaults.tracker.window.enabled);
  EXPECT_TRUE(d.sessions.defaults.tracker.guard.stops);
  auto c = parse_server_config(
      "tracker:\n  guard: false\n  window_match: false\n  guard_particles: 512\n  guard_calm_particles: 128\n"
      "  guard_stops: false\n",
      ConfigFormat::kYaml, ServerConfig{});
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->sessions.defaults.tracker.guard.calm_count, 128u);
  EXPECT_FALSE(c->sessions.defaults.tracker.guard.enabled);
  EXPECT_FALSE(c->sessions.defaults.tracker.window.enabled);
  EXPECT_EQ(c->sessions.defaults.tracker.guard.count, 512u);
  EXPECT_FALSE(c->sessions.defaults.tracker.guard.stops);
  EXPECT_FALSE(parse_server_config("tracker:\n  guard_stops: 3\n", ConfigFormat::kYaml, ServerConfig{}).ok());
  std::string why;
  EXPECT_EQ(c->IsValid().error(), "");
  c->sessions.defaults.tracker.guard.calm_count = 8;
  why = c->IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("guard_particles"), std::string::npos) << why;
  c->sessions.defaults.tracker.guard.calm_count = 0;
  c->sessions.defaults.tracker.guard.count = 4;
  why = c->IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("guard_particles"), std::string::npos) << why;
  const std::string printed = default_config_json();
  EXPECT_NE(printed.find("\"guard_particles\": 1024"), std::string::npos) << printed;
  EXPECT_NE(printed.find("\"window_match\": true"), std::string::npos) << printed;
  EXPECT_NE(printed.find("\"guard_stops\": true"), std::string::npos) << printed;
}

TEST(ServerConfig, EstimateReleaseIsReadCheckedAndPrinted) {
  auto c = parse_server_config(R"({"sessions": {"estimate_release_s": 7.5}})", ConfigFormat::kJson, ServerConfig{});
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_DOUBLE_EQ(c->sessions.estimate_release_s, 7.5);
  EXPECT_DOUBLE_EQ(ServerConfig{}.sessions.estimate_release_s, 2.0);  // the documented default
  std::string why;
  EXPECT_EQ(c->IsValid().error(), "");
  c->sessions.estimate_release_s = -1;
  why = c->IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("estimate_release_s"), std::string::npos) << why;
  auto bad = parse_server_config(R"({"sessions": {"estimate_release_s": "soon"}})", ConfigFormat::kJson,
                                 ServerConfig{});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("estimate_release_s"), std::string::npos) << bad.error();
  EXPECT_NE(default_config_json().find("\"estimate_release_s\""), std::string::npos);  // --print-config
  ServerConfig zero;
  zero.sessions.estimate_release_s = 0;
  auto back = parse_server_config(default_config_json(), ConfigFormat::kJson, zero);
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_DOUBLE_EQ(back->sessions.estimate_release_s, 2.0);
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
  why = c.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("workers"), std::string::npos);
  EXPECT_FALSE(load_server_config("/nonexistent/terraloc.json", ServerConfig{}).ok());
}

TEST(ServerConfig, ReceiveCoalesceIsReadAndBounded) {
  const auto ok = write_temp(R"({"dds": {"receive_coalesce_us": 500}})");
  auto c = load_server_config(ok, ServerConfig{});
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->transport.receive_coalesce.count(), 500);
  std::string why;
  EXPECT_EQ(c->IsValid().error(), "");
  const auto big = write_temp(R"({"dds": {"receive_coalesce_us": 60000}})");
  auto d = load_server_config(big, ServerConfig{});
  ASSERT_TRUE(d.ok()) << d.error();
  why = d->IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("receive_coalesce_us"), std::string::npos) << why;
  const auto wrong = write_temp(R"({"dds": {"receive_coalesce_us": "fast"}})");
  auto e = load_server_config(wrong, ServerConfig{});
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.error().find("receive_coalesce_us"), std::string::npos) << e.error();
  for (const auto& p : {ok, big, wrong}) std::remove(p.c_str());
}

TEST(ServerConfig, InputPolicyKeysAreReadAndChecked) {
  const auto ok =
      write_temp(R"({"input": {"max_abs_pitch_deg": 20, "max_gap_s": 60, "rate_limit_factor": 0}})");
  auto c = load_server_config(ok, ServerConfig{});
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_DOUBLE_EQ(c->sessions.defaults.input.max_abs_pitch_deg, 20.0);
  EXPECT_DOUBLE_EQ(c->sessions.defaults.input.max_gap_s, 60.0);
  EXPECT_DOUBLE_EQ(c->sessions.defaults.input.rate_limit_factor, 0.0);
  const auto unknown = write_temp(R"({"input": {"max_pitch": 20}})");
  auto u = load_server_config(unknown, ServerConfig{});
  ASSERT_FALSE(u.ok());
  EXPECT_NE(u.error().find("input.max_pitch"), std::string::npos) << u.error();
  const auto wrong = write_temp(R"({"input": {"max_gap_s": "long"}})");
  auto w = load_server_config(wrong, ServerConfig{});
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.error().find("max_gap_s"), std::string::npos) << w.error();
  const auto bad = write_temp(R"({"input": {"max_gap_s": -1}})");
  auto b = load_server_config(bad, ServerConfig{});
  ASSERT_TRUE(b.ok());
  std::string why;
  why = b->IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("input.max_gap_s"), std::string::npos) << why;
  for (const auto& p : {ok, unknown, wrong, bad}) std::remove(p.c_str());
}

TEST(ServerConfig, ShardSectionIsReadAndValidated) {
  const auto path = write_temp(
      "shard:\n  regions: 3\n  own: [1]\n  backup: [0]\n  coordinator: http://127.0.0.1:2379\n"
      "  prefix: /fleet-a\n  lease_ttl_s: 4\n  poll_s: 0.2\n  hold_s: 0.25\n  claim_wait_s: 0.5\n",
      ".yaml");
  auto c = load_server_config(path, ServerConfig{});
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->shard.regions, 3u);
  EXPECT_EQ(c->shard.own, std::vector<std::uint32_t>{1});
  EXPECT_EQ(c->shard.backup, std::vector<std::uint32_t>{0});
  EXPECT_EQ(c->shard.coordinator, "http://127.0.0.1:2379");
  EXPECT_EQ(c->shard.prefix, "/fleet-a");
  EXPECT_DOUBLE_EQ(c->shard.lease_ttl_s, 4.0);
  EXPECT_DOUBLE_EQ(c->shard.poll_s, 0.2);
  EXPECT_DOUBLE_EQ(c->shard.hold_s, 0.25);
  EXPECT_DOUBLE_EQ(c->shard.claim_wait_s, 0.5);
  std::string why;
  EXPECT_EQ(c->IsValid().error(), "");
  std::remove(path.c_str());

  const auto slow = write_temp(
      "shard:\n  regions: 3\n  own: [1]\n  coordinator: http://127.0.0.1:2379\n  claim_wait_s: 120\n", ".yaml");
  auto w = load_server_config(slow, ServerConfig{});
  ASSERT_TRUE(w.ok()) << w.error();
  why = w->IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("shard.claim_wait_s"), std::string::npos) << why;
  std::remove(slow.c_str());

  const auto bad = write_temp("shard:\n  regions: 3\n  own: [4]\n  coordinator: http://127.0.0.1:2379\n", ".yaml");
  auto b = load_server_config(bad, ServerConfig{});
  ASSERT_TRUE(b.ok()) << b.error();
  why = b->IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("region 4"), std::string::npos) << why;
  std::remove(bad.c_str());

  const auto unknown = write_temp("shard:\n  regoins: 3\n", ".yaml");
  auto u = load_server_config(unknown, ServerConfig{});
  ASSERT_FALSE(u.ok());
  EXPECT_NE(u.error().find("shard.regoins"), std::string::npos) << u.error();
  std::remove(unknown.c_str());

  // Sharded without the registry: refused, saying what to set.
  const auto bare = write_temp("shard:\n  regions: 3\n  own: [1]\n", ".yaml");
  auto n = load_server_config(bare, ServerConfig{});
  ASSERT_TRUE(n.ok()) << n.error();
  why = n->IsValid().error();
  EXPECT_NE(why.find("shard.coordinator"), std::string::npos) << why;
  std::remove(bare.c_str());

  // The heartbeat protocol's key is gone, with a pointer to what replaced it.
  const auto old = write_temp("shard:\n  regions: 3\n  own: [1]\n  takeover_s: 3\n", ".yaml");
  auto o = load_server_config(old, ServerConfig{});
  ASSERT_FALSE(o.ok());
  EXPECT_NE(o.error().find("shard.lease_ttl_s"), std::string::npos) << o.error();
  std::remove(old.c_str());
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
  why = v.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("state: synchronous"), std::string::npos) << why;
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
  EXPECT_EQ(c->IsValid().error(), "");
  std::remove(path.c_str());
}

TEST(ServerConfig, HotStandbyKeys) {
  const auto path = write_temp(
      "ha:\n  enabled: true\n  role: standby\n  heartbeat_interval_s: 0.05\n  takeover_after_s: 0.3\n"
      "  replay_depth: 200\n",
      ".yaml");
  auto c = load_server_config(path, ServerConfig{});
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_TRUE(c->ha.enabled);
  EXPECT_EQ(c->ha.role, HaRole::kStandby);
  EXPECT_EQ(c->ha.effective_priority(), 1);
  EXPECT_DOUBLE_EQ(c->ha.heartbeat_interval_s, 0.05);
  EXPECT_DOUBLE_EQ(c->ha.takeover_after_s, 0.3);
  EXPECT_EQ(c->ha.replay_depth, 200u);
  EXPECT_EQ(c->IsValid().error(), "");
  std::remove(path.c_str());
}

TEST(ServerConfig, HotStandbyErrorsNameTheKey) {
  const auto role = write_temp(R"({"ha": {"role": "backup"}})");
  auto a = load_server_config(role, ServerConfig{});
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.error().find("ha.role"), std::string::npos) << a.error();
  const auto unknown = write_temp(R"({"ha": {"lease_s": 1}})");
  auto b = load_server_config(unknown, ServerConfig{});
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().find("ha.lease_s"), std::string::npos) << b.error();
  const auto range = write_temp(R"({"ha": {"enabled": true, "heartbeat_interval_s": 1, "takeover_after_s": 1}})");
  auto c = load_server_config(range, ServerConfig{});
  ASSERT_TRUE(c.ok()) << c.error();
  std::string why;
  why = c->IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("ha: takeover_after_s"), std::string::npos) << why;
  const auto lease = write_temp(R"({"dds": {"lease_duration_s": 0.5}})");
  auto d = load_server_config(lease, ServerConfig{});
  ASSERT_TRUE(d.ok()) << d.error();
  why = d->IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("lease_duration_s"), std::string::npos) << why;
  for (const auto& p : {role, unknown, range, lease}) std::remove(p.c_str());
}

TEST(ServerConfig, BatchKeysAreReadAndValidated) {
  const auto ok = write_temp("dds:\n  batch: true\n  batch_depth: 500\n", ".yaml");
  auto c = load_server_config(ok, ServerConfig{});
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_TRUE(c->transport.batch);
  EXPECT_EQ(c->transport.batch_depth, 500);
  std::string why;
  EXPECT_EQ(c->IsValid().error(), "");
  EXPECT_FALSE(ServerConfig{}.transport.batch);  // off by default

  ServerConfig ha = *c;
  ha.ha.enabled = true;
  EXPECT_EQ(ha.IsValid().error(), "");  // hot standby works with batches
  ServerConfig shard = *c;
  shard.shard.regions = 2;
  shard.shard.own = {0};
  shard.shard.backup = {1};
  shard.shard.coordinator = "http://127.0.0.1:2379";
  EXPECT_EQ(shard.IsValid().error(), "");  // sharding works with batches
  ServerConfig secured = *c;
  secured.transport.security.identity_ca = "/nonexistent/ca.pem";
  EXPECT_FALSE(secured.IsValid());

  const auto wrong = write_temp(R"({"dds": {"batch": "yes"}})");
  auto d = load_server_config(wrong, ServerConfig{});
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().find("batch"), std::string::npos) << d.error();
  const auto depth = write_temp(R"({"dds": {"batch": true, "batch_depth": 0}})");
  auto e = load_server_config(depth, ServerConfig{});
  ASSERT_TRUE(e.ok()) << e.error();
  why = e->IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("batch_depth"), std::string::npos) << why;
  for (const auto& p : {ok, wrong, depth}) std::remove(p.c_str());
}

// Hostile documents (docs/RELIABILITY.md, "Bad input"): an alias is expanded
// where it is used, so a few lines can name themselves or billions of nodes.
TEST(ServerConfig, YamlAliasesAreExpandedWithinABudget) {
  auto cycle = parse_server_config("a: &a [*a]\n", ConfigFormat::kYaml, ServerConfig{}, "t");
  ASSERT_FALSE(cycle.ok());
  EXPECT_NE(cycle.error().find("nested deeper than 32 levels"), std::string::npos) << cycle.error();
  std::string laughs = "l0: &l0 [x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i < 9; ++i) {
    laughs += "l" + std::to_string(i) + ": &l" + std::to_string(i) + " [";
    for (int k = 0; k < 9; ++k) laughs += (k ? ", *l" : "*l") + std::to_string(i - 1);
    laughs += "]\n";
  }
  auto big = parse_server_config(laughs, ConfigFormat::kYaml, ServerConfig{}, "t");
  ASSERT_FALSE(big.ok());
  EXPECT_NE(big.error().find("more than 10000 nodes"), std::string::npos) << big.error();
  // Aliases used as a document means to share values still work.
  auto shared = parse_server_config("input: &in {max_gap_s: 12}\n", ConfigFormat::kYaml, ServerConfig{}, "t");
  ASSERT_TRUE(shared.ok()) << shared.error();
  EXPECT_DOUBLE_EQ(shared->sessions.defaults.input.max_gap_s, 12.0);
}

TEST(ServerConfig, JsonDepthAndSizeAreBounded) {
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  auto d = parse_server_config(deep, ConfigFormat::kJson, ServerConfig{}, "t");
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().find("nested deeper than 32 levels"), std::string::npos) << d.error();
  std::string many = "{\"map\": [";
  for (int i = 0; i < 20000; ++i) many += i ? ",1" : "1";
  many += "]}";
  auto m = parse_server_config(many, ConfigFormat::kJson, ServerConfig{}, "t");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().find("more than 10000 nodes"), std::string::npos) << m.error();
  auto huge = parse_server_config(std::string((1 << 20) + 1, ' '), ConfigFormat::kJson, ServerConfig{}, "t");
  ASSERT_FALSE(huge.ok());
  EXPECT_NE(huge.error().find("larger than 1024 KiB"), std::string::npos) << huge.error();
}

TEST(ServerConfig, FilesThatAreNotRegularAreRefused) {
  for (const char* path : {"/dev/zero", "/tmp"}) {
    auto c = load_server_config(path, ServerConfig{});
    ASSERT_FALSE(c.ok()) << path;
    EXPECT_NE(c.error().find("not a regular file"), std::string::npos) << c.error();
  }
  auto missing = load_server_config("/nonexistent/terraloc.yaml", ServerConfig{});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("no such file"), std::string::npos) << missing.error();
}

TEST(ServerConfig, EveryNumberIsFiniteAndInRange) {
  for (const char* doc : {"status_interval_s: nan\n", "input:\n  max_gap_s: .inf\n", "tracker:\n  nis_gate: inf\n"}) {
    auto c = parse_server_config(doc, ConfigFormat::kYaml, ServerConfig{}, "t");
    ASSERT_FALSE(c.ok()) << doc;
    EXPECT_NE(c.error().find("must be a finite number"), std::string::npos) << c.error();
  }
  struct Case {
    const char* doc;
    const char* want;
  };
  for (const Case& k : {Case{"sessions:\n  inactivity_timeout_s: -10\n", "inactivity_timeout_s must be finite and >= 0"},
                        Case{"status_interval_s: -1\n", "status_interval_s must be in [0, 86400]"},
                        Case{"sessions:\n  max_sessions: 20000000\n", "max_sessions must be in [0, 10000000]"},
                        Case{"tracker:\n  accel_noise_mps2: 1e308\n", ""},
                        Case{"tracker:\n  tracking_sigma_m: -3\n", "tracking_sigma_m must be > 0"}}) {
    auto c = parse_server_config(k.doc, ConfigFormat::kYaml, ServerConfig{}, "t");
    ASSERT_TRUE(c.ok()) << c.error();  // parsed: the range is the configuration's check
    std::string why;
    if (std::string(k.want).empty()) {
      EXPECT_EQ(c->IsValid().error(), "") << k.doc;  // large but finite: allowed
      continue;
    }
    why = c->IsValid().error();
    EXPECT_FALSE(why.empty()) << k.doc;
    EXPECT_NE(why.find(k.want), std::string::npos) << why;
  }
}

TEST(ServerConfig, HttpConnectionLimitsAreReadCheckedAndPrinted) {
  auto c = parse_server_config(
      "http:\n  max_connections: 64\n  threads: 2\n  idle_timeout_s: 2.5\n  write_timeout_s: 3\n"
      "  keep_alive_max_requests: 10\n  max_head_bytes: 4096\n",
      ConfigFormat::kYaml, ServerConfig{}, "t");
  ASSERT_TRUE(c.ok()) << c.error();
  const HttpConnectionLimits& l = c->http.limits;
  EXPECT_EQ(l.max_connections, 64u);
  EXPECT_EQ(l.threads, 2u);
  EXPECT_DOUBLE_EQ(l.idle_timeout_s, 2.5);
  EXPECT_DOUBLE_EQ(l.write_timeout_s, 3.0);
  EXPECT_EQ(l.keep_alive_max_requests, 10u);
  EXPECT_EQ(l.max_head_bytes, 4096u);
  std::string why;
  EXPECT_EQ(c->IsValid().error(), "");
  auto bad = parse_server_config("http:\n  idle_timeout_s: 0\n", ConfigFormat::kYaml, ServerConfig{}, "t");
  ASSERT_TRUE(bad.ok()) << bad.error();
  why = bad->IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("http.idle_timeout_s"), std::string::npos) << why;
  EXPECT_NE(default_config_json().find("\"max_head_bytes\": 16384"), std::string::npos);
}

TEST(ServerConfig, SessionCapIsReadAndPrinted) {
  auto c = parse_server_config("sessions:\n  max_sessions: 250\n", ConfigFormat::kYaml, ServerConfig{}, "t");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->sessions.max_sessions, 250u);
  EXPECT_NE(default_config_json().find("\"max_sessions\": 0"), std::string::npos);
}

}  // namespace
}  // namespace terraloc::service
