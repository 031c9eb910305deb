// Sharded servers without DDS: the region ownership view (fence, hand-back
// proof), the session state transfer, and hand-overs between two session
// managers — across a border and of a whole region handed back — where every
// sample is answered exactly once.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include "core/random.hpp"
#include "map/map_regions.hpp"
#include "map/synth_network.hpp"
#include "session/region_ownership.hpp"
#include "session/session_snapshot.hpp"
#include "session/session_manager.hpp"
#include "track/drive_sim.hpp"

namespace terraloc::service {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

const AttitudeMap& test_map() {
  static const AttitudeMap m = default_map();
  return m;
}

ShardOptions shard(std::vector<std::uint32_t> own, std::vector<std::uint32_t> backup) {
  ShardOptions o;
  o.regions = 3;
  o.own = std::move(own);
  o.backup = std::move(backup);
  o.coordinator = "http://127.0.0.1:2379";
  return o;
}

/// A registry view: `held` here, `wanted` asked back, `holders` elsewhere, fence in an hour.
RegionOwnership::View view(std::set<std::uint32_t> held, std::set<std::uint32_t> wanted,
                           std::map<std::uint32_t, std::string> holders,
                           Clock::duration fence_in = std::chrono::hours(1)) {
  RegionOwnership::View v;
  v.held = std::move(held);
  v.wanted = std::move(wanted);
  v.holders = std::move(holders);
  v.fence = Clock::now() + fence_in;
  return v;
}

TEST(ShardOptions, RejectsBadRegionListsAndRegistrySettings) {
  std::string why;
  EXPECT_EQ(shard({0}, {2}).IsValid().error(), "");
  why = shard({3}, {}).IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("region 3"), std::string::npos) << why;
  why = shard({1}, {1}).IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("both"), std::string::npos) << why;
  EXPECT_FALSE(shard({}, {}).IsValid());
  ShardOptions t = shard({0}, {});
  t.coordinator.clear();
  why = t.IsValid().error();
  EXPECT_NE(why.find("shard.coordinator"), std::string::npos) << why;
  t = shard({0}, {});
  t.lease_ttl_s = 1;  // etcd grants at least 2 s
  EXPECT_NE(t.IsValid().error().find("lease_ttl_s"), std::string::npos);
  t = shard({0}, {});
  t.poll_s = 1.0;  // more than a quarter of the lease: the fence could pass between polls
  EXPECT_NE(t.IsValid().error().find("poll_s"), std::string::npos);
  t = shard({0}, {});
  t.prefix = "terraloc/";
  EXPECT_NE(t.IsValid().error().find("prefix"), std::string::npos);
  EXPECT_TRUE(ShardOptions{}.IsValid());  // unsharded: no registry needed
}

TEST(RegionOwnership, ServesHeldRegionsOnlyBeforeTheFence) {
  RegionOwnership o("a");
  EXPECT_FALSE(o.serving());  // nothing claimed yet
  EXPECT_FALSE(o.owns(0));
  o.update(view({0, 2}, {}, {{1, "b"}}, milliseconds(300)));
  EXPECT_TRUE(o.serving());
  EXPECT_TRUE(o.owns(0));
  EXPECT_FALSE(o.owns(1));
  EXPECT_EQ(o.owned(), (std::vector<std::uint32_t>{0, 2}));
  EXPECT_TRUE(o.has_live_owner(1, Clock::now()));
  EXPECT_EQ(o.heartbeat(4, 3).owned, (std::vector<std::uint32_t>{0, 2}));
  std::this_thread::sleep_for(milliseconds(350));
  // The lease may have expired: nothing counts as served any more.
  EXPECT_FALSE(o.serving());
  EXPECT_FALSE(o.owns(0));
  EXPECT_TRUE(o.owned().empty());
  EXPECT_FALSE(o.has_live_owner(0, Clock::now()));
  EXPECT_TRUE(o.has_live_owner(1, Clock::now()));  // another server's key
}

