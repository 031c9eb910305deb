// Tracking on maps built from the real LTI test-track survey drives.
#include <gtest/gtest.h>

#include "common/shared_data.hpp"

#include "map/survey_import.hpp"
#include "track/tracking_run.hpp"

namespace terraloc {
namespace {

const std::string kData = test_data::shared_data("lti-test-track");

// The survey map's pitch comes from smoothed GPS elevation (0.1 m
// quantization), so it is far smoother than a measured attitude profile:
// little position information per metre: the PCRB along these drives is
// 12–28 m RMS, and the tracker's mean error here is 1–5 m (seeds 1–5 measured
// with `terraloc track --map` on the imported drive). It must hold the vehicle
// along the surveyed road (one segment, no intersections) without a loss.
TEST(TrackSurvey, TacticalHoldsTheVehicleOnTheRealTestTrackDrive) {
  TERRALOC_REQUIRE_SHARED_DATA(kData, "lti-test-track");
  auto imp = import_surveys({kData + "drive2.csv"}, SurveyOptions{});
  ASSERT_TRUE(imp.ok()) << imp.error();
  const AttitudeMap& map = imp->map;
  for (std::uint64_t seed : {1, 2, 3}) {
    RunOptions o;
    o.sensor.gyro = {0.001, 0.0001, 200, 0, 0};
    o.drive.duration_s = 60;
    o.drive.stop_probability = 0.0;
    o.drive.start_s_m = 20.0;
    o.seed = seed;
    // The drive is simulated on a synthetic perturbation of the surveyed
    // road, not driven on it: the synthetic road model applies, not the
    // survey's (the real-road model is tested on real passes, recorded_run_test).
    o.tracker.use_map_mismatch = false;
    auto r = run_tracking(map, o);
    ASSERT_TRUE(r.ok()) << r.error();
    EXPECT_GT(r->distance_m, 500.0) << "seed " << seed;
    EXPECT_LT(r->mean_abs_error_m, 6.0) << "seed " << seed;
    EXPECT_LT(r->final_abs_error_m, 10.0) << "seed " << seed;
    EXPECT_EQ(r->counters.relocations, 0u) << "seed " << seed;
  }
}

}  // namespace
}  // namespace terraloc
