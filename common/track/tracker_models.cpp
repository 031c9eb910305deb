// The tracker's process, odometer and attitude measurement models (header).
#include "track/tracker_models.hpp"

#include <algorithm>
#include <cmath>

namespace terraloc {

ProcessModel::Step ProcessModel::step(double dt, double v) const {
  Step st;
  st.dt = dt;
  st.phi_a = std::exp(-dt / o_.accel_corr_time_s);
  st.phi_k = o_.odometer_scale_std > 0 ? std::exp(-dt / o_.odometer_scale_time_s) : 1.0;
  double rate = o_.estimate_bias ? 1.0 / o_.pitch_error.corr_time_s : 0.0;
  if (o_.map_offset_std_deg > 0) rate += std::max(v, 0.0) / o_.map_offset_length_m;
  st.phi_b = has_offset() ? std::exp(-dt * rate) : 1.0;
  return st;
}

ProcessModel::Cov ProcessModel::noise(const Step& st) const {
  const double q = o_.accel_noise_mps2 * o_.accel_noise_mps2;
  const double dt = st.dt;
  const double var_b = has_offset() ? offset_variance() : 0.0;
  Cov Q = Cov::Zero();
  Q(0, 0) = q * dt * dt * dt / 3.0;
  Q(0, 1) = Q(1, 0) = q * dt * dt / 2.0;
  Q(1, 1) = q * dt;
  Q(2, 2) = var_b * (1 - st.phi_b * st.phi_b);
  Q(3, 3) = o_.accel_std_mps2 * o_.accel_std_mps2 * (1 - st.phi_a * st.phi_a);
  Q(4, 4) = o_.odometer_scale_std * o_.odometer_scale_std * (1 - st.phi_k * st.phi_k);
  return Q;
}

double ProcessModel::offset_variance() const {
  const double sensor = o_.estimate_bias ? o_.pitch_error.corr_std_deg * o_.pitch_error.corr_std_deg : 0.0;
  return sensor + o_.map_offset_std_deg * o_.map_offset_std_deg;
}

double ProcessModel::scale_variance() const {
  return o_.odometer_scale_std > 0 ? o_.odometer_scale_std * o_.odometer_scale_std : 1e-18;
}

double OdometerModel::variance(double dt) const {
  return o_.odometer_std_mps * o_.odometer_std_mps +
         o_.odometer_corr_std_mps * o_.odometer_corr_std_mps * std::clamp(o_.odometer_corr_time_s / dt, 1.0, 1e4);
}

AttitudeNoise attitude_noise(const TrackerOptions& o, double r_scale, double per_corr, double local_excess,
                             double detail_var, bool with_roll) {
  const auto& pe = o.pitch_error;
  const double map_white = o.map_error_std_deg * o.map_error_std_deg * per_corr;
  const double map_white_local = map_white + local_excess * per_corr;
  AttitudeNoise n;
  n.white = pe.white_var_deg2 + map_white_local;
  n.pitch = r_scale * (pe.white_var_deg2 + map_white_local) + (o.estimate_bias ? 0.0 : pe.corr_std_deg * pe.corr_std_deg);
  if (detail_var > 0) n.pitch += detail_var * per_corr;
  if (with_roll) {
    const auto& re = o.roll_error;
    n.roll = r_scale * (re.white_var_deg2 + map_white) + re.corr_std_deg * re.corr_std_deg;
    n.white += re.white_var_deg2 + map_white;
  }
  return n;
}

}  // namespace terraloc