TEST(RegionOwnership, AHandBackIsProvedOnlyByTheHolderOfARegionAskedBack) {
  RegionOwnership o("a");
  o.update(view({0}, {1}, {{1, "b"}, {2, "c"}}));
  EXPECT_TRUE(o.asked_back(1));
  EXPECT_FALSE(o.asked_back(0));
  EXPECT_TRUE(o.accepts(1));  // its samples wait here for their sessions
  EXPECT_FALSE(o.owns(1));
  EXPECT_FALSE(o.accepts(2));
  EXPECT_FALSE(o.accept_handover(1, "c"));  // not the holder: no proof the key moved
  EXPECT_FALSE(o.accept_handover(2, "c"));  // not asked back
  EXPECT_TRUE(o.accept_handover(0, "c"));   // held: any hand-over into it
  EXPECT_TRUE(o.accept_handover(1, "b"));
  EXPECT_TRUE(o.owns(1));
  EXPECT_FALSE(o.asked_back(1));
  // A registry read from before the hand-back does not take it away again...
  o.update(view({0}, {1}, {{1, "b"}, {2, "c"}}));
  EXPECT_TRUE(o.owns(1));
  // ...one that shows it held settles it; a later one without it is believed.
  o.update(view({0, 1}, {}, {{2, "c"}}));
  EXPECT_TRUE(o.owns(1));
  o.update(view({0}, {}, {{1, "d"}, {2, "c"}}));
  EXPECT_FALSE(o.owns(1));
}


std::vector<SampleMsg> samples_of(const std::string& id, const Drive& dr, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<SampleMsg> v;
  for (std::size_t k = 0; k < dr.samples.size(); ++k) {
    const TruthSample& t = dr.samples[k];
    SampleMsg m;
    m.vehicle_id = id;
    m.seq = k;
    m.t_s = t.t_s;
    m.pitch_deg = t.pitch_deg + 0.02 * rng.normal();
    m.has_roll = std::isfinite(t.roll_deg);
    m.roll_deg = m.has_roll ? t.roll_deg : 0.0;
    v.push_back(m);
  }
  return v;
}

ControlMsg known_open(const std::string& id, const Drive& dr) {
  ControlMsg o;
  o.vehicle_id = id;
  o.sensor_profile = "HG1700";
  o.t0_s = dr.samples.front().t_s - 0.01;
  o.hint = PositionHint{dr.samples.front().segment, dr.samples.front().s_m, 2.0, dr.samples.front().v_mps, 1.0};
  return o;
}

Drive drive(std::uint64_t seed, double duration_s) {
  DriveOptions d;
  d.duration_s = duration_s;
  auto dr = simulate_drive(test_map(), d, seed);
  EXPECT_TRUE(dr.ok());
  return std::move(dr).value();
}

TEST(SessionState, RoundTripResumesAtTheSamePlace) {
  const Drive dr = drive(3, 20.0);
  auto s = VehicleSession::open(test_map(), SensorCatalog::builtin(), SessionDefaults{}, known_open("v-1", dr));
  ASSERT_TRUE(s.ok()) << s.error();
  const auto samples = samples_of("v-1", dr, 5);
  // Arrivals at the sample rate (the session rate-limits by arrival time).
  const auto t_arrive = Clock::now();
  auto arrival = [&](std::size_t k) { return t_arrive + std::chrono::milliseconds(10 * k); };
  for (std::size_t k = 0; k < 1500; ++k) (*s)->on_sample(samples[k], arrival(k));
  const std::vector<std::uint8_t> state = (*s)->export_state();
  ASSERT_LE(state.size(), kMaxStateBytes);
  RecordProperty("state_bytes", static_cast<int>(state.size()));
  auto r = VehicleSession::import_state(test_map(), SensorCatalog::builtin(), SessionDefaults{}, "v-1", state);
  ASSERT_TRUE(r.ok()) << r.error();
  const TrackEstimate a = (*s)->tracker().estimate(), b = (*r)->tracker().estimate();
  EXPECT_EQ(a.segment, b.segment);
  EXPECT_NEAR(a.s_m, b.s_m, 1e-9);
  EXPECT_NEAR(a.v_mps, b.v_mps, 1e-9);
  EXPECT_EQ((*r)->last_seq(), std::optional<std::uint64_t>(1499));
  EXPECT_EQ((*r)->counters().samples, 1500u);
  EXPECT_EQ((*r)->counters().accepted, (*s)->counters().accepted);
  // Both continue alike: the next second's estimates stay within a metre.
  for (std::size_t k = 1500; k < 1600; ++k) {
    const EstimateMsg ea = (*s)->on_sample(samples[k], arrival(k));
    const EstimateMsg eb = (*r)->on_sample(samples[k], arrival(k));
    ASSERT_EQ(eb.verdict, 0) << "sample " << k;
    if (ea.segment == eb.segment) {
      EXPECT_NEAR(ea.s_m, eb.s_m, 1.0) << "sample " << k;
    }
  }
}

