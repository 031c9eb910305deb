// Fleet construction and scoring for `terraloc sim`.
#include "cli/fleet_sim.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/random.hpp"
#include "map/synth_profile.hpp"
#include "sensor/attitude_sensor.hpp"
#include "track/tracking_run.hpp"

namespace terraloc::cli {

std::vector<SimVehicle> make_fleet(const AttitudeMap& map, const SensorCatalog& catalog,
                                   const FleetOptions& o) {
  if (o.vehicles < 1 || o.sensors.empty() || !(o.duration_s > 0) || !(o.rate_hz > 0))
    throw std::runtime_error("fleet: need >= 1 vehicle, >= 1 sensor, duration > 0, rate > 0");
  auto road = perturbed_map(map, PerturbOptions{}, Rng::stream(o.seed, 1).next_u64());
  if (!road) throw std::runtime_error("road realisation: " + road.error());
  std::vector<SimVehicle> fleet;
  for (std::size_t i = 0; i < o.vehicles; ++i) {
    const std::string& name = o.sensors[i % o.sensors.size()];
    const SensorProfile* p = catalog.find(name);
    if (p == nullptr) throw std::runtime_error("unknown sensor '" + name + "'; known: " + catalog.names());
    SimVehicle v;
    v.id = o.id_prefix + std::to_string(i);
    v.sensor = p->name;
    DriveOptions d;
    d.duration_s = o.duration_s;
    d.rate_hz = o.rate_hz;
    const std::uint64_t seed = o.seed * 1000 + i;
    auto dr = simulate_drive(*road, d, Rng::stream(seed, 2).next_u64());
    if (!dr) throw std::runtime_error("drive: " + dr.error());
    v.drive = std::move(dr).value();
    AttitudeSensorOptions so;
    so.gyro = p->gyro;
    AttitudeSensor pitch(so, 1.0 / o.rate_hz, Rng::stream(seed, 3).next_u64());
    AttitudeSensor roll(so, 1.0 / o.rate_hz, Rng::stream(seed, 4).next_u64());
    for (const TruthSample& t : v.drive.samples) {
      client::AttitudeReading r;
      r.t_s = t.t_s;
      r.pitch_deg = pitch.measure(t.pitch_deg, t.pitch_rate_dps);
      if (std::isfinite(t.roll_deg)) r.roll_deg = roll.measure(t.roll_deg, t.roll_rate_dps);
      v.readings.push_back(r);
    }
    const TruthSample& t0 = v.drive.samples.front();
    v.spec.sensor_profile = p->name;
    v.spec.rate_hz = o.rate_hz;
    v.spec.t0_s = t0.t_s - 1.0 / o.rate_hz;
    v.spec.seed = seed;
    if (!o.unknown_start) {
      Rng init = Rng::stream(seed, 5);
      const double s0 =
          std::clamp(t0.s_m + o.start_sigma_m * init.normal(), 0.0, map.segment(t0.segment).length_m);
      v.spec.start = client::StartHint{t0.segment, s0, o.start_sigma_m, t0.v_mps, 1.0};
    }
    fleet.push_back(std::move(v));
  }
  return fleet;
}

VehicleScore score_vehicle(const AttitudeMap& map, const SimVehicle& v,
                           const std::vector<client::PositionFix>& fixes, std::size_t published) {
  VehicleScore s;
  s.published = published;
  s.answered = fixes.size();
  double sum_abs = 0, sum2 = 0;
  for (const client::PositionFix& f : fixes) {
    if (f.seq >= v.drive.samples.size() || f.segment == 0xFFFFFFFFu || f.segment >= map.segment_count())
      continue;
    bool wrong = false;
    const double e = along_road_error(map, v.drive, f.seq, f.segment, f.s_m, &wrong);
    if (!std::isfinite(e)) continue;
    s.scored++;
    if (f.status == 1) s.tracking++;
    sum_abs += std::abs(e);
    sum2 += e * e;
    s.max_abs_m = std::max(s.max_abs_m, std::abs(e));
    s.final_abs_m = std::abs(e);
  }
  if (s.scored > 0) {
    s.mean_abs_m = sum_abs / static_cast<double>(s.scored);
    s.rms_m = std::sqrt(sum2 / static_cast<double>(s.scored));
  }
  return s;
}

}  // namespace terraloc::cli
