// Tracker options from a map's mismatch model.
#include "track/road_model.hpp"

#include <cmath>

namespace terraloc {

TrackerOptions apply_road_model(TrackerOptions o, const MismatchModel& m) {
  if (!m.known || !o.use_map_mismatch) return o;
  o.map_offset_std_deg = m.offset_std_deg;
  o.map_offset_length_m = m.offset_length_m;
  o.map_error_std_deg = m.white_std_deg;
  o.map_corr_length_m = m.white_length_m;
  o.max_inflation = 1e4;
  o.adapt_r = true;
  o.odometer_corr_std_mps = std::max(o.odometer_corr_std_mps, kSurveyedOdometerCorrStdMps);
  o.odometer_corr_time_s = 30.0;
  o.guard.enabled = false;
  o.window.enabled = false;
  // The particle search has no offset state: the whole mismatch is its noise,
  // its correlation length the variance-weighted mean of the two parts'.
  const double vo = m.offset_std_deg * m.offset_std_deg, vw = m.white_std_deg * m.white_std_deg;
  o.particles.map_error_std_deg = std::sqrt(vo + vw);
  o.particles.map_corr_length_m = vo + vw > 0 ? (vo * m.offset_length_m + vw * m.white_length_m) / (vo + vw) : 0.0;
  return o;
}

}  // namespace terraloc
