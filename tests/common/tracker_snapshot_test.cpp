// Tests of tracker snapshots: a restored tracker continues bit for bit like
// the original; damaged, foreign-version or foreign-map snapshots are refused
// with a message naming the problem, never a crash.
#include "track/tracker_snapshot.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "core/random.hpp"
#include "core/crc32.hpp"
#include "map/synth_network.hpp"
#include "map/synth_profile.hpp"
#include "sensor/attitude_sensor.hpp"
#include "sensor/sensor_catalog.hpp"
#include "track/drive_sim.hpp"
#include "track/tracking_run.hpp"

namespace terraloc {
namespace {

const AttitudeMap& test_map() {
  static const AttitudeMap map = default_map();
  return map;
}

/// Measured samples of one simulated drive (stops at intersections, turns).
std::vector<AttitudeSample> drive_samples(const std::string& sensor, std::uint64_t seed, double duration_s,
                                          TruthSample* first, TrackerOptions* opts) {
  auto road = perturbed_map(test_map(), PerturbOptions{}, seed);
  EXPECT_TRUE(road.ok());
  DriveOptions d;
  d.duration_s = duration_s;
  d.stop_probability = 0.5;
  auto drive = simulate_drive(*road, d, seed);
  EXPECT_TRUE(drive.ok());
  AttitudeSensorOptions so;
  so.gyro = SensorCatalog::builtin().find(sensor)->gyro;
  AttitudeSensor pitch(so, 0.01, seed + 10), roll(so, 0.01, seed + 20);
  std::vector<AttitudeSample> out;
  for (const TruthSample& t : drive->samples) {
    AttitudeSample z;
    z.t_s = t.t_s;
    z.pitch_deg = pitch.measure(t.pitch_deg, t.pitch_rate_dps);
    if (std::isfinite(t.roll_deg)) z.roll_deg = roll.measure(t.roll_deg, t.roll_rate_dps);
    out.push_back(z);
  }
  *first = drive->samples.front();
  *opts = tracker_options_for(so, 100.0, TrackerOptions{});
  return out;
}

void expect_same(const TrackEstimate& a, const TrackEstimate& b, std::size_t k) {
  // Bitwise: the restored tracker runs the same arithmetic on the same numbers.
  EXPECT_EQ(a.segment, b.segment) << "sample " << k;
  EXPECT_EQ(std::memcmp(&a.s_m, &b.s_m, sizeof(double)), 0)
      << "sample " << k << ": " << a.s_m << " vs " << b.s_m;
  EXPECT_EQ(std::memcmp(&a.sigma_s_m, &b.sigma_s_m, sizeof(double)), 0) << "sample " << k;
  EXPECT_EQ(std::memcmp(&a.v_mps, &b.v_mps, sizeof(double)), 0) << "sample " << k;
  EXPECT_EQ(std::memcmp(&a.nis, &b.nis, sizeof(double)), 0) << "sample " << k;
  EXPECT_EQ(std::memcmp(&a.nis_average, &b.nis_average, sizeof(double)), 0) << "sample " << k;
  EXPECT_EQ(a.status, b.status) << "sample " << k;
  EXPECT_EQ(a.hypotheses, b.hypotheses) << "sample " << k;
  EXPECT_EQ(a.scale_m, b.scale_m) << "sample " << k;
}

std::unique_ptr<TerrainTracker> round_trip(const TerrainTracker& t) {
  const std::vector<std::uint8_t> bytes = encode_tracker_snapshot(t.snapshot());
  auto decoded = decode_tracker_snapshot(bytes.data(), bytes.size());
  EXPECT_TRUE(decoded.ok()) << (decoded ? "" : decoded.error());
  if (!decoded) return nullptr;
  auto r = TerrainTracker::restore(test_map(), *decoded);
  EXPECT_TRUE(r.ok()) << (r ? "" : r.error());
  return r ? std::move(r).value() : nullptr;
}

// Snapshots taken every 7 s of a 90 s drive with stops and junctions (so in
// standstills, pull-aways and open branches alike): each restored tracker
// gives the original's estimates, bit for bit, for the next 20 s.
// With the windowed re-match on (ADIS16367: it adds hypotheses) the pitch
// history and its clocks are carried too.
TEST(TrackerSnapshot, RestoredTrackerContinuesIdentically) {
  std::size_t rematches = 0;
  for (const auto& [sensor, window] : {std::pair{"tactical", false}, std::pair{"Landmark10", false},
                                       std::pair{"Landmark10", true}, std::pair{"ADIS16367", true}}) {
    TruthSample t0{};
    TrackerOptions opts;
    const auto z = drive_samples(sensor, 5, 90.0, &t0, &opts);
    opts.window.enabled = window;
    TerrainTracker original(test_map(), opts);
    original.start_known(t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0, t0.t_s - 0.01);
    std::size_t checked = 0, branching = 0, stopped = 0;
    // Followers: restored copies that run alongside the original for 20 s.
    std::vector<std::pair<std::size_t, std::unique_ptr<TerrainTracker>>> followers;
    for (std::size_t k = 0; k < z.size(); ++k) {
      const SampleVerdict v = original.step(z[k]);
      for (auto& [since, f] : followers) {
        ASSERT_EQ(f->step(z[k]), v) << sensor << " sample " << k;
        expect_same(original.estimate(), f->estimate(), k);
      }
      std::erase_if(followers, [k](const auto& f) { return k >= f.first + 2000; });
      if (k % 700 != 699 || k + 2000 > z.size()) continue;
      const TrackerSnapshot snap = original.snapshot();
      branching += snap.hypotheses.size() > 1;
      stopped += snap.standstill.stopped;
      auto restored = round_trip(original);
      ASSERT_NE(restored, nullptr);
      followers.emplace_back(k, std::move(restored));
      checked++;
    }
    EXPECT_GE(checked, 8u) << sensor;
    // Also exact against the original itself over the rest of the drive.
    TerrainTracker a(test_map(), opts);
    a.start_known(t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0, t0.t_s - 0.01);
    for (std::size_t k = 0; k < 3000; ++k) a.step(z[k]);
    auto b = round_trip(a);
    ASSERT_NE(b, nullptr);
    for (std::size_t k = 3000; k < z.size(); ++k) {
      ASSERT_EQ(a.step(z[k]), b->step(z[k])) << k;
      expect_same(a.estimate(), b->estimate(), k);
    }
    EXPECT_EQ(a.counters().updates, b->counters().updates);
    EXPECT_EQ(a.counters().accepted, b->counters().accepted);
    EXPECT_EQ(a.decisions().size(), b->decisions().size());
    EXPECT_EQ(a.counters().rematches, b->counters().rematches);
    EXPECT_EQ(a.counters().guard_corrections, b->counters().guard_corrections);
    EXPECT_EQ(a.counters().guard_starts, b->counters().guard_starts);
    const auto ga = a.guard_cluster(), gb = b->guard_cluster();
    ASSERT_EQ(ga.has_value(), gb.has_value());
    if (ga) {
      EXPECT_EQ(std::memcmp(&ga->s_m, &gb->s_m, sizeof(double)), 0) << "the guard's particles differ";
    }
    rematches += original.counters().rematches;
    RecordProperty(std::string(sensor) + "_snapshots_with_branches", static_cast<int>(branching));
    RecordProperty(std::string(sensor) + "_snapshots_stopped", static_cast<int>(stopped));
  }
  EXPECT_GT(rematches, 0u) << "the window-match runs never re-matched: the history was not exercised";
}

// The particle search is not stored: it restarts with its seed, as documented.
TEST(TrackerSnapshot, UnknownStartResumesAsANewSearch) {
  TruthSample t0{};
  TrackerOptions opts;
  const auto z = drive_samples("tactical", 3, 10.0, &t0, &opts);
  TerrainTracker t(test_map(), opts);
  t.start_unknown(t0.t_s - 0.01, 42);
  for (std::size_t k = 0; k < 200; ++k) t.step(z[k]);
  const TrackerSnapshot s = t.snapshot();
  EXPECT_EQ(s.search, SearchPhase::kInitial);
  EXPECT_EQ(s.seed, 42u);
  auto r = round_trip(t);
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->estimate().status, TrackStatus::kInitializing);
  EXPECT_EQ(r->estimate().t_s, t.estimate().t_s);
  EXPECT_EQ(r->step(z[200]), SampleVerdict::kAccepted);
  EXPECT_EQ(r->counters().accepted, t.counters().accepted + 1);
}

// The guard's particle count varies (calm count while calm): snapshots at
// either count restore and continue bit for bit, and the calm count is kept.
TEST(TrackerSnapshot, GuardAtItsCalmCountRoundTrips) {
  TruthSample t0{};
  TrackerOptions opts;
  const auto z = drive_samples("HG1700", 4, 60.0, &t0, &opts);
  opts.guard.calm_count = 64;
  TerrainTracker a(test_map(), opts);
  a.start_known(t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0, t0.t_s - 0.01);
  std::size_t at[2] = {0, 0};
  for (std::size_t k = 0; k < z.size(); ++k) {
    a.step(z[k]);
    if (k % 500 != 250) continue;
    const TrackerSnapshot snap = a.snapshot();
    ASSERT_TRUE(snap.guard_ready);
    const std::size_t n = snap.guard.cloud.size();
    ASSERT_TRUE(n == opts.guard.count || n == 64u) << n;
    at[n == 64u]++;
    auto b = round_trip(a);
    ASSERT_NE(b, nullptr);
    EXPECT_EQ(b->snapshot().options.guard.calm_count, 64u);
    for (std::size_t j = k + 1; j < std::min(z.size(), k + 400); ++j) {
      ASSERT_EQ(a.step(z[j]), b->step(z[j])) << j;
      expect_same(a.estimate(), b->estimate(), j);
    }
    const auto ga = a.guard_cluster(), gb = b->guard_cluster();
    ASSERT_TRUE(ga && gb);
    EXPECT_EQ(std::memcmp(&ga->s_m, &gb->s_m, sizeof(double)), 0) << "the guard's particles differ";
    k = std::min(z.size(), k + 400) - 1;
  }
  EXPECT_GT(at[1], 0u) << "never calm: the test does not test the calm count";
  EXPECT_GT(at[0], 0u);
}

// With the guard's stop proposal (--guard-stops) the particles' phases and
// decelerations round-trip: a restored tracker continues bit for bit
// through stops, and its stop counters carry over.
TEST(TrackerSnapshot, GuardStopPhasesRoundTrip) {
  TruthSample t0{};
  TrackerOptions opts;
  const auto z = drive_samples("ADIS16367", 4, 60.0, &t0, &opts);
  opts.guard.stops = true;
  TerrainTracker a(test_map(), opts);
  a.start_known(t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0, t0.t_s - 0.01);
  std::size_t phased = 0;
  for (std::size_t k = 0; k < z.size(); ++k) {
    a.step(z[k]);
    if (k % 1000 != 500) continue;
    const TrackerSnapshot snap = a.snapshot();
    ASSERT_TRUE(snap.guard_ready);
    ASSERT_TRUE(snap.guard.cloud.has_phases());
    for (StopPhase p : snap.guard.cloud.phase) phased += p != StopPhase::kFree;
    auto b = round_trip(a);
    ASSERT_NE(b, nullptr);
    EXPECT_TRUE(b->snapshot().options.guard.stops);
    for (std::size_t j = k + 1; j < std::min(z.size(), k + 600); ++j) {
      ASSERT_EQ(a.step(z[j]), b->step(z[j])) << j;
      expect_same(a.estimate(), b->estimate(), j);
    }
    EXPECT_EQ(a.counters().guard_stop_proposals, b->counters().guard_stop_proposals);
    k = std::min(z.size(), k + 600) - 1;
  }
  EXPECT_GT(a.counters().guard_stop_proposals, 0u);
  EXPECT_GT(phased, 0u) << "no particle braking or dwelling in any snapshot: the phases go untested";
}

std::vector<std::uint8_t> sample_bytes() {
  TruthSample t0{};
  TrackerOptions opts;
  const auto z = drive_samples("tactical", 2, 8.0, &t0, &opts);
  opts.guard.count = 32;  // its particles encoded, few enough for the per-byte loops below
  TerrainTracker t(test_map(), opts);
  t.start_known(t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0, t0.t_s - 0.01);
  for (const auto& s : z) t.step(s);
  return encode_tracker_snapshot(t.snapshot());
}

// A snapshot without the guard's particles (what a hand-over over 4096 bytes
// sends) restores with a guard drawn anew around the best hypothesis: one
// more guard start, its cluster near the bank, and bytes 28 per particle fewer.
TEST(TrackerSnapshot, WithoutTheGuardItIsDrawnAnewAroundTheBest) {
  TruthSample t0{};
  TrackerOptions opts;
  const auto z = drive_samples("tactical", 3, 30.0, &t0, &opts);
  TerrainTracker t(test_map(), opts);
  t.start_known(t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0, t0.t_s - 0.01);
  for (const auto& s : z) t.step(s);
  TrackerSnapshot snap = t.snapshot();
  ASSERT_TRUE(snap.guard_ready);
  const std::size_t full = encode_tracker_snapshot(snap).size();
  snap.guard_ready = false;
  snap.guard = GuardFilter::State{};
  const std::vector<std::uint8_t> bytes = encode_tracker_snapshot(snap);
  EXPECT_GE(full - bytes.size(), 28 * opts.guard.count);
  auto d = decode_tracker_snapshot(bytes.data(), bytes.size());
  ASSERT_TRUE(d.ok()) << d.error();
  auto r = TerrainTracker::restore(test_map(), *d);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ((*r)->counters().guard_starts, t.counters().guard_starts + 1);
  const auto k = (*r)->guard_cluster();
  ASSERT_TRUE(k.has_value());
  const TrackEstimate e = t.estimate();
  EXPECT_EQ(k->segment, e.segment);
  EXPECT_NEAR(k->s_m, e.s_m, 3.0);
  // And a guard in a snapshot whose options turn it off is refused.
  TrackerSnapshot bad = t.snapshot();
  bad.options.guard.enabled = false;
  auto rb = TerrainTracker::restore(test_map(), bad);
  ASSERT_FALSE(rb.ok());
  EXPECT_NE(rb.error().find("guard"), std::string::npos) << rb.error();
  bad = t.snapshot();
  bad.guard.cloud.seg[0] = 999999;
  rb = TerrainTracker::restore(test_map(), bad);
  ASSERT_FALSE(rb.ok());
  EXPECT_NE(rb.error().find("guard particle"), std::string::npos) << rb.error();
}

// The server's checkpoint: a snapshot without the guard's particles, encoded
// and decoded, restores to the same tracker as the snapshot restored directly
// (the restart test's replica), and both continue identically — with the
// guard's stop proposal (the default) through stops.
TEST(TrackerSnapshot, WithoutTheGuardEncodedRestoresAsDirectly) {
  TruthSample t0{};
  TrackerOptions opts;
  const auto z = drive_samples("ADIS16367", 4, 60.0, &t0, &opts);
  ASSERT_TRUE(opts.guard.stops);
  TerrainTracker t(test_map(), opts);
  t.start_known(t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0, t0.t_s - 0.01);
  const std::size_t cut = z.size() / 2;
  for (std::size_t k = 0; k < cut; ++k) t.step(z[k]);
  const TrackerSnapshot snap = t.snapshot(/*with_guard=*/false);
  const std::vector<std::uint8_t> bytes = encode_tracker_snapshot(snap);
  auto d = decode_tracker_snapshot(bytes.data(), bytes.size());
  ASSERT_TRUE(d.ok()) << d.error();
  auto direct = TerrainTracker::restore(test_map(), snap);
  auto decoded = TerrainTracker::restore(test_map(), *d);
  ASSERT_TRUE(direct.ok()) << direct.error();
  ASSERT_TRUE(decoded.ok()) << decoded.error();
  std::size_t differ = 0;
  for (std::size_t k = cut; k < z.size(); ++k) {
    (*direct)->step(z[k]);
    (*decoded)->step(z[k]);
    const TrackEstimate a = (*direct)->estimate(), b = (*decoded)->estimate();
    if (a.segment != b.segment || std::memcmp(&a.s_m, &b.s_m, sizeof(double)) != 0) {
      if (differ++ == 0) ADD_FAILURE() << "first difference at sample " << k << ": " << a.s_m << " vs " << b.s_m;
    }
  }
  EXPECT_EQ(differ, 0u);
}

TEST(TrackerSnapshot, EveryTruncationIsRefused) {
  const auto bytes = sample_bytes();
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    auto r = decode_tracker_snapshot(bytes.data(), n);
    ASSERT_FALSE(r.ok()) << n;
    EXPECT_NE(r.error().find("tracker snapshot"), std::string::npos) << r.error();
  }
}

