// The tracker's models, each with its function and its noise, usable and
// tested without a tracker (tests/common/tracker_models_test.cpp):
//   ProcessModel          x ← f(x) over dt, and Q
//   OdometerModel         z = h(x) = v·(1 + k), and its variance per sample
//   AttitudeMeasurement   z = h(x) = map pitch at s (or over a box) + b [, map roll]
//   attitude_noise()      R of that measurement, and its white part (adapted)
// x = [s, v, b, a, k]: path distance, speed, attitude offset (sensor bias +
// long-wave map offset), acceleration, odometer scale error (docs/SCIENCE.md,
// "Tracker").
#pragma once

#include <Eigen/Dense>

#include "track/route_path.hpp"
#include "track/terrain_tracker.hpp"

namespace terraloc {

class ProcessModel {
 public:
  using State = TerrainTracker::State;
  using Cov = TerrainTracker::Cov;

  /// A view of the tracker's options: `o` must outlive the model (a temporary cannot bind).
  explicit ProcessModel(const TrackerOptions& o) : o_(o) {}
  explicit ProcessModel(const TrackerOptions&&) = delete;

  /// One transition over dt for a hypothesis at speed v:
  ///   s ← s + v·dt + a·dt²/2, v ← v + a·dt  (constant acceleration over dt)
  ///   a ← φa·a  (Singer: Gauss–Markov, accel_corr_time_s)
  ///   b ← φb·b  (the sensor bias decays in time, Tc; the map offset in
  ///              distance, map_offset_length_m at the speed v)
  ///   k ← φk·k  (odometer scale, odometer_scale_time_s)
  struct Step {
    double dt = 0, phi_b = 1, phi_a = 1, phi_k = 1;
    State f(const State& x) const {
      State y;
      y << x(0) + x(1) * dt + 0.5 * x(3) * dt * dt, x(1) + x(3) * dt, phi_b * x(2), phi_a * x(3), phi_k * x(4);
      return y;
    }
  };
  Step step(double dt, double v) const;
  /// Q of a step: white acceleration noise on [s, v] (the discrete
  /// integrated-white-noise block), each Gauss–Markov state's variance
  /// σ²(1 − φ²) so its stationary variance stays σ².
  Cov noise(const Step& st) const;

  /// b is a state when the bias is estimated or the map has a long-wave offset.
  bool has_offset() const { return o_.estimate_bias || o_.map_offset_std_deg > 0; }
  /// Stationary variance of b: the sensor's correlated part (when estimated)
  /// plus the map offset's.
  double offset_variance() const;
  /// Stationary variance of k (a tiny one when k is not modelled: P stays regular).
  double scale_variance() const;

 private:
  const TrackerOptions& o_;
};

class OdometerModel {
 public:
  using State = TerrainTracker::State;
  explicit OdometerModel(const TrackerOptions& o) : o_(o) {}  ///< a view, as ProcessModel's
  explicit OdometerModel(const TrackerOptions&&) = delete;
  /// The odometer measures the speed scaled by its error: v·(1 + k).
  static Eigen::Matrix<double, 1, 1> h(const State& x) { return Eigen::Matrix<double, 1, 1>(x(1) * (1.0 + x(4))); }
  /// Variance of one speed sample taken dt after the last: the white part,
  /// plus the correlated part (scale, the path it measures vs the map's)
  /// counted once per odometer_corr_time_s (dt/τ samples share it; capped).
  double variance(double dt) const;

 private:
  const TrackerOptions& o_;
};

/// The attitude the vehicle measures, from the map along the hypothesis' path.
struct AttitudeMeasurement {
  using State = TerrainTracker::State;
  /// Map pitch at s plus the offset b.
  static Eigen::Matrix<double, 1, 1> pitch(const RoutePath& p, const State& x) {
    return Eigen::Matrix<double, 1, 1>(p.pitch(x(0)) + x(2));
  }
  /// Mean map pitch over a box of width w centred at s, plus b (coarse scales).
  static Eigen::Matrix<double, 1, 1> pitch_mean(const RoutePath& p, const State& x, double w) {
    return Eigen::Matrix<double, 1, 1>(p.pitch_mean(x(0) - 0.5 * w, x(0) + 0.5 * w) + x(2));
  }
  /// Pitch (+ b) and roll.
  static Eigen::Vector2d pitch_roll(const RoutePath& p, const State& x) {
    return Eigen::Vector2d(p.pitch(x(0)) + x(2), p.roll(x(0)));
  }
};

/// R of one attitude update [deg²] and its white part at adaptation scale 1.
struct AttitudeNoise {
  double pitch = 0, roll = 0;  ///< R's diagonal (roll only with a roll channel)
  double white = 0;            ///< summed white variance the covariance matching scales
};
/// The parts: sensor white noise and short-wave map mismatch, scaled by the
/// adaptive `r_scale`, inflated by `per_corr` samples per correlation length;
/// `local_excess` the map's own pass-to-pass variance beyond its model here;
/// `detail_var` the detail a box of the coarse scale removes (0 at the fine
/// scale); the sensor's correlated part when b does not carry it.
AttitudeNoise attitude_noise(const TrackerOptions& o, double r_scale, double per_corr, double local_excess,
                             double detail_var, bool with_roll);

}  // namespace terraloc