// With the window match on (the default) its 8 s pitch history alone makes
// the full snapshot overflow the 4096-byte hand-over; the hand-over then
// carries the bank without the history (still the binary snapshot, not the
// compact fix), and the receiver keeps tracking and refills its history.
TEST(SessionState, HandOverWithoutThePitchHistoryStillCarriesTheBank) {
  const Drive dr = drive(3, 30.0);
  auto s = VehicleSession::open(test_map(), SensorCatalog::builtin(), SessionDefaults{}, known_open("v-1", dr));
  ASSERT_TRUE(s.ok()) << s.error();
  const auto samples = samples_of("v-1", dr, 5);
  const auto t_arrive = Clock::now();
  auto arrival = [&](std::size_t k) { return t_arrive + std::chrono::milliseconds(10 * k); };
  for (std::size_t k = 0; k < 1500; ++k) (*s)->on_sample(samples[k], arrival(k));
  const SessionSnapshot snap = (*s)->snapshot();
  ASSERT_TRUE(snap.tracker.history_ready);
  ASSERT_GT(encode_session_snapshot(snap).size(), kMaxStateBytes) << "the full snapshot fits: nothing to test";
  const std::vector<std::uint8_t> state = (*s)->export_state();
  ASSERT_LE(state.size(), kMaxStateBytes);
  ASSERT_GE(state.size(), 4u);
  EXPECT_EQ(std::string(state.begin(), state.begin() + 4), "TLSS") << "fell back to the compact fix";
  RecordProperty("state_bytes", static_cast<int>(state.size()));
  auto r = VehicleSession::import_state(test_map(), SensorCatalog::builtin(), SessionDefaults{}, "v-1", state);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ((*r)->snapshot().tracker.hypotheses.size(), snap.tracker.hypotheses.size());
  EXPECT_FALSE((*r)->snapshot().tracker.history_ready);
  for (std::size_t k = 1500; k < 2500; ++k) {
    const EstimateMsg ea = (*s)->on_sample(samples[k], arrival(k));
    const EstimateMsg eb = (*r)->on_sample(samples[k], arrival(k));
    ASSERT_EQ(eb.verdict, 0) << "sample " << k;
    if (ea.segment == eb.segment) {
      EXPECT_NEAR(ea.s_m, eb.s_m, 1.0) << "sample " << k;
    }
  }
  EXPECT_TRUE((*r)->snapshot().tracker.history_ready);
}

TEST(SessionState, BadBytesAndVersionsAreRejectedWithAReason) {
  auto garbage = VehicleSession::import_state(test_map(), SensorCatalog::builtin(), SessionDefaults{}, "v",
                                              {0xff, 0x00, 0x13});
  ASSERT_FALSE(garbage.ok());
  EXPECT_NE(garbage.error().find("CBOR"), std::string::npos) << garbage.error();
  const std::vector<std::uint8_t> v9 = {0xa1, 0x67, 'v', 'e', 'r', 's', 'i', 'o', 'n', 0x09};  // {"version": 9}
  auto wrong = VehicleSession::import_state(test_map(), SensorCatalog::builtin(), SessionDefaults{}, "v", v9);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.error().find("version 9"), std::string::npos) << wrong.error();
}

/// One sharded manager with its sink; the test plays DDS between two of them.
struct Node {
  std::mutex mu;
  std::condition_variable cv;
  std::vector<EstimateMsg> out;
  std::unique_ptr<RegionOwnership> own;
  std::unique_ptr<SessionManager> mgr;
};

