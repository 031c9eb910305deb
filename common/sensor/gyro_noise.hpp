// Gyro error model of the seed paper (Eq. 1): angle random walk plus a
// first-order Gauss–Markov bias instability, with optional rate random walk
// and angle quantization (IEEE Std 952 terms).
#pragma once

#include <string>

#include "core/status.hpp"
#include "core/random.hpp"

namespace terraloc {

/// Noise coefficients of one gyro axis. Units follow IEEE Std 952 with
/// seconds: N in °/√s, B in °/s, K in °/s/√s, quantum in degrees.
struct GyroNoiseParams {
  double N_deg_per_sqrt_s = 0.0;   ///< angle random walk coefficient
  double B_deg_per_s = 0.0;        ///< Gauss–Markov bias: stationary std
  double Tc_s = 100.0;             ///< Gauss–Markov correlation time
  double K_deg_per_s_sqrt_s = 0.0; ///< rate random walk coefficient (0 = off)
  double angle_quantum_deg = 0.0;  ///< angle quantization step (0 = off)

  /// True when every field is finite and in range; otherwise `why` names it.
  Status IsValid() const;
};

/// Discrete-time simulator of one gyro axis at a fixed sample interval.
///
/// rate_meas[k] = rate_true[k] + b[k] + N/√Δt · w[k] + r[k] (+ quantization)
/// b[k+1] = φ b[k] + B √(1−φ²) u[k],  φ = exp(−Δt/Tc)   (exact discretization)
/// r[k+1] = r[k] + K √Δt v[k]
/// b[0] is drawn from the stationary law N(0, B²). Deterministic per seed.
class GyroNoise {
 public:
  GyroNoise(const GyroNoiseParams& params, double dt_s, std::uint64_t seed);

  /// Total additive error for the next sample, in °/s (no quantization).
  double next_error();
  /// Measured rate for the next sample given the true rate, in °/s.
  /// Applies angle quantization when enabled.
  double measure(double true_rate_deg_per_s);

  double bias() const { return bias_; }
  double dt() const { return dt_; }
  const GyroNoiseParams& params() const { return p_; }

 private:
  GyroNoiseParams p_;
  double dt_;
  double phi_;
  double drive_std_;
  double white_std_;
  double rrw_std_;
  Rng rng_;
  double bias_ = 0.0;
  double rrw_ = 0.0;
  double angle_true_ = 0.0;   // integrated angle, for quantization
  double angle_out_ = 0.0;    // last quantized angle reported
};

}  // namespace terraloc
