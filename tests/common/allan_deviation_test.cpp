// Tests of the Allan deviation estimators and their confidence intervals.
#include "allan/allan_deviation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "allan/confidence.hpp"
#include "allan_reference.hpp"
#include "core/random.hpp"
#include "sensor/gyro_noise.hpp"

namespace terraloc::allan {
namespace {

std::vector<double> random_rate(std::size_t n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<double> r(n);
  // Non-zero mean and a slow drift so the mean removal and cumulation are exercised.
  for (std::size_t i = 0; i < n; ++i) r[i] = 3.0 + 0.001 * static_cast<double>(i) + rng.normal();
  return r;
}

TEST(AllanDeviation, CumulativeOverlappingEqualsNaive) {
  for (std::size_t n : {10u, 37u, 256u, 1001u}) {
    const auto r = random_rate(n, n);
    AllanOptions opt;
    opt.grid = TauGrid::kDense;
    opt.points_per_decade = 20;
    opt.min_clusters = 3;
    auto c = overlapping_adev(r, 0.01, opt);
    ASSERT_TRUE(c.ok()) << c.error();
    ASSERT_GE(c->points.size(), 3u);
    for (const auto& p : c->points) {
      const double ref = reference::overlapping_adev(r, p.m);
      EXPECT_NEAR(p.adev, ref, 1e-12 * ref) << "n=" << n << " m=" << p.m;
      EXPECT_EQ(p.terms, n + 1 - 2 * p.m);
    }
  }
}

TEST(AllanDeviation, CumulativeNonOverlappingEqualsNaive) {
  for (std::size_t n : {10u, 64u, 999u}) {
    const auto r = random_rate(n, 100 + n);
    AllanOptions opt;
    opt.grid = TauGrid::kDense;
    opt.points_per_decade = 20;
    opt.min_clusters = 3;
    auto c = non_overlapping_adev(r, 0.5, opt);
    ASSERT_TRUE(c.ok()) << c.error();
    for (const auto& p : c->points) {
      const double ref = reference::non_overlapping_adev(r, p.m);
      EXPECT_NEAR(p.adev, ref, 1e-12 * ref) << "n=" << n << " m=" << p.m;
      EXPECT_EQ(p.clusters, n / p.m);
    }
  }
}

TEST(AllanDeviation, OctaveGridRespectsMinimumClusters) {
  AllanOptions opt;
  opt.min_clusters = 5;
  const auto ms = tau_grid(1000, 0.01, opt);
  ASSERT_FALSE(ms.empty());
  EXPECT_EQ(ms.front(), 1u);
  for (std::size_t i = 1; i < ms.size(); ++i) EXPECT_EQ(ms[i], 2 * ms[i - 1]);
  EXPECT_LE(ms.back(), 1000u / 5);
  EXPECT_GT(2 * ms.back(), 1000u / 5);
}

TEST(AllanDeviation, LongTauBeyondTheLogIsAnError) {
  AllanOptions opt;
  opt.max_tau_s = 100.0;  // 10 s log, 5 clusters of 100 s impossible
  auto c = overlapping_adev(std::vector<double>(1000, 1.0), 0.01, opt);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("too short"), std::string::npos) << c.error();
}

TEST(AllanDeviation, WhiteNoiseMatchesNOverSqrtTauWithinInterval) {
  const double N = 0.004, dt = 0.01;
  GyroNoise g({N, 0.0, 100.0, 0.0, 0.0}, dt, 42);
  std::vector<double> r(1000000);
  for (auto& x : r) x = g.measure(0.0);
  AllanOptions opt;
  opt.confidence_level = 0.999;  // ~20 points: a fair joint test at 99.9 % each
  auto c = overlapping_adev(r, dt, opt);
  ASSERT_TRUE(c.ok()) << c.error();
  ASSERT_GE(c->points.size(), 15u);
  for (const auto& p : c->points) {
    const double truth = N / std::sqrt(p.tau_s);
    EXPECT_LE(p.lo, truth) << "tau=" << p.tau_s << " adev=" << p.adev;
    EXPECT_GE(p.hi, truth) << "tau=" << p.tau_s << " adev=" << p.adev;
  }
  // The interval is informative: at τ = Δt it is well under 1 %.
  EXPECT_LT(c->points.front().hi / c->points.front().lo, 1.01);
}

TEST(AllanDeviation, NinetyPercentIntervalsCoverTheTruthAboutNinetyPercentOfTheTime) {
  const std::size_t n = 2000;
  const int runs = 400;
  AllanOptions opt;
  opt.confidence_level = 0.90;
  const std::size_t ms[] = {1, 4, 16, 64};
  int covered[4] = {0, 0, 0, 0};
  for (int s = 0; s < runs; ++s) {
    Rng rng(Rng::stream(9, static_cast<std::uint64_t>(s)));
    std::vector<double> r(n);
    for (auto& x : r) x = rng.normal();  // unit white rate, dt = 1: σ(τ) = 1/√τ
    auto c = overlapping_adev(r, 1.0, opt);
    ASSERT_TRUE(c.ok());
    for (const auto& p : c->points)
      for (int k = 0; k < 4; ++k)
        if (p.m == ms[k] && p.lo <= 1 / std::sqrt(p.tau_s) && 1 / std::sqrt(p.tau_s) <= p.hi) ++covered[k];
  }
  // Binomial sd at 400 runs is 1.5 %; ±3.3 sd.
  for (int k = 0; k < 4; ++k) {
    EXPECT_GE(covered[k], 340) << "m=" << ms[k];
    EXPECT_LE(covered[k], 380) << "m=" << ms[k];
  }
}

TEST(Confidence, ChiSquaredQuantilesMatchTables) {
  // Standard table values (e.g. NIST/SEMATECH e-Handbook, chi-square table).
  EXPECT_NEAR(chi2_quantile(0.025, 1), 0.000982, 2e-6);
  EXPECT_NEAR(chi2_quantile(0.975, 10), 20.483, 1e-3);
  EXPECT_NEAR(chi2_quantile(0.025, 100), 74.222, 1e-3);
  // The Wilson–Hilferty branch (ν > 2000) joins the exact one smoothly.
  EXPECT_NEAR(chi2_quantile(0.95, 2000.001) / chi2_quantile(0.95, 1999.999), 1.0, 1e-5);
  EXPECT_NEAR(normal_quantile(0.975), 1.959963985, 1e-9);
}

TEST(Confidence, QuantileInvertsTheDistribution) {
  for (double nu : {0.7, 2.0, 5.5, 40.0, 900.0})
    for (double p : {0.001, 0.05, 0.5, 0.95, 0.999})
      EXPECT_NEAR(regularized_gamma_p(nu / 2, chi2_quantile(p, nu) / 2), p, 1e-9) << nu << " " << p;
}

}  // namespace
}  // namespace terraloc::allan
