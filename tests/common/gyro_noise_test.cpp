// Statistical property tests of the gyro and attitude noise models.
#include "sensor/gyro_noise.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sensor/attitude_sensor.hpp"

namespace terraloc {
namespace {

TEST(GyroNoise, WhiteComponentHasStdNOverSqrtDt) {
  GyroNoise g({0.004, 0.0, 100.0, 0.0, 0.0}, 0.01, 7);
  const int n = 400000;
  double s = 0, s2 = 0;
  for (int i = 0; i < n; ++i) {
    const double e = g.next_error();
    s += e;
    s2 += e * e;
  }
  const double var = s2 / n - (s / n) * (s / n);
  const double expected = 0.004 / std::sqrt(0.01);
  // Std of a sample std is ~ sigma/sqrt(2n) -> 0.11 %; allow 1 %.
  EXPECT_NEAR(std::sqrt(var), expected, 0.01 * expected);
}

TEST(GyroNoise, GaussMarkovBiasIsStationaryWithStdBAndLagOneCorrelationPhi) {
  const double B = 0.005, Tc = 2.0, dt = 0.01;
  // Average over independent streams: each starts from the stationary law.
  double s2 = 0, cross = 0;
  int count = 0;
  for (std::uint64_t seed = 1; seed <= 200; ++seed) {
    GyroNoise g({0.0, B, Tc, 0.0, 0.0}, dt, seed);
    double prev = g.bias();
    for (int k = 0; k < 2000; ++k) {
      g.next_error();
      const double b = g.bias();
      s2 += prev * prev;
      cross += prev * b;
      prev = b;
      ++count;
    }
  }
  EXPECT_NEAR(std::sqrt(s2 / count), B, 0.05 * B);
  EXPECT_NEAR(cross / s2, std::exp(-dt / Tc), 1e-3);
}

TEST(GyroNoise, SameSeedSameStreamDifferentSeedDifferentStream) {
  const GyroNoiseParams p{0.01, 0.003, 50.0, 1e-4, 0.0};
  GyroNoise a(p, 0.01, 42), b(p, 0.01, 42), c(p, 0.01, 43);
  bool differs = false;
  for (int i = 0; i < 1000; ++i) {
    const double x = a.next_error();
    EXPECT_EQ(x, b.next_error());
    differs |= (x != c.next_error());
  }
  EXPECT_TRUE(differs);
}

TEST(GyroNoise, QuantizedOutputIsWholeAngleQuantaPerInterval) {
  const double q = 0.001, dt = 0.01;
  GyroNoise g({0.01, 0.0, 100.0, 0.0, q}, dt, 3);
  for (int i = 0; i < 1000; ++i) {
    const double quanta = g.measure(0.5) * dt / q;
    EXPECT_NEAR(quanta, std::round(quanta), 1e-6);
  }
}

TEST(GyroNoise, RejectsInvalidParameters) {
  std::string why;
  why = (GyroNoiseParams{-1.0, 0.0, 1.0, 0.0, 0.0}).IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("N"), std::string::npos);
  why = (GyroNoiseParams{0.0, NAN, 1.0, 0.0, 0.0}).IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("B"), std::string::npos);
  why = (GyroNoiseParams{0.0, 0.0, 0.0, 0.0, 0.0}).IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("Tc"), std::string::npos);
  EXPECT_TRUE((GyroNoiseParams{0.001, 0.0001, 200.0, 0.0, 0.0}).IsValid());
}

TEST(AttitudeSensor, DirectModeErrorVarianceMatchesModel) {
  AttitudeSensorOptions o;
  o.gyro = {0.01, 0.003, 200.0, 0.0, 0.0};
  const double dt = 0.01;
  double s2 = 0;
  int n = 0;
  for (std::uint64_t seed = 1; seed <= 100; ++seed) {
    AttitudeSensor s(o, dt, seed);
    for (int k = 0; k < 2000; ++k, ++n) {
      const double e = s.measure(1.0, 0.0) - 1.0;
      s2 += e * e;
    }
  }
  const double expected = AttitudeSensor(o, dt, 0).error_variance(true);
  EXPECT_NEAR(s2 / n, expected, 0.05 * expected);
}

TEST(AttitudeSensor, StrapdownErrorStaysBoundedOverAnHour) {
  AttitudeSensorOptions o;
  o.mode = AttitudeMode::kStrapdown;
  o.gyro = {0.033, 0.013, 200.0, 0.0, 0.0};  // ADIS16367-grade
  o.leveling_tau_s = 5.0;
  const double dt = 0.01;
  AttitudeSensor s(o, dt, 11);
  const double bound = 6.0 * std::sqrt(s.error_variance(true));
  double worst = 0.0, truth = 0.0;
  for (int k = 0; k < 360000; ++k) {
    const double rate = 2.0 * std::cos(0.1 * k * dt);  // slow pitch oscillation
    truth += rate * dt;
    worst = std::max(worst, std::abs(s.measure(truth, rate) - truth));
  }
  EXPECT_LT(worst, bound);
  // Without levelling the ADIS bias alone would drift ~ B*3600 s = 47 deg.
  EXPECT_LT(worst, 1.0);
}

TEST(AttitudeSensor, ParsesModes) {
  EXPECT_EQ(parse_attitude_mode("direct"), AttitudeMode::kDirect);
  EXPECT_EQ(parse_attitude_mode("strapdown"), AttitudeMode::kStrapdown);
  EXPECT_FALSE(parse_attitude_mode("bogus").has_value());
}

}  // namespace
}  // namespace terraloc
