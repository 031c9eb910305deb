// Implementation of the Gauss–Markov + white-noise gyro error model.
#include "sensor/gyro_noise.hpp"

#include <cmath>

namespace terraloc {

Status GyroNoiseParams::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  // Upper bounds far beyond any gyro (the worst consumer MEMS parts have
  // N ≈ 0.1 °/√s, B ≈ 0.1 °/s) that keep simulated values finite.
  if (!(N_deg_per_sqrt_s >= 0 && N_deg_per_sqrt_s <= 10)) return fail("N must be finite and in [0, 10] deg/sqrt(s)");
  if (!(B_deg_per_s >= 0 && B_deg_per_s <= 100)) return fail("B must be finite and in [0, 100] deg/s");
  if (!(Tc_s > 0 && Tc_s <= 1e8)) return fail("Tc must be finite and in (0, 1e8] s");
  if (!(K_deg_per_s_sqrt_s >= 0 && K_deg_per_s_sqrt_s <= 10)) return fail("K must be finite and in [0, 10] deg/s/sqrt(s)");
  if (!(angle_quantum_deg >= 0 && angle_quantum_deg <= 10)) return fail("quantum must be finite and in [0, 10] deg");
  return Status::Ok();
}

GyroNoise::GyroNoise(const GyroNoiseParams& params, double dt_s, std::uint64_t seed)
    : p_(params),
      dt_(dt_s),
      phi_(std::exp(-dt_s / params.Tc_s)),
      drive_std_(params.B_deg_per_s * std::sqrt(1.0 - phi_ * phi_)),
      white_std_(params.N_deg_per_sqrt_s / std::sqrt(dt_s)),
      rrw_std_(params.K_deg_per_s_sqrt_s * std::sqrt(dt_s)),
      rng_(seed) {
  bias_ = p_.B_deg_per_s * rng_.normal();  // stationary initial bias
}

double GyroNoise::next_error() {
  const double e = bias_ + rrw_ + white_std_ * rng_.normal();
  bias_ = phi_ * bias_ + drive_std_ * rng_.normal();
  if (rrw_std_ > 0) rrw_ += rrw_std_ * rng_.normal();
  return e;
}

double GyroNoise::measure(double true_rate_deg_per_s) {
  const double rate = true_rate_deg_per_s + next_error();
  if (p_.angle_quantum_deg <= 0) return rate;
  // IEEE Std 952 quantization: the sensor reports whole angle quanta; the
  // rate is the quantized angle increment over the interval.
  angle_true_ += rate * dt_;
  const double q = p_.angle_quantum_deg;
  const double angle_q = std::round(angle_true_ / q) * q;
  const double out = (angle_q - angle_out_) / dt_;
  angle_out_ = angle_q;
  return out;
}

}  // namespace terraloc
