// Implementation of the direct and strapdown attitude measurement models.
#include "sensor/attitude_sensor.hpp"

#include <cmath>

namespace terraloc {

std::string_view to_string(AttitudeMode m) {
  return m == AttitudeMode::kDirect ? "direct" : "strapdown";
}

std::optional<AttitudeMode> parse_attitude_mode(std::string_view s) {
  if (s == "direct") return AttitudeMode::kDirect;
  if (s == "strapdown") return AttitudeMode::kStrapdown;
  return std::nullopt;
}

Status AttitudeSensorOptions::IsValid() const {
  if (Status st = gyro.IsValid(); !st) return st;
  if (!std::isfinite(leveling_tau_s) || leveling_tau_s <= 0) {
    return Error{"leveling_tau_s must be finite and > 0"};
  }
  if (!std::isfinite(accel_tilt_noise_deg) || accel_tilt_noise_deg < 0) {
    return Error{"accel_tilt_noise_deg must be finite and >= 0"};
  }
  return Status::Ok();
}

AttitudeSensor::AttitudeSensor(const AttitudeSensorOptions& opts, double dt_s, std::uint64_t seed)
    : opts_(opts), dt_(dt_s), gyro_(opts.gyro, dt_s, seed), accel_rng_(seed ^ 0xA5A5A5A5ULL) {}

double AttitudeSensor::measure(double true_angle_deg, double true_rate_deg_per_s) {
  if (opts_.mode == AttitudeMode::kDirect) {
    // Seed Eq. 1 on the attitude channel: θ_m = θ + b + η.
    return true_angle_deg + gyro_.next_error();
  }
  // Strapdown: θ̂ ← θ̂ + ω_m Δt + (Δt/τ)(θ_acc − θ̂), θ_acc = θ + white noise.
  const double omega_m = gyro_.measure(true_rate_deg_per_s);
  const double theta_acc = true_angle_deg + opts_.accel_tilt_noise_deg * accel_rng_.normal();
  if (!started_) {
    estimate_ = theta_acc;
    started_ = true;
    return estimate_;
  }
  estimate_ += omega_m * dt_;
  estimate_ += (dt_ / opts_.leveling_tau_s) * (theta_acc - estimate_);
  return estimate_;
}

double AttitudeSensor::error_variance(bool include_bias) const {
  const auto& g = opts_.gyro;
  if (opts_.mode == AttitudeMode::kDirect) {
    const double white = g.N_deg_per_sqrt_s * g.N_deg_per_sqrt_s / dt_;
    return white + (include_bias ? g.B_deg_per_s * g.B_deg_per_s : 0.0);
  }
  // First-order error dynamics e' = −e/τ + w_gyro − n_acc/τ: stationary
  // variance N²τ/2 + σ_acc²Δt/(2τ); a bias b leaves a steady error b·τ.
  const double tau = opts_.leveling_tau_s;
  const double sa = opts_.accel_tilt_noise_deg;
  double v = g.N_deg_per_sqrt_s * g.N_deg_per_sqrt_s * tau / 2.0 + sa * sa * dt_ / (2.0 * tau);
  if (include_bias) v += (g.B_deg_per_s * tau) * (g.B_deg_per_s * tau);
  return v;
}

AttitudeErrorModel AttitudeSensor::error_model() const {
  const auto& g = opts_.gyro;
  if (opts_.mode == AttitudeMode::kDirect)
    return {g.N_deg_per_sqrt_s * g.N_deg_per_sqrt_s / dt_, g.B_deg_per_s, g.Tc_s};
  // Strapdown: the levelled error is a first-order process of time constant τ;
  // only a small white floor remains (accelerometer noise passed at Δt/τ).
  const double tau = opts_.leveling_tau_s;
  const double white = std::pow(opts_.accel_tilt_noise_deg * dt_ / tau, 2);
  return {white + 1e-8, std::sqrt(error_variance(true)), tau};
}

}  // namespace terraloc
