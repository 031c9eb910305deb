// Offline tracking of recorded drives: truth projection, scoring, the
// real-road model on a synthetic recorded log and on the real I-376 passes.
#include "track/recorded_run.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "common/shared_data.hpp"
#include "core/random.hpp"
#include "map/map_builder.hpp"
#include "map/survey_import.hpp"
#include "sensor/sensor_catalog.hpp"
#include "track/global_matcher.hpp"
#include "track/tracking_run.hpp"

namespace terraloc {
namespace {

constexpr double kRoadM = 3000.0;

/// A straight 3 km road east of (40.4 N, 79.9 W) with hills of several
/// wavelengths, carrying a surveyed map's mismatch model.
AttitudeMap straight_road() {
  MapBuilder b(GeoOrigin{40.4, -79.9, 200.0}, 0.5);
  const NodeId a = b.add_node({0, 0}), e = b.add_node({kRoadM, 0});
  SegmentSpec spec;
  spec.start = a;
  spec.end = e;
  spec.polyline = {{0, 0}, {kRoadM, 0}};
  spec.name = "road";
  for (double s = 0; s <= kRoadM + 1e-9; s += 0.5)
    spec.pitch_deg.push_back(static_cast<float>(1.5 * std::sin(s / 110.0) + 0.8 * std::sin(s / 23.0 + 1.0) +
                                                0.4 * std::sin(s / 7.0 + 2.0) + 2.0 * std::sin(s / 700.0)));
  EXPECT_TRUE(b.add_segment(spec).ok());
  b.set_mismatch(SurveyOptions{}.single_pass_mismatch);
  auto m = b.build();
  EXPECT_TRUE(m.ok()) << m.error();
  return std::move(m).value();
}

/// A recorded drive at 10 Hz and v m/s from s0: pitch = map + 0.15° offset +
/// 0.1° white noise, the odometer's speed, the truth as lat/lon of the map.
io::AttitudeLog recorded_drive(const AttitudeMap& map, double s0, double v, double seconds, std::uint64_t seed) {
  io::AttitudeLog log;
  log.has_roll = false;
  log.has_speed = log.has_truth = true;
  Rng rng(seed);
  for (double t = 0; t <= seconds + 1e-9; t += 0.1) {
    const double s = s0 + v * t;
    io::AttitudeLogRow r;
    r.t_s = t;
    r.pitch_deg = map.pitch(0, std::min(s, kRoadM)).value_deg + 0.15 + 0.1 * rng.normal();
    r.roll_deg = r.yaw_deg = NAN;
    r.speed_mps = v;
    const LatLon ll = map.latlon(0, std::min(s, kRoadM));
    // Past the map's end the truth continues straight east.
    const double past = std::max(0.0, s - kRoadM);
    r.lat_deg = ll.lat_deg;
    r.lon_deg = ll.lon_deg + past / (111320.0 * std::cos(40.4 * M_PI / 180.0));
    log.rows.push_back(r);
  }
  log.rows_read = log.rows.size();
  return log;
}

RecordedRunOptions options_for(const char* sensor, double rate_hz = 10.0) {
  RecordedRunOptions o;
  AttitudeSensorOptions so;
  so.gyro = SensorCatalog::builtin().find(sensor)->gyro;
  o.tracker = tracker_options_for(so, rate_hz, TrackerOptions{});
  o.rate_hz = rate_hz;
  o.keep_series = true;
  return o;
}

TEST(MapProjector, ProjectsOntoTheCentrelineAndRefusesPointsOffItsEnds) {
  const AttitudeMap map = straight_road();
  const MapProjector p(map);
  const LatLon at100 = map.latlon(0, 100.0);
  const LatLon north = {at100.lat_deg + 2.0 / 111130.0, at100.lon_deg};  // ~2 m north
  auto q = p.project(north, 5.0);
  ASSERT_TRUE(q.has_value());
  EXPECT_EQ(q->segment, 0u);
  EXPECT_NEAR(q->s_m, 100.0, 0.05);
  EXPECT_NEAR(q->lateral_m, 2.0, 0.05);
  EXPECT_FALSE(p.project(north, 1.0).has_value()) << "farther than max_lateral_m";
  const Eigen::Vector2d west(-1.0, 0.0);
  EXPECT_FALSE(p.project(north, 5.0, &west).has_value()) << "against the segment's direction";
  const LatLon before = map.latlon(0, 0.0);
  EXPECT_FALSE(p.project({before.lat_deg, before.lon_deg - 10.0 / 85000.0}, 5.0).has_value())
      << "10 m before the start";
  EXPECT_FALSE(p.project({NAN, 0.0}, 5.0).has_value());
}

TEST(RecordedRun, KnownStartOnASyntheticRecordedDriveIsSubMetre) {
  const AttitudeMap map = straight_road();
  auto r = run_recorded(map, recorded_drive(map, 50.0, 20.0, 120.0, 1), options_for("HG1700"));
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_FALSE(r->lost);
  EXPECT_GT(r->scored, 1000u);
  EXPECT_LT(r->median_abs_error_m, 1.0);
  EXPECT_LT(r->p95_abs_error_m, 3.0);
  EXPECT_TRUE(std::isfinite(r->nis_mean));
  EXPECT_GT(r->nis_in_band, 0.8) << "the adapted R keeps the innovations in their 95 % band";
}

TEST(RecordedRun, OdometerOnlyRowsBridgeAFifteenSecondAttitudeGap) {
  const AttitudeMap map = straight_road();
  io::AttitudeLog log = recorded_drive(map, 50.0, 20.0, 120.0, 2);
  std::size_t dropped = 0;
  for (auto& row : log.rows)
    if (row.t_s > 50.0 && row.t_s < 65.0) row.pitch_deg = NAN, ++dropped;  // the RTK attitude is gone, speed is not
  auto r = run_recorded(map, log, options_for("HG1700"));
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->counters.odometer_only, dropped);
  EXPECT_FALSE(r->lost);
  EXPECT_LT(r->p95_abs_error_m, 3.0);
  EXPECT_LT(r->scored, r->samples) << "odometer-only rows are not scored";
}

// A known start from the truth begins at the first row with attitude: the
// rows before it (their quality failed: an RTK float position, here 6 m
// ahead) are skipped, not taken for the start.
TEST(RecordedRun, KnownStartFromTheTruthSkipsTheRowsWithoutAttitude) {
  const AttitudeMap map = straight_road();
  io::AttitudeLog log = recorded_drive(map, 50.0, 20.0, 60.0, 3);
  std::size_t before = 0;
  for (auto& row : log.rows)
    if (row.t_s < 5.0) {
      row.pitch_deg = NAN;  // odometer-only: its position is a float fix, 6 m off
      row.lon_deg += 6.0 / (111320.0 * std::cos(40.4 * M_PI / 180.0));
      ++before;
    }
  auto r = run_recorded(map, log, options_for("HG1700"));
  ASSERT_TRUE(r.ok()) << r.error();
  // (The first fixed row may go too: its heading, from its neighbours, points
  // back to the float fix 6 m ahead, and the projector refuses it.)
  EXPECT_GE(r->skipped_before_map, before);
  EXPECT_LE(r->skipped_before_map, before + 1);
  EXPECT_EQ(r->samples, log.rows.size() - r->skipped_before_map);
  ASSERT_FALSE(r->series.empty());
  const auto first = std::find_if(r->series.begin(), r->series.end(),
                                  [](const auto& p) { return std::isfinite(p.error_m); });
  ASSERT_NE(first, r->series.end());
  EXPECT_LT(std::abs(first->error_m), 0.5) << "started where the first fixed row is, not 6 m ahead";
  EXPECT_LT(r->median_abs_error_m, 1.0);
}

TEST(RecordedRun, AGapWithNoSamplesIsBridgedByTheSpeedModel) {
  const AttitudeMap map = straight_road();
  io::AttitudeLog log = recorded_drive(map, 50.0, 20.0, 120.0, 3);
  std::erase_if(log.rows, [](const io::AttitudeLogRow& row) { return row.t_s > 50.0 && row.t_s < 62.0; });
  auto r = run_recorded(map, log, options_for("HG1700"));
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_FALSE(r->lost);
  EXPECT_LT(r->median_abs_error_m, 1.5);
  EXPECT_LT(r->final_abs_error_m, 3.0);
}

TEST(RecordedRun, AVehicleDrivingOffADeadEndIsNotHeldAtTheEnd) {
  const AttitudeMap map = straight_road();
  // From 2500 m at 25 m/s for 60 s: the map ends after 20 s, the drive goes on 1000 m.
  auto r = run_recorded(map, recorded_drive(map, 2500.0, 25.0, 60.0, 4), options_for("HG1700"));
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_GE(r->counters.off_map, 1u);
  const RecordedSeriesPoint& last = r->series.back();
  EXPECT_NE(last.status, TrackStatus::kTracking) << "no tracking claim 1 km past the end of the map";
  EXPECT_LT(r->max_abs_error_m, 5.0) << "while on the map it tracked";
}

TEST(RecordedRun, AdaptationCorrectsADatasheetThatIsTooOptimistic) {
  const AttitudeMap map = straight_road();
  io::AttitudeLog log = recorded_drive(map, 50.0, 20.0, 120.0, 5);
  Rng rng(55);
  for (auto& row : log.rows) row.pitch_deg += 0.5 * rng.normal();  // ~0.5° of noise the model does not know
  // The synthetic model (0.025° of map mismatch) and the HG1700's datasheet
  // claim ~0.03° of white noise; the log has 0.5°.
  RecordedRunOptions o = options_for("HG1700");
  o.tracker.use_map_mismatch = false;
  o.tracker.map_offset_std_deg = 0.2;
  o.tracker.adapt_r = false;
  auto fixed = run_recorded(map, log, o);
  o.tracker.adapt_r = true;
  auto r = run_recorded(map, log, o);
  ASSERT_TRUE(r.ok() && fixed.ok());
  EXPECT_GT(r->series.back().r_scale, 20.0) << "the white variance grew to what the innovations show";
  EXPECT_GT(fixed->nis_mean, 10.0) << "without adaptation the innovations say the model is wrong";
  EXPECT_LT(r->nis_mean, 0.3 * fixed->nis_mean) << "adapted " << r->nis_mean << ", fixed " << fixed->nis_mean;
  EXPECT_GT(r->nis_in_band, fixed->nis_in_band);
  EXPECT_FALSE(r->lost);
}

TEST(RecordedRun, WithoutATruthTrackNothingIsScoredAndAStartIsNeeded) {
  const AttitudeMap map = straight_road();
  io::AttitudeLog log = recorded_drive(map, 50.0, 20.0, 20.0, 6);
  log.has_truth = false;
  auto r = run_recorded(map, log, options_for("HG1700"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("no known start"), std::string::npos) << r.error();
  RecordedRunOptions o = options_for("HG1700");
  o.start = RecordedStart{0, 48.0, 5.0, 20.0, 2.0};
  r = run_recorded(map, log, o);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->scored, 0u);
  EXPECT_EQ(r->series.size(), log.rows.size());
  EXPECT_FALSE(r->lost);
}

TEST(RecordedRun, UnknownStartWithAnOdometerIsFoundByTheGlobalMatchWithinTwoKilometres) {
  const AttitudeMap map = straight_road();
  RecordedRunOptions o = options_for("HG1700");
  o.unknown_start = true;
  auto r = run_recorded(map, recorded_drive(map, 200.0, 20.0, 130.0, 7), o);
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_TRUE(r->converged);
  EXPECT_LT(r->converged_after_m, 2000.0);
  EXPECT_GE(r->converged_after_m, GlobalMatchOptions{}.min_window_m - 1.0) << "not before the window's minimum";
  EXPECT_FALSE(r->lost);
  EXPECT_LT(r->median_abs_error_m, 1.0) << "the fix is right and the bank then tracks";
}

MismatchModel white_mismatch(double std_deg, double length_m) {
  MismatchModel m;
  m.known = true;
  m.white_std_deg = std_deg;
  m.white_length_m = length_m;
  return m;
}

TEST(GlobalMatcher, StaysSilentWithoutAnOdometerAndOnAFeaturelessRoad) {
  const AttitudeMap map = straight_road();
  GlobalMatcher g(map, GlobalMatchOptions{}, white_mismatch(0.25, 50.0));
  for (double t = 0.1; t < 100.0; t += 0.1) g.step(t, 0.1, map.pitch(0, 20.0 * t).value_deg, NAN);
  EXPECT_FALSE(g.fix().has_value());
  EXPECT_EQ(g.driven_m(), 0.0);
  // A flat road: every candidate fits the same, no decision.
  MapBuilder b(GeoOrigin{}, 0.5);
  const NodeId a = b.add_node({0, 0}), e = b.add_node({3000, 0});
  SegmentSpec flat{a, e, {{0, 0}, {3000, 0}}, std::vector<float>(6001, 1.0f), {}, "flat", 0.0, {}};
  ASSERT_TRUE(b.add_segment(flat).ok());
  auto fm = b.build();
  ASSERT_TRUE(fm.ok());
  GlobalMatcher h(*fm, GlobalMatchOptions{}, white_mismatch(0.25, 50.0));
  for (double t = 0.1; t < 100.0; t += 0.1) h.step(t, 0.1, 1.0, 20.0);
  EXPECT_FALSE(h.fix().has_value());
  EXPECT_GT(h.driven_m(), 1900.0);
}

TEST(GlobalMatcher, ItsChiSquareIsCalibratedOnTheMismatchItsModelDescribes) {
  // The drive = map + a Gauss-Markov offset (0.2° over 300 m) + a correlated
  // rest (0.25° over 50 m), both in distance: at the true end position the
  // exact likelihood's χ² is about one per block (the earlier statistic,
  // each block weighed alone with its variance inflated per correlation
  // length, read ~0.04 per block there: ~25× less decisive); 40 m off it is
  // far larger.
  const AttitudeMap map = straight_road();
  MismatchModel m = white_mismatch(0.25, 50.0);
  m.offset_std_deg = 0.2;
  m.offset_length_m = 300.0;
  GlobalMatchOptions o;
  o.period_s = 1e9;  // no search: only the score is looked at
  double per_block_sum = 0.0, off_sum = 0.0;
  const int runs = 20;
  for (int seed = 0; seed < runs; ++seed) {
    GlobalMatcher g(map, o, m);
    Rng rng(900 + static_cast<std::uint64_t>(seed));
    const double v = 25.0, dt = 0.1, ds = v * dt;
    const double fo = std::exp(-ds / 300.0), fw = std::exp(-ds / 50.0);
    double off = 0.2 * rng.normal(), rest = 0.25 * rng.normal();
    const double s0 = 100.0;
    double s = s0;
    for (double t = dt; s < s0 + 2000.0; t += dt) {
      s += ds;
      off = fo * off + 0.2 * std::sqrt(1 - fo * fo) * rng.normal();
      rest = fw * rest + 0.25 * std::sqrt(1 - fw * fw) * rng.normal();
      g.step(t, dt, map.pitch(0, s).value_deg + 0.7 + off + rest, v);
    }
    const double truth = g.score(0, s);
    ASSERT_TRUE(std::isfinite(truth));
    per_block_sum += truth / static_cast<double>(g.valid_blocks());
    off_sum += g.score(0, s + 40.0) / static_cast<double>(g.valid_blocks());
  }
  EXPECT_GT(per_block_sum / runs, 0.5);
  EXPECT_LT(per_block_sum / runs, 1.5) << "about one per block where the model is the truth";
  EXPECT_GT(off_sum / runs, 4.0 * per_block_sum / runs) << "40 m off the shape no longer fits";
}

TEST(GlobalMatcher, AnOdometerReadingLongIsMatchedOverItsScale) {
  // The odometer reads 0.8 % long: without the scale search the far end of a
  // 2 km window sits 16 m off the map; with it the right place scores as
  // well as an exact odometer does.
  const AttitudeMap map = straight_road();
  const MismatchModel m = white_mismatch(0.1, 20.0);
  auto final_score = [&](int scale_steps, double odometer_scale) {
    GlobalMatchOptions o;
    o.period_s = 1e9;
    o.scale_steps = scale_steps;
    GlobalMatcher g(map, o, m);
    Rng rng(31);
    double s = 300.0;
    for (double t = 0.1; s < 2400.0; t += 0.1) {
      s += 2.5;
      g.step(t, 0.1, map.pitch(0, s).value_deg + 0.05 * rng.normal(), 25.0 * odometer_scale);
    }
    return g.score(0, s) / static_cast<double>(g.valid_blocks());
  };
  const double exact = final_score(2, 1.0), long_searched = final_score(2, 1.008),
               long_unsearched = final_score(0, 1.008);
  EXPECT_LT(long_searched, 2.0 * exact + 0.5) << "exact " << exact << ", 0.8 % long " << long_searched;
  EXPECT_GT(long_unsearched, 5.0 * long_searched) << "without the search the stretched window does not fit";
}

TEST(GlobalMatcher, ASearchOffTheCallersThreadGivesTheSameFixAtTheSameSample) {
  // The search runs in the background and its verdict is taken
  // verdict_delay_s later; computed on the caller's thread instead, the fix is the same, at
  // the same sample, and it sits where the vehicle is then (moved on by the
  // distance driven while the search ran), not where it was.
  const AttitudeMap map = straight_road();
  const MismatchModel m = white_mismatch(0.1, 20.0);
  struct Seen {
    int sample = -1;
    double truth = NAN;
    std::optional<ParticleFix> fix;
  };
  auto drive = [&](bool background) {
    GlobalMatchOptions o;
    o.background = background;
    GlobalMatcher g(map, o, m);
    Rng rng(77);
    Seen seen;
    double s = 150.0;
    int i = 0;
    for (double t = 0.1; s < 4000.0 && !seen.fix; t += 0.1, ++i) {
      s += 2.5;
      g.step(t, 0.1, map.pitch(0, s).value_deg + 0.05 * rng.normal(), 25.0);
      if (g.fix()) seen = {i, s, g.fix()};
    }
    return seen;
  };
  const Seen bg = drive(true), inl = drive(false);
  ASSERT_TRUE(bg.fix.has_value());
  ASSERT_TRUE(inl.fix.has_value());
  EXPECT_EQ(bg.sample, inl.sample);
  EXPECT_EQ(bg.fix->segment, inl.fix->segment);
  EXPECT_EQ(bg.fix->s_m, inl.fix->s_m);
  EXPECT_EQ(bg.fix->sigma_s_m, inl.fix->sigma_s_m);
  const double lag_m = GlobalMatchOptions{}.verdict_delay_s * 25.0;  // what the vehicle drove meanwhile
  ASSERT_GT(lag_m, 10.0);
  EXPECT_LT(std::abs(bg.fix->s_m - bg.truth), 0.25 * lag_m)
      << "fix " << bg.fix->s_m << ", vehicle at " << bg.truth << " (a fix left at the search's time would be "
      << lag_m << " m behind)";
}

TEST(GlobalMatcher, ItsOptionsAreChecked) {
  GlobalMatchOptions o;
  EXPECT_TRUE(o.IsValid().ok());
  o.scale_steps = -1;
  EXPECT_FALSE(o.IsValid().ok());
  o = {};
  o.scale_step = 0.05;
  o.scale_steps = 5;
  EXPECT_NE(o.IsValid().error().find("scale_step"), std::string::npos) << o.IsValid().error();
  o = {};
  o.mode_halfwidth_m = 0;
  EXPECT_FALSE(o.IsValid().ok());
  o = {};
  o.verdict_delay_s = o.period_s;  // the next search would start before this one's verdict
  EXPECT_NE(o.IsValid().error().find("verdict_delay_s"), std::string::npos);
}

TEST(AttitudeLog, QualityColumnDropsRowsOrKeepsTheirSpeed) {
  const std::string csv =
      "t_s,pitch_deg,speed_mps,lat_deg,lon_deg,rtk_fixed\n"
      "0.0,1.0,10,40.4,-79.9,1\n"
      "0.1,9.0,10,40.4,-79.9,0\n"
      "0.2,1.2,10,40.4,-79.9,1\n";
  std::istringstream a(csv);
  auto dropped = io::parse_attitude_log(a, io::AttitudeLogOptions{"rtk_fixed", false, 0.0});
  ASSERT_TRUE(dropped.ok()) << dropped.error();
  EXPECT_EQ(dropped->rows.size(), 2u);
  EXPECT_EQ(dropped->dropped_quality, 1u);
  EXPECT_TRUE(dropped->has_truth);
  std::istringstream b(csv);
  auto kept = io::parse_attitude_log(b, io::AttitudeLogOptions{"rtk_fixed", true, 0.0});
  ASSERT_TRUE(kept.ok()) << kept.error();
  ASSERT_EQ(kept->rows.size(), 3u);
  EXPECT_TRUE(std::isnan(kept->rows[1].pitch_deg));
  EXPECT_DOUBLE_EQ(kept->rows[1].speed_mps, 10.0);
  EXPECT_EQ(kept->odometer_only, 1u);
  std::istringstream c(csv);
  auto missing = io::parse_attitude_log(c, io::AttitudeLogOptions{"fix_quality", false});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("no quality column 'fix_quality'"), std::string::npos) << missing.error();
  std::istringstream d("t_s,pitch_deg,q\n0,1,0\n0.1,1,0\n");
  auto none = io::parse_attitude_log(d, io::AttitudeLogOptions{"q", false});
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.error().find("all 2 rows fail the quality column 'q'"), std::string::npos) << none.error();
  std::istringstream e("t_s,pitch_deg,lat_deg\n0,1,40\n");
  EXPECT_FALSE(io::parse_attitude_log(e, io::AttitudeLogOptions{}).ok()) << "lat without lon";
}

