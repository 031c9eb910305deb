// End-to-end parameter recovery: simulate GyroNoise logs, characterize them,
// compare with the simulated N, B (as read on the Allan hump) and Tc.
#include "allan/noise_estimate.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "sensor/gyro_noise.hpp"

namespace terraloc::allan {
namespace {

std::vector<double> simulate(const GyroNoiseParams& p, double dt, double hours, std::uint64_t seed) {
  GyroNoise g(p, dt, seed);
  std::vector<double> r(static_cast<std::size_t>(std::llround(hours * 3600.0 / dt)));
  for (auto& x : r) x = g.measure(0.0);
  return r;
}

// Theoretical ADEV of white rate N plus a Gauss–Markov bias (std b, time Tc):
// σ² = N²/τ + b²(Tc/τ)²(2τ/Tc − 3 + 4e^{−τ/Tc} − e^{−2τ/Tc}).
double theory_adev(double N, double b, double Tc, double tau) {
  const double x = tau / Tc;
  return std::sqrt(N * N / tau + b * b / (x * x) * (2 * x - 3 + 4 * std::exp(-x) - std::exp(-2 * x)));
}

// B that IEEE 952 reading gives on the theoretical curve: max σ / 0.6643.
double theory_B_read(double N, double b, double Tc) {
  double best = 0;
  for (double t = Tc / 10; t < Tc * 10; t *= 1.001) best = std::max(best, theory_adev(N, b, Tc, t));
  return best / kFlickerFloorFactor;
}

Options dense_options() {
  Options o;
  o.allan.grid = TauGrid::kDense;
  o.allan.points_per_decade = 10;
  return o;
}

TEST(NoiseEstimate, TheoryOfTheHumpGivesTheSeedsTable1Reading) {
  // 0.617·b / 0.6643 = 0.929·b: simulated 0.005 reads 0.0047 (seed Table 1).
  EXPECT_NEAR(theory_B_read(0.0, 0.005, 200.0) / 0.005, 0.929, 0.002);
  EXPECT_NEAR(theory_B_read(0.004, 0.005, 200.0), 0.0047, 0.00005);
}

TEST(NoiseEstimate, RecoversSeedTable1From100HourLog) {
  const double N = 0.004, b = 0.005, Tc = 200.0, dt = 0.01;
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = simulate({N, b, Tc, 0.0, 0.0}, dt, 100.0, 2024);
  const auto t1 = std::chrono::steady_clock::now();
  auto e = characterize(r, dt, dense_options());
  const auto t2 = std::chrono::steady_clock::now();
  ASSERT_TRUE(e.ok()) << e.error();
  std::printf("Table 1 seed 2024: N=%.5g B=%.5g (%s) Tc=%.4g Tc_peak=%.4g  sim %.1f s, characterize %.1f s\n",
              e->N.value, e->B.value, e->B_kind == BiasKind::kHump ? "hump" : "no hump", e->Tc.value,
              e->Tc_allan_peak.value, std::chrono::duration<double>(t1 - t0).count(),
              std::chrono::duration<double>(t2 - t1).count());
  std::printf("%s", e->BriefReport().c_str());
  ASSERT_TRUE(e->N.present);
  EXPECT_NEAR(e->N.value, N, 0.05 * N);
  EXPECT_LE(e->N.lo, e->N.value);
  EXPECT_GE(e->N.hi, e->N.value);
  ASSERT_EQ(e->B_kind, BiasKind::kHump);
  EXPECT_NEAR(e->B.value, 0.0047, 0.05 * 0.0047);
  ASSERT_TRUE(e->Tc.present) << e->Tc_note;
  EXPECT_NEAR(e->Tc.value, Tc, 0.15 * Tc);
  EXPECT_FALSE(e->K.present);
}

TEST(NoiseEstimate, RecoversASecondParameterSet) {
  const double N = 0.002, b = 0.01, Tc = 50.0, dt = 0.01;
  const auto r = simulate({N, b, Tc, 0.0, 0.0}, dt, 25.0, 77);
  auto e = characterize(r, dt, dense_options());
  ASSERT_TRUE(e.ok()) << e.error();
  std::printf("set 2 seed 77: N=%.5g B=%.5g Tc=%.4g Tc_peak=%.4g (B expected %.5g)\n", e->N.value, e->B.value,
              e->Tc.value, e->Tc_allan_peak.value, theory_B_read(N, b, Tc));
  EXPECT_NEAR(e->N.value, N, 0.05 * N);
  ASSERT_EQ(e->B_kind, BiasKind::kHump);
  const double B_read = theory_B_read(N, b, Tc);
  EXPECT_NEAR(e->B.value, B_read, 0.05 * B_read);
  ASSERT_TRUE(e->Tc.present) << e->Tc_note;
  EXPECT_NEAR(e->Tc.value, Tc, 0.15 * Tc);
  EXPECT_NEAR(e->Tc_allan_peak.value, Tc, 0.25 * Tc);
}

TEST(NoiseEstimate, RecoversRateRandomWalkK) {
  const double N = 0.004, K = 1e-4, dt = 0.1;
  const auto r = simulate({N, 0.0, 100.0, K, 0.0}, dt, 40.0, 5);
  auto e = characterize(r, dt, dense_options());
  ASSERT_TRUE(e.ok()) << e.error();
  std::printf("RRW seed 5: N=%.5g K=%.5g (region %.3g..%.3g s)\n", e->N.value, e->K.value, e->K.tau_from_s,
              e->K.tau_to_s);
  EXPECT_NEAR(e->N.value, N, 0.05 * N);
  ASSERT_TRUE(e->K.present);
  EXPECT_NEAR(e->K.value, K, 0.25 * K);
  EXPECT_NE(e->B_kind, BiasKind::kHump);
}

TEST(NoiseEstimate, WhiteNoiseOnlyHasNoHumpNoKAndNoTc) {
  const double N = 0.01, dt = 0.01;
  const auto r = simulate({N, 0.0, 100.0, 0.0, 0.0}, dt, 2.0, 11);
  auto e = characterize(r, dt, Options{});
  ASSERT_TRUE(e.ok()) << e.error();
  EXPECT_NEAR(e->N.value, N, 0.02 * N);
  EXPECT_NE(e->B_kind, BiasKind::kHump);
  EXPECT_FALSE(e->K.present);
  EXPECT_FALSE(e->Tc_allan_peak.present);
}

TEST(NoiseEstimate, InvalidOptionsAreRejected) {
  Options o;
  o.slope_tolerance = 0.0;
  std::string why;
  why = o.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("slope_tolerance"), std::string::npos);
  auto e = characterize(std::vector<double>(1000, 0.0), 0.01, o);
  EXPECT_FALSE(e.ok());
}

TEST(NoiseEstimate, NonFiniteResultIsAnErrorNotANumber) {
  // Rates of ±1e200 square to inf in the Allan sums: an error, never N = nan.
  std::vector<double> rate(20000);
  for (std::size_t i = 0; i < rate.size(); ++i) rate[i] = (i % 2 ? 1e200 : -1e200) * (1.0 + 1e-3 * (i % 7));
  auto r = characterize(rate, 0.01, Options{});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("non-finite"), std::string::npos) << r.error();
}

}  // namespace
}  // namespace terraloc::allan
