// The server's session answers a recorded drive exactly as `terraloc track
// --log` does offline (the same tracker, the same road model from the map):
// the real I-376 passes, odometer-only rows included.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "common/shared_data.hpp"
#include "map/survey_import.hpp"
#include "sensor/sensor_catalog.hpp"
#include "session/vehicle_session.hpp"
#include "track/recorded_run.hpp"
#include "track/sensor_model.hpp"

namespace terraloc::service {
namespace {

TEST(RecordedSession, ServedAnswersEqualTheOfflineRunOnARealPass) {
  const std::string dir = test_data::shared_data("i376-parkway");
  TERRALOC_REQUIRE_SHARED_DATA(dir, "i376-parkway");
  auto imp = test_data::import_i376(dir, {"i376_2024-07-11-12-41-42"});
  ASSERT_TRUE(imp.ok()) << imp.error();
  const AttitudeMap& map = imp->map;
  std::ifstream in(dir + "i376_2024-07-11-13-15-43.csv");
  auto log = io::parse_attitude_log(in, io::AttitudeLogOptions{"rtk_fixed", true});
  ASSERT_TRUE(log.ok()) << log.error();
  // The first 3000 rows (5 minutes; odometer-only rows among them).
  log->rows.resize(std::min<std::size_t>(log->rows.size(), 3000));
  const RecordedStart start{0, 40.0, 5.0, 20.0, 2.0};
  const double rate = 10.0;

  RecordedRunOptions o;
  AttitudeSensorOptions sensor;
  sensor.gyro = SensorCatalog::builtin().find("HG1700")->gyro;
  o.tracker = tracker_options_for(sensor, rate, SessionDefaults{}.tracker);
  o.rate_hz = rate;
  o.start = start;
  o.keep_series = true;
  auto offline = run_recorded(map, *log, o);
  ASSERT_TRUE(offline.ok()) << offline.error();

  ControlMsg open;
  open.vehicle_id = "recorded";
  open.sensor_profile = "HG1700";
  open.rate_hz = rate;
  open.t0_s = log->rows.front().t_s - 1.0 / rate;
  open.hint = PositionHint{start.segment, start.s_m, start.sigma_s_m, start.v_mps, start.sigma_v_mps};
  SessionDefaults d;
  d.input.rate_limit_factor = 0;  // fed as fast as the test runs
  auto sess = VehicleSession::open(map, SensorCatalog::builtin(), d, open);
  ASSERT_TRUE(sess.ok()) << sess.error();
  std::size_t odometer_only = 0;
  for (std::size_t k = 0; k < log->rows.size(); ++k) {
    const io::AttitudeLogRow& r = log->rows[k];
    SampleMsg m;
    m.vehicle_id = "recorded";
    m.seq = k;
    m.t_s = r.t_s;
    m.pitch_deg = r.pitch_deg;
    m.has_roll = std::isfinite(r.roll_deg);
    m.roll_deg = m.has_roll ? r.roll_deg : 0.0;
    m.has_speed = std::isfinite(r.speed_mps);
    m.speed_mps = m.has_speed ? r.speed_mps : 0.0;
    odometer_only += std::isnan(r.pitch_deg) ? 1 : 0;
    const EstimateMsg e = (*sess)->on_sample(m, VehicleSession::Clock::now());
    const RecordedSeriesPoint& p = offline->series[k];
    ASSERT_EQ(e.reason, 0) << "row " << k;
    ASSERT_EQ(e.segment, p.segment_est) << "row " << k;
    ASSERT_EQ(e.s_m, p.s_est_m) << "row " << k;
    ASSERT_EQ(e.sigma_s_m, p.sigma_m) << "row " << k;
    ASSERT_EQ(e.v_mps, p.v_est_mps) << "row " << k;
  }
  EXPECT_GT(odometer_only, 10u) << "the excerpt has rows without RTK attitude";
}

}  // namespace
}  // namespace terraloc::service