// The guard band: rows passing the quality column within quality_guard_s of
// a failing one fail too (their attitude is not used; with keep_failed_speed
// their speed is), the rows farther away are untouched, and 0 turns it off.
TEST(AttitudeLog, RowsNextToAQualityFailureFailToo) {
  std::string csv = "t_s,pitch_deg,speed_mps,rtk_fixed\n";
  for (int k = 0; k <= 40; ++k)  // 10 Hz; rows 20-22 (t 2.0-2.2 s) fail
    csv += fmt::format("{:.1f},{},10,{}\n", 0.1 * k, k >= 17 && k <= 24 ? 3.0 : 1.0, k >= 20 && k <= 22 ? 0 : 1);
  std::istringstream a(csv);
  auto log = io::parse_attitude_log(a, io::AttitudeLogOptions{"rtk_fixed", true, 0.55});
  ASSERT_TRUE(log.ok()) << log.error();
  ASSERT_EQ(log->rows.size(), 41u) << "every row keeps its speed";
  EXPECT_EQ(log->guarded, 10u) << "t 1.5-1.9 s and 2.3-2.7 s";
  EXPECT_EQ(log->odometer_only, 13u);
  for (const auto& r : log->rows) {
    const bool near = r.t_s > 1.45 && r.t_s < 2.75;
    EXPECT_EQ(std::isnan(r.pitch_deg), near) << "t " << r.t_s;
    if (!near) {
      EXPECT_DOUBLE_EQ(r.pitch_deg, 1.0) << "t " << r.t_s;
    }
  }
  std::istringstream b(csv);
  auto off = io::parse_attitude_log(b, io::AttitudeLogOptions{"rtk_fixed", false, 0.0});
  ASSERT_TRUE(off.ok()) << off.error();
  EXPECT_EQ(off->guarded, 0u);
  EXPECT_EQ(off->rows.size(), 38u);
  EXPECT_EQ(off->dropped_quality, 3u);
  std::istringstream c(csv);
  auto bad = io::parse_attitude_log(c, io::AttitudeLogOptions{"rtk_fixed", false, -1.0});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("quality guard band must be within [0, 60] s"), std::string::npos) << bad.error();
  std::istringstream d(csv);
  auto untouched = io::parse_attitude_log(d, io::AttitudeLogOptions{"", false, 5.0});
  ASSERT_TRUE(untouched.ok()) << untouched.error();
  EXPECT_EQ(untouched->guarded, 0u) << "no quality column, no guard band";
  EXPECT_EQ(untouched->rows.size(), 41u);
}