/// Starts `n`'s sharded manager; hand-overs and forwarded samples go to `peer`
/// (the test plays DDS). `route`: the client's partition, from the answers.
void wire(Node& n, Node& peer, const MapRegions& regions, std::atomic<std::uint32_t>& route, const std::string& id) {
  SessionManagerOptions o;
  o.workers = 2;
  o.inactivity_timeout_s = 0;
  o.defaults.input.rate_limit_factor = 0;  // samples are submitted as fast as the test runs
  n.mgr = std::make_unique<SessionManager>(test_map(), SensorCatalog::builtin(), o, [&n, &route](const EstimateMsg& e) {
    if (e.region != kNoRegionId) route = e.region;
    std::lock_guard l(n.mu);
    n.out.push_back(e);
    n.cv.notify_all();
  });
  ShardContext c;
  c.regions = &regions;
  c.ownership = n.own.get();
  c.server_id = id;
  c.handover_sink = [&peer](const HandOverMsg& h) { return peer.mgr->submit(HandOverMsg(h)); };
  c.forward_sink = [&peer](std::uint32_t r, const SampleMsg& m) {
    SampleMsg copy = m;
    copy.region = r;  // arrives in that region's partition
    peer.mgr->submit(std::move(copy));
  };
  n.mgr->enable_sharding(std::move(c));
}

std::size_t answers(Node& n) {
  std::lock_guard l(n.mu);
  return static_cast<std::size_t>(
      std::count_if(n.out.begin(), n.out.end(), [](const EstimateMsg& e) { return e.kind == EstimateKind::kAnswer; }));
}

/// Runs one vehicle across a region border between two managers. `follow`:
/// the "client" switches to the new owner on the hand-over notice; otherwise
/// it keeps writing to the old one, which must forward every later sample.
void run_handover(bool follow) {
  auto regions = MapRegions::split(test_map(), 3);
  ASSERT_TRUE(regions.ok());
  // The first seed whose 40 s drive changes region after 5 s.
  Drive dr;
  std::uint64_t seed = 1;
  for (; seed < 50; ++seed) {
    dr = drive(seed, 40.0);
    bool crosses = false;
    for (std::size_t k = 500; k < dr.samples.size(); ++k)
      crosses = crosses || regions->region_of(dr.samples[k].segment) != regions->region_of(dr.samples[0].segment);
    if (crosses) break;
  }
  ASSERT_LT(seed, 50u);
  const std::uint32_t home = regions->region_of(dr.samples[0].segment);
  std::vector<std::uint32_t> others;
  for (std::uint32_t r = 0; r < 3; ++r)
    if (r != home) others.push_back(r);

  Node a, b;
  a.own = std::make_unique<RegionOwnership>("a");
  b.own = std::make_unique<RegionOwnership>("b");
  std::map<std::uint32_t, std::string> b_holds;
  for (std::uint32_t r : others) b_holds[r] = "b";
  a.own->update(view({home}, {}, b_holds));
  b.own->update(view({others.begin(), others.end()}, {}, {{home, "a"}}));
  std::atomic<std::uint32_t> route{kNoRegionId};  // the client's partition
  auto make = [&](Node& n, Node& peer) { wire(n, peer, *regions, route, &n == &a ? "a" : "b"); };
  make(a, b);
  make(b, a);
  auto owner = [&](std::uint32_t r) -> SessionManager& { return r == home ? *a.mgr : *b.mgr; };
  // The open goes to both; only the start region's owner opens.
  a.mgr->submit(known_open("v-7", dr));
  b.mgr->submit(known_open("v-7", dr));
  for (int i = 0; i < 200 && route == kNoRegionId; ++i) std::this_thread::sleep_for(milliseconds(10));
  ASSERT_EQ(route.load(), home);
  const auto samples = samples_of("v-7", dr, seed + 7);
  for (const SampleMsg& m : samples) {
    SampleMsg copy = m;
    copy.region = follow ? route.load() : home;  // the partition it is published in
    owner(copy.region).submit(std::move(copy));
    if (m.seq % 100 == 0) std::this_thread::sleep_for(milliseconds(2));  // let the router see hand-overs
  }
  for (int i = 0; i < 500 && answers(a) + answers(b) < samples.size(); ++i) std::this_thread::sleep_for(milliseconds(10));
  a.mgr->drain_and_stop();
  b.mgr->drain_and_stop();
  std::vector<int> times(samples.size(), 0);
  std::size_t handovers = 0;
  for (Node* n : {&a, &b})
    for (const EstimateMsg& e : n->out) {
      if (e.kind == EstimateKind::kAnswer && e.seq < times.size()) times[e.seq]++;
      if (e.kind == EstimateKind::kHandedOver) {
        handovers++;
        EXPECT_TRUE(regions->starts_at_border(e.segment)) << "segment " << e.segment;
        EXPECT_EQ(regions->region_of(e.segment), e.region);
      }
    }
  EXPECT_GE(handovers, 1u);
  for (std::size_t k = 0; k < times.size(); ++k) ASSERT_EQ(times[k], 1) << "seq " << k;
  EXPECT_EQ(a.mgr->summary().handovers_out + b.mgr->summary().handovers_out, handovers);
  EXPECT_EQ(a.mgr->summary().handovers_in + b.mgr->summary().handovers_in, handovers);
  if (!follow) {
    EXPECT_GT(a.mgr->summary().forwarded, 0u);
  }
}

