// The tracker's guard: a small local particle filter over (segment, s, v)
// that runs beside the UKF bank on every drive and whose confident cluster
// is handed to the bank when the bank's best hypothesis has left it
// (docs/SCIENCE.md, "Guard particle filter").
#pragma once

#include <algorithm>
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

struct GuardOptions {
  bool enabled = true;
  std::size_t count = 1024;         ///< particles
  /// Particles while the guard is calm (confident, agreeing with a sure bank,
  /// moving, not near a junction: TerrainTracker::adapt_guard_count); back
  /// to `count` as soon as it is not. 0 (or ≥ count): always `count`.
  /// Off by default: 256 lost 2 more of 60 drives with stops on the held-out
  /// seeds 211–270 (docs/SCIENCE.md, "Cost").
  std::size_t calm_count = 0;
  /// Likelihood of the mean pitch over blocks of this length against the
  /// map's box mean over the distance each particle drove in it.
  double block_s = 0.1;
  double accel_noise_mps2 = 2.5;    ///< speed random walk density [m/s²/√s], v clamped at 0
  double roughen_s_m = 0.1;         ///< jitter after resampling
  double roughen_v_mps = 0.1;
  double ess_fraction = 0.5;        ///< resample when ESS < this · count
  double r_inflation = 4.0;         ///< measurement variance inflation (robustness)
  double start_sigma_min_m = 0.5;   ///< a start is drawn at least this wide in s ...
  double start_sigma_min_mps = 0.3; ///< ... and in v
  /// Confidence test: the heaviest cluster (track/particle_cloud.hpp, within
  /// 3·confident_sigma_m of its mean) holds ≥ confident_weight of the weight
  /// and its σ_s ≤ confident_sigma_m.
  /// The cluster must also be at least min_segment_m into its segment: just
  /// past a junction a cloud can hold on a wrong branch for a second.
  double confident_weight = 0.8;
  double confident_sigma_m = 2.0;
  double min_segment_m = 15.0;
  /// Disagreement: the bank's best hypothesis is on another segment chain or
  /// more than disagree_m from the cluster mean, for persist_s on end.
  double disagree_m = 5.0;
  double persist_s = 1.0;
  /// Then the cluster enters the bank as a hypothesis weighted
  /// exp(inject_log_odds) times the best one (reset_bank: replaces the bank).
  double inject_log_odds = 0.0;
  bool reset_bank = false;
  double inject_sigma_scale = 2.0;  ///< the new hypothesis' σ_s, σ_v = this × the cluster's
  /// A disagreement that outlasts persist_s again within refused_s of the last
  /// correction means the bank refused the guard: the guard is re-drawn
  /// around the bank's best (0 = never).
  double refused_s = 5.0;
  /// A guard not confident for unconfident_s whose cluster is more than
  /// unconfident_far_m from a tracking bank's best (or off its segment
  /// chain) has lost the vehicle itself: it is re-drawn around the bank's
  /// best (0 = never).
  double unconfident_s = 20.0;
  double unconfident_far_m = 25.0;
  /// The stop proposal (track/particle_cloud.hpp, docs/SCIENCE.md "Stop
  /// proposal"): a share of the particles approaching a segment's end brakes
  /// to halt there, dwells and pulls away; the rest keep the random walk.
  /// On by default: on the held-out seeds 331–510 with stops it lost 28
  /// instead of 43 drives of all five profiles (ADIS16367 10 instead of 16).
  bool stops = true;
  StopProposal stop;
  /// With stops: a refusal (refused_s) while the confident cluster is
  /// stopped (mean v < stopped_speed_mps) replaces the bank by the cluster
  /// instead of re-drawing the guard around the bank.
  bool stopped_override = true;
  double stopped_speed_mps = 0.5;
  /// With stops: a stopped cluster counts as confident only while the
  /// tracker's standstill detector finds the measured pitch constant.
  bool stopped_needs_constant_pitch = true;

  Status IsValid() const;
  /// The particle count while calm: calm_count capped at count, 0 → count.
  std::size_t calm_particles() const { return calm_count == 0 ? count : std::min(calm_count, count); }
};

class GuardFilter {
 public:
  GuardFilter(const AttitudeMap& map, const GuardOptions& opts, const AttitudeErrorModel& pitch_error,
              double map_error_std_deg, double map_corr_length_m, std::uint64_t seed);

  /// Draws the particles from N(s, σ_s²) × N(v, σ_v²) (v ≥ 0) on `segment`
  /// (past its end along the graph, before its start clamped to 0).
  void start(SegmentId segment, double s_m, double sigma_s_m, double v_mps, double sigma_v_mps,
             const std::vector<SegmentId>* route);
  /// The bank's view of the measurement noise for the next blocks: a scale
  /// of the white part (covariance matching) and the variance of the map
  /// offset the pitch fed to step() has already been corrected by.
  void set_noise(double white_scale, double offset_var_deg2) {
    white_scale_ = white_scale;
    offset_var_ = offset_var_deg2;
  }
  /// Feeds one sample (dt > 0); true when a block was completed and weighed.
  bool step(double dt, double pitch_deg, double speed_mps, const std::vector<SegmentId>* route);
  /// The heaviest cluster of the current particles (computed once per block).
  ClusterStats cluster() const;
  bool confident(const ClusterStats& k) const {
    return k.weight >= o_.confident_weight && k.sigma_s_m <= o_.confident_sigma_m && k.s_m >= o_.min_segment_m;
  }
  std::size_t updates() const { return updates_; }
  /// Particles that began braking under the stop proposal in the last block.
  std::size_t block_stop_proposals() const { return block_stop_proposals_; }
  std::size_t size() const { return cloud_.size(); }
  /// Resamples to n particles (n = count or calm_count) now unless it has n.
  void set_count(std::size_t n);

  /// Everything needed to continue exactly (tracker snapshot).
  struct State {
    ParticleCloud cloud;
    Rng::State rng;
    double win_t = 0.0, win_sum = 0.0, win_speed = 0.0, mean_v = 0.0;
    std::uint64_t win_n = 0, win_speed_n = 0, updates = 0;
  };
  State state() const;
  /// Restores `s`; an error (and no change) when it does not fit the map or the options.
  Status set_state(const State& s);

 private:
  void update_block(const std::vector<SegmentId>* route);

  const AttitudeMap* map_;
  GuardOptions o_;
  AttitudeErrorModel err_;
  double map_var_, map_corr_m_;
  double white_scale_ = 1.0, offset_var_ = 0.0;  // set_noise()
  Rng rng_;
  ParticleCloud cloud_;
  CloudWeights weights_;  // exp(cloud_.logw), valid whenever cloud_ is
  mutable std::optional<ClusterStats> cluster_;
  PitchBlock block_;
  std::uint64_t updates_ = 0;
  std::size_t block_stop_proposals_ = 0;
  double mean_v_ = 0.0;  // weighted mean speed after the last block
};

}  // namespace terraloc