// The real passes: map from the 13:15 eastbound pass, drive the 13:48 one
// (rtk_fixed attitude with its 1 s guard band, odometer, known start).
// Measured with this build (bench/real_roads.sh): HG1700 median 0.34 m, p95
// 0.92 m, max 4.7 m (0.47 / 4.99 / 5.75 m without the guard band).
TEST(RecordedRun, RealI376PassTrackedAgainstTheMapOfAnotherPass) {
  const std::string dir = test_data::shared_data("i376-parkway");
  TERRALOC_REQUIRE_SHARED_DATA(dir, "i376-parkway");
  auto imp = test_data::import_i376(dir, {"i376_2024-07-11-13-15-43"});
  ASSERT_TRUE(imp.ok()) << imp.error();
  std::ifstream in(dir + "i376_2024-07-11-13-48-30.csv");
  auto log = io::parse_attitude_log(in, io::AttitudeLogOptions{"rtk_fixed", true});
  ASSERT_TRUE(log.ok()) << log.error();
  auto r = run_recorded(imp->map, *log, options_for("HG1700"));
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_FALSE(r->lost);
  EXPECT_GT(r->scored, 4000u);
  EXPECT_LT(r->median_abs_error_m, 1.0);
  EXPECT_LT(r->p95_abs_error_m, 3.0);
  EXPECT_LT(r->max_abs_error_m, 8.0);
}

