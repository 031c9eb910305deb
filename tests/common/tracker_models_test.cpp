// The tracker's models alone (track/tracker_models.hpp): the process model's
// f() and Q, the odometer's h() and variance, the attitude measurement's h()
// and R, each against its closed form.
#include "track/tracker_models.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "map/synth_network.hpp"

namespace terraloc {
namespace {

TrackerOptions plain() {
  TrackerOptions o;
  o.estimate_bias = false;
  o.map_offset_std_deg = 0.0;
  o.odometer_scale_std = 0.0;
  return o;
}

TEST(ProcessModel, TransitionIsConstantAccelerationWithGaussMarkovStates) {
  TrackerOptions o = plain();
  o.odometer_scale_std = 0.01;
  const ProcessModel pm(o);
  ProcessModel::State x;
  x << 10.0, 20.0, 0.1, 0.5, 0.01;
  const double dt = 0.1;
  const auto st = pm.step(dt, x(1));
  const ProcessModel::State y = st.f(x);
  EXPECT_DOUBLE_EQ(y(0), 10.0 + 20.0 * dt + 0.5 * 0.5 * dt * dt);
  EXPECT_DOUBLE_EQ(y(1), 20.0 + 0.5 * dt);
  EXPECT_DOUBLE_EQ(y(2), 0.1);  // no offset state: b is not a process
  EXPECT_DOUBLE_EQ(y(3), std::exp(-dt / o.accel_corr_time_s) * 0.5);
  EXPECT_DOUBLE_EQ(y(4), std::exp(-dt / o.odometer_scale_time_s) * 0.01);
}

TEST(ProcessModel, MapOffsetDecaysWithDistanceNotTime) {
  TrackerOptions o = plain();
  o.map_offset_std_deg = 0.2;
  o.map_offset_length_m = 100.0;
  const ProcessModel pm(o);
  ASSERT_TRUE(pm.has_offset());
  EXPECT_DOUBLE_EQ(pm.step(0.5, 20.0).phi_b, std::exp(-10.0 / 100.0));  // 10 m driven
  EXPECT_DOUBLE_EQ(pm.step(5.0, 2.0).phi_b, std::exp(-10.0 / 100.0));   // the same 10 m, slower
  EXPECT_DOUBLE_EQ(pm.step(5.0, 0.0).phi_b, 1.0);                       // standing: no decay
  EXPECT_DOUBLE_EQ(pm.step(5.0, -3.0).phi_b, 1.0);                      // never grows
  // With the sensor bias estimated too, its time decay adds to the rate.
  o.estimate_bias = true;
  const ProcessModel both(o);
  EXPECT_DOUBLE_EQ(both.step(0.5, 20.0).phi_b, std::exp(-0.5 * (1.0 / o.pitch_error.corr_time_s + 0.2)));
  EXPECT_DOUBLE_EQ(both.offset_variance(),
                   o.pitch_error.corr_std_deg * o.pitch_error.corr_std_deg + 0.2 * 0.2);
}

TEST(ProcessModel, NoiseKeepsEveryGaussMarkovStateStationary) {
  TrackerOptions o = plain();
  o.map_offset_std_deg = 0.3;
  o.odometer_scale_std = 0.02;
  const ProcessModel pm(o);
  for (double dt : {0.01, 0.1, 1.0, 20.0}) {
    const auto st = pm.step(dt, 25.0);
    const ProcessModel::Cov Q = pm.noise(st);
    EXPECT_TRUE(Q.isApprox(Q.transpose()));
    EXPECT_GE(Eigen::SelfAdjointEigenSolver<ProcessModel::Cov>(Q).eigenvalues().minCoeff(), -1e-15);
    // Integrated white acceleration on [s, v].
    const double q = o.accel_noise_mps2 * o.accel_noise_mps2;
    EXPECT_DOUBLE_EQ(Q(0, 0), q * dt * dt * dt / 3.0);
    EXPECT_DOUBLE_EQ(Q(0, 1), q * dt * dt / 2.0);
    EXPECT_DOUBLE_EQ(Q(1, 1), q * dt);
    // σ² → φ²σ² + Q = σ² for b, a and k.
    EXPECT_NEAR(st.phi_b * st.phi_b * pm.offset_variance() + Q(2, 2), pm.offset_variance(), 1e-15);
    const double va = o.accel_std_mps2 * o.accel_std_mps2;
    EXPECT_NEAR(st.phi_a * st.phi_a * va + Q(3, 3), va, 1e-12);
    EXPECT_NEAR(st.phi_k * st.phi_k * pm.scale_variance() + Q(4, 4), pm.scale_variance(), 1e-15);
  }
  // k not modelled: a tiny variance keeps P regular, and no process noise.
  const TrackerOptions none = plain();
  const ProcessModel off(none);
  EXPECT_GT(off.scale_variance(), 0.0);
  EXPECT_LT(off.scale_variance(), 1e-12);
  EXPECT_EQ(off.noise(off.step(1.0, 20.0))(4, 4), 0.0);
}

TEST(OdometerModel, MeasuresScaledSpeedWithCorrelatedErrorCountedOncePerCorrelationTime) {
  TrackerOptions o = plain();
  o.odometer_std_mps = 0.1;
  o.odometer_corr_std_mps = 0.02;
  o.odometer_corr_time_s = 30.0;
  ProcessModel::State x;
  x << 0.0, 20.0, 0.0, 0.0, 0.05;
  EXPECT_DOUBLE_EQ(OdometerModel::h(x)(0), 21.0);
  const OdometerModel odo(o);
  EXPECT_DOUBLE_EQ(odo.variance(0.1), 0.01 + 0.0004 * 300.0);  // 300 samples share it
  EXPECT_DOUBLE_EQ(odo.variance(60.0), 0.01 + 0.0004);         // once per sample at most
  EXPECT_DOUBLE_EQ(odo.variance(1e-6), 0.01 + 0.0004 * 1e4);   // inflation capped
}

TEST(AttitudeMeasurement, IsTheMapAlongThePathPlusTheOffset) {
  const AttitudeMap map = default_map();
  const RoutePath path(&map, 0);
  ProcessModel::State x;
  x << 123.4, 20.0, 0.25, 0.0, 0.0;
  EXPECT_DOUBLE_EQ(AttitudeMeasurement::pitch(path, x)(0), path.pitch(123.4) + 0.25);
  EXPECT_DOUBLE_EQ(AttitudeMeasurement::pitch_mean(path, x, 8.0)(0), path.pitch_mean(119.4, 127.4) + 0.25);
  const Eigen::Vector2d pr = AttitudeMeasurement::pitch_roll(path, x);
  EXPECT_DOUBLE_EQ(pr(0), path.pitch(123.4) + 0.25);
  EXPECT_DOUBLE_EQ(pr(1), path.roll(123.4));  // roll carries no offset state
}

TEST(AttitudeNoise, AdaptiveScaleActsOnTheWhitePartOnly) {
  TrackerOptions o = plain();
  o.pitch_error.white_var_deg2 = 1e-4;
  o.pitch_error.corr_std_deg = 0.01;
  o.roll_error.white_var_deg2 = 2e-4;
  o.roll_error.corr_std_deg = 0.02;
  o.map_error_std_deg = 0.05;
  const double per_corr = 3.0, excess = 0.001, detail = 0.004;
  const AttitudeNoise a = attitude_noise(o, 1.0, per_corr, excess, 0.0, false);
  const double white = 1e-4 + 0.05 * 0.05 * per_corr + excess * per_corr;
  EXPECT_DOUBLE_EQ(a.white, white);
  EXPECT_DOUBLE_EQ(a.pitch, white + 0.01 * 0.01);  // bias not in b: in R
  EXPECT_EQ(a.roll, 0.0);
  const AttitudeNoise scaled = attitude_noise(o, 4.0, per_corr, excess, 0.0, false);
  EXPECT_DOUBLE_EQ(scaled.pitch, 4.0 * white + 0.01 * 0.01);
  EXPECT_DOUBLE_EQ(scaled.white, white);  // the adaptation's reference is unscaled
  // A coarse scale adds the detail its box removes, per correlation length.
  EXPECT_DOUBLE_EQ(attitude_noise(o, 1.0, per_corr, excess, detail, false).pitch, a.pitch + detail * per_corr);
  // The bias estimated in b: not in R.
  o.estimate_bias = true;
  EXPECT_DOUBLE_EQ(attitude_noise(o, 1.0, per_corr, excess, 0.0, false).pitch, white);
  // Roll: its own white and correlated parts; the map's local excess is a pitch quantity.
  const AttitudeNoise r = attitude_noise(o, 2.0, per_corr, excess, 0.0, true);
  EXPECT_DOUBLE_EQ(r.roll, 2.0 * (2e-4 + 0.05 * 0.05 * per_corr) + 0.02 * 0.02);
  EXPECT_DOUBLE_EQ(r.white, white + 2e-4 + 0.05 * 0.05 * per_corr);
}

}  // namespace
}  // namespace terraloc
