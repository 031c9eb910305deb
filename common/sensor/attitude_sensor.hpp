// Turns the gyro error model into an attitude (pitch or roll) measurement, in
// one of two documented ways: `direct` (the seed's Eq. 1 applied to the
// attitude channel) or `strapdown` (integrated rate, levelled by the
// accelerometer through a complementary filter).
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "core/status.hpp"
#include "sensor/gyro_noise.hpp"

namespace terraloc {

enum class AttitudeMode { kDirect, kStrapdown };

/// Second-order description of an attitude error process for estimators:
/// a white part plus one exponentially correlated part.
struct AttitudeErrorModel {
  double white_var_deg2 = 0.0;   ///< per-sample white variance
  double corr_std_deg = 0.0;     ///< std of the correlated (bias-like) part
  double corr_time_s = 1.0;      ///< its correlation time
};

std::string_view to_string(AttitudeMode m);
std::optional<AttitudeMode> parse_attitude_mode(std::string_view s);

struct AttitudeSensorOptions {
  AttitudeMode mode = AttitudeMode::kDirect;
  GyroNoiseParams gyro;
  /// Strapdown only: complementary-filter time constant (s). Larger trusts
  /// the gyro longer; the attitude error stays bounded by ~B·τ.
  double leveling_tau_s = 5.0;
  /// Strapdown only: white noise (deg, 1σ per sample) of the accelerometer
  /// tilt reference.
  double accel_tilt_noise_deg = 0.05;

  Status IsValid() const;
};

/// One attitude axis of an IMU. Call measure() once per sample interval.
class AttitudeSensor {
 public:
  AttitudeSensor(const AttitudeSensorOptions& opts, double dt_s, std::uint64_t seed);

  /// Measured attitude (deg) given the true attitude (deg) and its true rate
  /// (deg/s) over the last interval.
  double measure(double true_angle_deg, double true_rate_deg_per_s);

  /// Variance (deg²) of one sample's attitude error under this model, the
  /// white-noise approximation a per-sample filter uses for R.
  /// `include_bias`: add the bias variance (when the filter does not estimate it).
  double error_variance(bool include_bias) const;

  /// White + correlated decomposition of this model's error (for a filter
  /// that estimates the correlated part as a bias state).
  AttitudeErrorModel error_model() const;

  const AttitudeSensorOptions& options() const { return opts_; }

 private:
  AttitudeSensorOptions opts_;
  double dt_;
  GyroNoise gyro_;
  Rng accel_rng_;
  bool started_ = false;
  double estimate_ = 0.0;
};

}  // namespace terraloc