// Several passes merged into one road: the variance between them stored per
// sample, the mismatch model measured (bench/real_roads.sh: 0.32° RMS
// between two eastbound passes), and a held-out pass tracked against it.
TEST(RecordedRun, MapMergedFromThreeRealPassesTracksTheFourth) {
  const std::string dir = test_data::shared_data("i376-parkway");
  TERRALOC_REQUIRE_SHARED_DATA(dir, "i376-parkway");
  auto imp = test_data::import_i376(
      dir, {"i376_2024-07-11-12-04-46", "i376_2024-07-11-12-41-42", "i376_2024-07-11-13-15-43"}, true);
  ASSERT_TRUE(imp.ok()) << imp.error();
  const AttitudeMap& map = imp->map;
  ASSERT_EQ(map.segment_count(), 1u);
  ASSERT_TRUE(map.has_pitch_variance(0));
  EXPECT_EQ(imp->passes.passes, 3u);
  EXPECT_EQ(imp->passes.pairs, 3u);
  EXPECT_GT(imp->passes.pass_to_pass_rms_deg, 0.2);
  EXPECT_LT(imp->passes.pass_to_pass_rms_deg, 0.6);
  EXPECT_GT(imp->passes.coverage, 0.8);
  EXPECT_EQ(map.mismatch().passes, 3u);
  std::ifstream in(dir + "i376_2024-07-11-13-48-30.csv");
  auto log = io::parse_attitude_log(in, io::AttitudeLogOptions{"rtk_fixed", true});
  ASSERT_TRUE(log.ok()) << log.error();
  auto r = run_recorded(map, *log, options_for("HG1700"));
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_FALSE(r->lost);
  EXPECT_LT(r->median_abs_error_m, 1.0);
  // 2.7 m with the odometer model of 0.02 m/s that was below every pair's
  // measured error; 5.2 m with the measured 0.035 m/s (a 5 m excursion over
  // 40 s at 5.3 km); 2.4 m with the quality column's guard band (the
  // excursion came from the last "fixed" rows before a lost fix;
  // docs/SCIENCE.md "Real roads").
  EXPECT_LT(r->p95_abs_error_m, 4.0);
  EXPECT_LT(r->max_abs_error_m, 10.0);
}

}  // namespace
}  // namespace terraloc
