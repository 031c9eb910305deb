// A reduced study run through the same code path as `terraloc study`:
// checks the direction of the seed's main trend with a statistical test.
#include <gtest/gtest.h>

#include "map/synth_network.hpp"
#include "study/study_plan.hpp"
#include "study/study_stats.hpp"
#include "track/tracking_run.hpp"

namespace terraloc {
namespace {

TEST(StudyTrend, MeanErrorGrowsWithAngleRandomWalk) {
  const AttitudeMap map = default_map();
  StudyOptions o;
  o.N_values = {0.001, 0.01};
  o.B_values = {0.002};
  o.sensors = {};
  o.repetitions = 12;
  o.drive_s = 60;
  auto plan = make_study_plan(o, SensorCatalog::builtin());
  ASSERT_TRUE(plan.ok()) << plan.error();
  std::vector<std::vector<double>> paired(2, std::vector<double>(static_cast<std::size_t>(o.repetitions), NAN));
  for (int rep = 0; rep < o.repetitions; ++rep)
    for (std::size_t p = 0; p < plan->points.size(); ++p) {
      RunOptions ro;
      ro.sensor.gyro = plan->points[p].gyro;
      ro.drive.duration_s = o.drive_s;
      ro.drive.stop_probability = o.stop_probability;
      ro.seed = plan->run_seed(rep);
      auto r = run_tracking(map, ro);
      ASSERT_TRUE(r.ok()) << r.error();
      if (r->final_abs_error_m <= kLostFinalErrorM) paired[p][static_cast<std::size_t>(rep)] = r->mean_abs_error_m;
    }
  const TrendTest t = trend_test(o.N_values, paired);
  // Exact sign test over the paired repetitions (common random numbers).
  EXPECT_GE(t.pairs, 8);
  EXPECT_LT(t.sign_test_p, 0.01) << t.increases << " of " << t.pairs << " increased";
  EXPECT_GT(t.relative_change, 0.2);
}

}  // namespace
}  // namespace terraloc
