// Particle filter over a whole road network (or a region of it) that finds a
// vehicle whose position is unknown, then hands over to the UKF tracker (the
// seed's reference [20] initializes the UKF from a particle filter).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "core/random.hpp"
#include "map/attitude_map.hpp"
#include "sensor/attitude_sensor.hpp"
#include "track/particle_cloud.hpp"

namespace terraloc {

/// The search's particle density when ParticleOptions::count is 0.
inline constexpr double kParticlesPerMetre = 6.0;

struct ParticleOptions {
  std::size_t count = 0;            ///< particles; 0 = kParticlesPerMetre per metre of road, in [5000, 100000]
  double v_min_mps = 0.0;           ///< initial speed prior, uniform
  double v_max_mps = 30.0;
  double window_s = 0.2;            ///< measurements are averaged over this time per PF update
  double accel_noise_mps2 = 1.0;    ///< speed random walk between updates
  double roughen_s_m = 0.25;        ///< jitter after resampling
  double roughen_v_mps = 0.15;
  double r_inflation = 2.0;         ///< measurement variance inflation (robustness)
  double map_error_std_deg = 0.025; ///< map-vs-road mismatch (perturbed_map() defaults: 0.023° RMS)
  /// Its correlation length: blocks shorter than this see the same mismatch,
  /// so its variance counts once per this many metres (0 = independent per
  /// block, the synthetic default; a surveyed road's model sets it).
  double map_corr_length_m = 0.0;
  double odometer_std_mps = 0.2;    ///< used when samples carry a speed
  /// Convergence test: the heaviest cluster (particles within 3·converge_sigma_m
  /// of the best one along the same segment chain) holds ≥ converge_weight of
  /// the weight, its σ_s ≤ converge_sigma_m and σ_v ≤ converge_sigma_v_mps.
  double converge_sigma_m = 2.0;
  double converge_sigma_v_mps = 1.0;
  double converge_weight = 0.9;
  /// ... and the vehicle has moved at least this far since the search began
  /// (weighted mean speed × time): standing still carries no position news.
  double converge_min_distance_m = 40.0;

  Status IsValid() const;
};

/// A stretch of one segment where the vehicle may be.
struct SearchRegion {
  SegmentId segment;
  double s_lo, s_hi;
};

/// Every segment of the map, whole.
std::vector<SearchRegion> whole_network(const AttitudeMap& map);
/// Segments within `radius_m` of (seg, s) along the graph, both directions.
std::vector<SearchRegion> neighbourhood(const AttitudeMap& map, SegmentId seg, double s, double radius_m);

/// A first fix, its σ what the tracker starts from.
struct ParticleFix {
  SegmentId segment;
  double s_m, sigma_s_m, v_mps, sigma_v_mps;
};

class ParticleLocalizer {
 public:
  ParticleLocalizer(const AttitudeMap& map, const std::vector<SearchRegion>& regions,
                    const ParticleOptions& opts, const AttitudeErrorModel& pitch_error,
                    std::uint64_t seed);

  /// Feeds one sample (pitch in deg; speed NaN if absent); dt > 0.
  void step(double dt, double pitch_deg, double speed_mps);
  /// The fix once the convergence test has passed.
  const std::optional<ParticleFix>& fix() const { return fix_; }
  std::size_t particle_count() const { return cloud_.size(); }
  /// The particles (a guard filter can start from them).
  const ParticleCloud& particles() const { return cloud_; }
  std::size_t updates() const { return updates_; }

 private:
  void update_window();
  void check_convergence();

  const AttitudeMap* map_;
  ParticleOptions o_;
  AttitudeErrorModel err_;
  Rng rng_;
  ParticleCloud cloud_;
  CloudWeights weights_;  // of the last update (check_convergence reads them)
  PitchBlock block_;
  std::size_t updates_ = 0;
  double travelled_m_ = 0.0;
  std::optional<ParticleFix> fix_;
};

}  // namespace terraloc