TEST(TrackerSnapshot, FlippedBitFailsTheCrc) {
  auto bytes = sample_bytes();
  bytes[bytes.size() / 2] ^= 0x10;
  auto r = decode_tracker_snapshot(bytes.data(), bytes.size());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("CRC-32"), std::string::npos) << r.error();
}

/// Recomputes the CRC after editing the payload (a damaged but well-framed blob).
void reseal(std::vector<std::uint8_t>& b) {
  const std::uint32_t c = crc32(b.data(), b.size() - 4);
  for (int i = 0; i < 4; ++i)
    b[b.size() - 4 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(c >> (8 * i));
}

TEST(TrackerSnapshot, OtherVersionAndMagicAreNamed) {
  auto bytes = sample_bytes();
  auto v4 = bytes;
  v4[4] = kTrackerSnapshotVersion + 1;
  reseal(v4);
  auto r = decode_tracker_snapshot(v4.data(), v4.size());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("version " + std::to_string(kTrackerSnapshotVersion + 1)), std::string::npos)
      << r.error();
  auto m = bytes;
  m[0] = 'X';
  r = decode_tracker_snapshot(m.data(), m.size());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("magic"), std::string::npos) << r.error();
}

// Random edits with a valid CRC (what a fuzzer produces): an error or a
// snapshot that restore() validates, never a crash (also run in the ASan +
// UBSan build, TERRALOC_SANITIZE=1 scripts/test).
TEST(TrackerSnapshot, ResealedGarbageNeverCrashes) {
  const auto bytes = sample_bytes();
  Rng rng(11);
  std::size_t refused = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    auto b = bytes;
    const int edits = 1 + static_cast<int>(rng.next_u64() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = 12 + rng.next_u64() % (b.size() - 16);
      b[at] = static_cast<std::uint8_t>(rng.next_u64());
    }
    reseal(b);
    auto d = decode_tracker_snapshot(b.data(), b.size());
    if (!d) {
      refused++;
      EXPECT_FALSE(d.error().empty());
      continue;
    }
    auto t = TerrainTracker::restore(test_map(), *d);
    if (!t) {
      refused++;
      continue;
    }
    AttitudeSample z;
    z.t_s = d->t_s + 0.01;
    z.pitch_deg = 0.5;
    (void)(*t)->step(z);
    (void)(*t)->estimate();
  }
  EXPECT_GT(refused, 0u);
}

TEST(TrackerSnapshot, RestoreOnAnotherMapIsRefused) {
  const auto bytes = sample_bytes();
  auto d = decode_tracker_snapshot(bytes.data(), bytes.size());
  ASSERT_TRUE(d.ok()) << d.error();
  auto other = perturbed_map(test_map(), PerturbOptions{}, 99);
  ASSERT_TRUE(other.ok());
  auto r = TerrainTracker::restore(*other, *d);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("another map"), std::string::npos) << r.error();
}

TEST(TrackerSnapshot, InconsistentContentIsNamed) {
  const auto bytes = sample_bytes();
  auto d = decode_tracker_snapshot(bytes.data(), bytes.size());
  ASSERT_TRUE(d.ok());
  TrackerSnapshot s = *d;
  s.hypotheses[0].path_segments[0] = 999999;
  auto r = TerrainTracker::restore(test_map(), s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("not in the map"), std::string::npos) << r.error();
  s = *d;
  s.hypotheses[0].P[4] = NAN;
  r = TerrainTracker::restore(test_map(), s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("covariance"), std::string::npos) << r.error();
}

}  // namespace
}  // namespace terraloc
