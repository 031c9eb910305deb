// Tests of the study statistics: quantiles, CIs, power law, trend tests, plan.
#include "study/study_stats.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "core/random.hpp"
#include "study/study_plan.hpp"

namespace terraloc {
namespace {

TEST(StudyStats, QuantilesMatchTables) {
  // Student t two-sided 95 %: dof 19 -> 2.093, dof 5 -> 2.571, dof 60 -> 2.000.
  EXPECT_NEAR(student_t_quantile(0.95, 19), 2.093, 2e-3);
  EXPECT_NEAR(student_t_quantile(0.95, 5), 2.571, 1.5e-2);
  EXPECT_NEAR(student_t_quantile(0.95, 60), 2.000, 2e-3);
}

TEST(StudyStats, MeanConfidenceIntervalCoversTheTrueMeanAtItsLevel) {
  Rng rng(3);
  int covered = 0;
  const int trials = 2000;
  for (int t = 0; t < trials; ++t) {
    std::vector<double> x(20);
    for (auto& v : x) v = rng.normal(5.0, 2.0);
    const MeanCI m = mean_ci(x, 0.95);
    covered += (m.lo <= 5.0 && 5.0 <= m.hi) ? 1 : 0;
  }
  // Binomial(2000, 0.95): std 0.5 %; allow ±1.5 %.
  EXPECT_NEAR(covered / static_cast<double>(trials), 0.95, 0.015);
}

TEST(StudyStats, PowerLawFitRecoversParameters) {
  std::vector<double> cost = {500, 1500, 4000, 20000}, var;
  for (double c : cost) var.push_back(508.4 * std::pow(c, -0.586));
  auto p = fit_power_law(cost, var);
  ASSERT_TRUE(p.ok()) << p.error();
  EXPECT_NEAR(p->A, 508.4, 1e-6 * 508.4);
  EXPECT_NEAR(p->B, 0.586, 1e-9);
  EXPECT_NEAR(p->r, -1.0, 1e-12);
  EXPECT_FALSE(fit_power_law({100}, {1}).ok());
  EXPECT_FALSE(fit_power_law({100, 100}, {1, 2}).ok());
}

TEST(StudyStats, TrendTestDetectsIncreaseAndNotNoise) {
  Rng rng(9);
  const std::vector<double> x = {1, 2, 3, 4, 5};
  std::vector<std::vector<double>> up(5), flat(5);
  for (int r = 0; r < 20; ++r) {
    const double drive = rng.normal(0, 1);  // common random number shared by the levels
    for (int l = 0; l < 5; ++l) {
      up[l].push_back(10 + drive + 0.5 * x[l] * x[l] + 0.3 * rng.normal());
      flat[l].push_back(10 + drive + 0.3 * rng.normal());
    }
  }
  const TrendTest tu = trend_test(x, up);
  EXPECT_TRUE(tu.increasing());
  EXPECT_GT(tu.spearman_rho, 0.99);
  EXPECT_EQ(tu.increases, 20);
  EXPECT_LT(tu.sign_test_p, 1e-5);
  const TrendTest tf = trend_test(x, flat);
  EXPECT_GT(tf.sign_test_p, 0.001);
}

TEST(StudyPlan, SharesRunSeedsAcrossPointsAndFingerprintsOptions) {
  StudyOptions o;
  o.N_values = {0.001, 0.01};
  o.B_values = {0.002};
  o.sensors = {"HG1700"};
  o.repetitions = 3;
  auto p = make_study_plan(o, SensorCatalog::builtin());
  ASSERT_TRUE(p.ok()) << p.error();
  EXPECT_EQ(p->points.size(), 3u);
  EXPECT_EQ(p->run_count(), 9u);
  EXPECT_NE(p->run_seed(0), p->run_seed(1));
  o.drive_s = 200;
  auto q = make_study_plan(o, SensorCatalog::builtin());
  EXPECT_NE(p->fingerprint(), q->fingerprint());
  o.sensors = {"NoSuchIMU"};
  auto bad = make_study_plan(o, SensorCatalog::builtin());
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("NoSuchIMU"), std::string::npos);
}

TEST(StudyPlan, RoadChoiceFingerprintsOnlyWhenNotIso) {
  // The default study's fingerprint is the one docs/study/study.json holds
  // (studies from before the road choice still resume); the surveyed road's differs.
  StudyOptions o;
  auto iso = make_study_plan(o, SensorCatalog::builtin());
  ASSERT_TRUE(iso.ok()) << iso.error();
  EXPECT_EQ(iso->fingerprint(), "3aa832182a2e15b3");
  o.road = RoadMismatch::kSurveyedHighway;
  auto surveyed = make_study_plan(o, SensorCatalog::builtin());
  ASSERT_TRUE(surveyed.ok()) << surveyed.error();
  EXPECT_NE(surveyed->fingerprint(), iso->fingerprint());
}

TEST(StudyStats, RecommendPicksTheCheapestSensorMeetingTheTarget) {
  StudyPlan plan;
  plan.options.B_values = {0.002};
  plan.points = {{"sensor", "cheap", {0.03, 0.01, 200, 0, 0}, 700},
                 {"sensor", "mid", {0.01, 0.003, 200, 0, 0}, 4000},
                 {"sensor", "dear", {0.001, 0.0003, 200, 0, 0}, 20000},
                 {"grid", "g1", {0.001, 0.002, 200, 0, 0}, 0},
                 {"grid", "g2", {0.01, 0.002, 200, 0, 0}, 0}};
  std::vector<RunRecord> runs;
  const double err[] = {3.0, 0.8, 0.2, 0.3, 2.5};
  for (std::size_t p = 0; p < 5; ++p)
    for (int r = 0; r < 10; ++r) {
      RunRecord rr;
      rr.point = p;
      rr.repetition = r;
      rr.mean_abs_error_m = err[p] + 0.01 * r;
      runs.push_back(rr);
    }
  const auto sums = summarize(plan, runs, 0.95);
  const Recommendation rec = recommend(plan, sums, 1.0);
  ASSERT_TRUE(rec.found);
  EXPECT_EQ(rec.sensor, "mid");
  ASSERT_EQ(rec.envelope_B_maxN.size(), 1u);
  EXPECT_DOUBLE_EQ(rec.envelope_B_maxN[0].second, 0.001);
  EXPECT_FALSE(recommend(plan, sums, 0.1).found);
}

}  // namespace
}  // namespace terraloc
