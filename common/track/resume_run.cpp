// The resume-after-a-gap experiment (resume_run.hpp).
#include "track/resume_run.hpp"

#include <algorithm>
#include <cmath>

#include "core/random.hpp"
#include "map/synth_profile.hpp"
#include "sensor/attitude_sensor.hpp"
#include "sensor/sensor_catalog.hpp"
#include "track/drive_sim.hpp"
#include "track/sensor_model.hpp"
#include "track/tracking_run.hpp"

namespace terraloc {

Result<ResumeResult> resume_after_gap(const AttitudeMap& map, std::size_t i, double resume_at_s, double gap_s) {
  ResumeResult r;
  const SensorProfile* p = SensorCatalog::builtin().find("HG1700");
  if (p == nullptr) return Error{"no HG1700 in the catalog"};
  auto road = perturbed_map(map, PerturbOptions{}, Rng::stream(1, 1).next_u64());
  if (!road) return Error{road.error()};
  DriveOptions d;
  d.duration_s = 60.0;
  const std::uint64_t seed = 1000 + i;
  auto dr = simulate_drive(*road, d, Rng::stream(seed, 2).next_u64());
  if (!dr) return Error{dr.error()};
  AttitudeSensorOptions so;
  so.gyro = p->gyro;
  const double dt = 1.0 / d.rate_hz;
  AttitudeSensor pitch(so, dt, Rng::stream(seed, 3).next_u64());
  AttitudeSensor roll(so, dt, Rng::stream(seed, 4).next_u64());
  const TrackerOptions topt = tracker_options_for(so, d.rate_hz, TrackerOptions{});

  TerrainTracker first(map, topt);
  const TruthSample& t0 = dr->samples.front();
  first.start_known(t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0, t0.t_s - dt);
  TerrainTracker second(map, topt);
  bool resumed = false;
  double sum_e2 = 0.0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < dr->samples.size(); ++k) {
    const TruthSample& ts = dr->samples[k];
    AttitudeSample z;
    z.t_s = ts.t_s;
    z.pitch_deg = pitch.measure(ts.pitch_deg, ts.pitch_rate_dps);
    if (std::isfinite(ts.roll_deg)) z.roll_deg = roll.measure(ts.roll_deg, ts.roll_rate_dps);
    if (ts.t_s <= resume_at_s) {
      first.step(z);
      r.hint = first.estimate();
      continue;
    }
    if (ts.t_s <= resume_at_s + gap_s) continue;  // lost with the killed server
    if (!resumed) {
      const TrackEstimate& h = r.hint;
      const double sigma_s = std::max(h.sigma_s_m, 5.0) + 0.3 * std::max(h.v_mps, 0.0) * (ts.t_s - h.t_s);
      second.start_known(h.segment, std::clamp(h.s_m, 0.0, map.segment(h.segment).length_m), sigma_s,
                         std::max(h.v_mps, 0.0), 3.0, h.t_s);
      resumed = true;
    }
    second.step(z);
    const TrackEstimate e = second.estimate();
    if (e.segment == kNoSegment) continue;
    bool wrong = false;
    const double err = along_road_error(map, *dr, k, e.segment, e.s_m, &wrong);
    sum_e2 += err * err;
    ++n;
    r.final_abs_m = std::abs(err);
  }
  r.rms_after_m = n > 0 ? std::sqrt(sum_e2 / static_cast<double>(n)) : INFINITY;  // no estimate after it
  return r;
}

}  // namespace terraloc