TEST(ShardedSessions, HandOverAnswersEverySampleExactlyOnce) { run_handover(true); }

TEST(ShardedSessions, OldOwnerForwardsLateSamplesAndTheyAreAnsweredOnce) { run_handover(false); }

TEST(ShardedSessions, ARegionHandedBackMovesItsSessionAndAnswersEverySampleOnce) {
  // "a", a backup, holds region `home`; "b", its configured owner, has asked it
  // back. Both read `home`'s partition, where the client publishes all along.
  // A third of the way in the key moves to "b" (the views change as the
  // coordinators would make them: "a" first, "b" only at its next registry
  // read, a while later); the session must follow it, each sample answered once.
  auto regions = MapRegions::split(test_map(), 3);
  ASSERT_TRUE(regions.ok());
  const Drive dr = drive(3, 30.0);
  const std::uint32_t home = regions->region_of(dr.samples[0].segment);
  Node a, b;
  a.own = std::make_unique<RegionOwnership>("a");
  b.own = std::make_unique<RegionOwnership>("b");
  a.own->update(view({home}, {}, {}));
  b.own->update(view({}, {home}, {{home, "a"}}));
  std::atomic<std::uint32_t> route{kNoRegionId};
  wire(a, b, *regions, route, "a");
  wire(b, a, *regions, route, "b");
  a.mgr->submit(known_open("v-9", dr));
  for (int i = 0; i < 200 && route == kNoRegionId; ++i) std::this_thread::sleep_for(milliseconds(10));
  ASSERT_EQ(route.load(), home);
  const auto samples = samples_of("v-9", dr, 11);
  const std::size_t transfer = samples.size() / 3, read_back = transfer + 300;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    if (k == transfer) a.own->update(view({}, {}, {{home, "b"}}));
    if (k == read_back) b.own->update(view({home}, {}, {}));
    for (Node* n : {&a, &b}) {
      SampleMsg copy = samples[k];
      copy.region = home;
      n->mgr->submit(std::move(copy));
    }
    if (k % 100 == 0) std::this_thread::sleep_for(milliseconds(2));
  }
  for (int i = 0; i < 500 && answers(a) + answers(b) < samples.size(); ++i) std::this_thread::sleep_for(milliseconds(10));
  a.mgr->drain_and_stop();
  b.mgr->drain_and_stop();
  std::vector<int> times(samples.size(), 0);
  std::uint64_t first_b = samples.size(), last_a = 0;
  for (Node* n : {&a, &b})
    for (const EstimateMsg& e : n->out)
      if (e.kind == EstimateKind::kAnswer && e.seq < times.size()) {
        times[e.seq]++;
        if (n == &b) first_b = std::min<std::uint64_t>(first_b, e.seq);
        if (n == &a) last_a = std::max<std::uint64_t>(last_a, e.seq);
      }
  for (std::size_t k = 0; k < times.size(); ++k) ASSERT_EQ(times[k], 1) << "seq " << k;
  EXPECT_EQ(a.mgr->summary().handovers_out, 1u);
  EXPECT_EQ(b.mgr->summary().handovers_in, 1u);
  // "a" answered up to the hand-back (wherever its queue was when the key
  // moved), "b" from the next sample on.
  EXPECT_GT(last_a, 0u);
  EXPECT_EQ(first_b, last_a + 1);
  EXPECT_EQ(a.mgr->summary().forwarded, 0u);           // "b" reads the partition itself
  EXPECT_GT(a.mgr->summary().dropped_no_session, 0u);  // the samples after the hand-back, "b"'s
}

}  // namespace
}  // namespace terraloc::service
