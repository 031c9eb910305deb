// The terrain tracker: a bank of UKF hypotheses on [s, v, b, a] that follows a
// vehicle along the road network by matching measured attitude against the
// map, branching at intersections and recovering through the particle filter.
#pragma once

#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"
#include "filter/ukf.hpp"
#include "map/attitude_map.hpp"
#include "sensor/attitude_sensor.hpp"
#include "track/global_matcher.hpp"
#include "track/guard_filter.hpp"
#include "track/particle_localizer.hpp"
#include "track/route_path.hpp"
#include "track/standstill_detector.hpp"
#include "track/window_matcher.hpp"

namespace terraloc {

struct TrackerSnapshot;

/// initializing: the particle filter is searching an unknown start.
/// tracking: one hypothesis holds ≥ 95 % of the weight, σ_s ≤ tracking_sigma_m
///   and the innovation level (NIS average) is normal.
/// uncertain: a fix exists but one of those conditions fails.
/// lost: the innovations showed divergence; the particle filter is relocating.
enum class TrackStatus { kInitializing, kTracking, kUncertain, kLost };
std::string_view to_string(TrackStatus s);

struct TrackerOptions {
  AttitudeErrorModel pitch_error;    ///< from AttitudeSensor::error_model()
  AttitudeErrorModel roll_error;     ///< used when the map has roll and use_roll
  bool use_roll = true;
  /// Estimate the correlated attitude error as a bias state b (Gauss–Markov
  /// with the sensor's correlation time). Off: b is held at 0 and its variance
  /// goes into R, as the seed did.
  bool estimate_bias = false;
  /// Speed model: the acceleration a is a state, a Gauss–Markov (Singer)
  /// process: braking and pull-away ramps last seconds, and a constant-speed
  /// model lagged them by metres. accel_noise_mps2 is a white acceleration
  /// noise density on top.
  /// Stationary std of the acceleration state. 0.7, not 1.5: on the smooth
  /// real test-track map 1.5 let the speed wander (a relocation on seed 2).
  /// Seeds 1–30 with stops, tactical: 23 runs < 1 m, 3 lost (1.5 with a 25 s
  /// correlation time: 21 and 3).
  double accel_std_mps2 = 0.7;
  double accel_corr_time_s = 4.0;    ///< its correlation time (braking and pull-away ramps last seconds)
  double accel_noise_mps2 = 0.5;     ///< white acceleration noise density of the speed model
  double odometer_std_mps = 0.1;     ///< white speed measurement noise when the vehicle sends speed
  /// The odometer's correlated error: its scale and the path it measures
  /// differ from the map's centreline (lane, survey) by ~0.1–0.3 % on I-376,
  /// a slowly varying error that samples do not average away.
  double odometer_corr_std_mps = 0.0;
  double odometer_corr_time_s = 10.0;
  /// The odometer's scale error k as a state (z_v = v·(1 + k)): the path a
  /// vehicle's odometer measures differs from the map's s by its lane and
  /// the survey's (I-376: the speed of one pass integrated against the map of
  /// another differs by 0.1–0.25 %, 12–30 m over 12.8 km). Gauss–Markov, std
  /// odometer_scale_std, correlation time odometer_scale_time_s; 0 = no such
  /// state (held at 0). Only a vehicle sending speed makes it observable.
  double odometer_scale_std = 0.0;
  double odometer_scale_time_s = 600.0;
  double map_error_std_deg = 0.025;  ///< short-wave map-vs-road mismatch; perturbed_map() defaults give 0.023° RMS
  double map_corr_length_m = 2.7;    ///< its correlation length (≈ wheelbase)
  /// Long-wave map mismatch: on real roads the pitch driven differs from the
  /// pitch mapped by an offset that wanders over tens to hundreds of metres
  /// (lane, load, speed, the survey's own antenna geometry): 0.3–0.55° RMS
  /// between passes of I-376, most of it at wavelengths above 50 m
  /// (docs/SCIENCE.md "Real roads"). It is carried in the b state as a
  /// Gauss–Markov process in distance: std map_offset_std_deg, correlation
  /// length map_offset_length_m. 0 = none (b then holds only the sensor
  /// bias when estimate_bias is on).
  double map_offset_std_deg = 0.0;
  double map_offset_length_m = 100.0;
  /// Adaptive measurement noise by covariance matching (Mehra 1972; Myers &
  /// Tapley 1976): over an exponential window of adapt_window_updates, the
  /// white measurement variance is estimated as E[ν²] − E[H P Hᵀ] of the
  /// best-fitting hypothesis' innovations and the modelled white variance
  /// (sensor white noise + short-wave map mismatch) is scaled to it, within
  /// [adapt_min_scale, adapt_max_scale]. A datasheet that is wrong for the
  /// road is corrected; a scale pinned at a limit reports a model that does
  /// not fit (TrackEstimate::model_fits).
  bool adapt_r = false;
  /// A map that carries a mismatch model (a surveyed road) sets the road
  /// model above from it (track/road_model.hpp); false: these options as given.
  bool use_map_mismatch = true;
  /// Past the end of a dead end by more than this (and 3σ) while moving,
  /// the vehicle has left the map: a loss, and a network-wide search.
  double off_map_m = 30.0;
  double adapt_window_updates = 200.0;
  double adapt_min_scale = 0.1;
  double adapt_max_scale = 400.0;
  double max_inflation = 30.0;       ///< cap of the samples-per-correlation-length inflation
  /// Scale space: each sample is compared with the map box-averaged over
  /// w = window_per_sigma·σ_s (at most max_window_m; below fine_window_m the
  /// full-resolution map), the removed detail's variance added to R.
  double window_per_sigma = 2.0;
  double fine_window_m = 1.0;
  double max_window_m = 25.0;
  /// Reject an update with NIS above this (0 = off). 100, not 25: at a
  /// pull-away the innovations are large for a second and gating them made
  /// the filter lose the vehicle (measured on seeds 1–10 of `terraloc track`).
  double nis_gate = 100.0;
  std::size_t max_hypotheses = 8;
  double branch_min_distance_m = 10.0; ///< judge a branch only this far (+3σ) past its junction
  double prune_weight = 1e-4;        ///< drop hypotheses below this normalized weight
  double tracking_sigma_m = 3.0;
  double nis_average_updates = 50;   ///< EMA length of the NIS divergence monitor
  double lost_nis_level = 10.0;      ///< EMA of NIS per measurement dimension above this = lost (4 fired at pull-aways)
  /// Each update's NIS per dimension enters that EMA capped at this. 25, not
  /// 100: at a pitch step where roads join, a few samples of NIS ~100 pushed
  /// the EMA past lost_nis_level within 0.1 s on a vehicle still held
  /// (tactical seed 6 with stops); a lasting divergence still reaches it.
  double lost_nis_cap = 25.0;
  /// For probation_s after the first particle-filter fix of an unknown start,
  /// a NIS average above probation_nis_level (instead of lost_nis_level)
  /// starts the network-wide search again: on seeds 5 and 9 of `terraloc
  /// track --unknown-start` the cloud collapsed onto a wrong place after 50 m
  /// and the NIS average rose to 3–8 within seconds; with the probation both
  /// end on the right place, and the Landmark runs did not change.
  double probation_s = 10.0;
  double probation_nis_level = 3.0;
  /// A start whose position σ at its first sample (after that prediction)
  /// exceeds this (0 = never) is split along s into max_hypotheses Gaussians
  /// (offsets ±1.75σ, each 0.5σ wide, weighted by the prior) that the bank
  /// weighs and prunes like branches: one wide UKF on the rough map locked
  /// onto a wrong stretch or settled behind at v ≈ 0. A sharded server resumes
  /// a killed peer's vehicle from its last status seconds old (σ_s ≥ 5 m,
  /// σ_v 3 m/s, ≈ 3.5 s gap: σ ≈ 12–25 m).
  double split_start_sigma_m = 8.0;
  /// The same split after a sampling gap longer than this [s] (a recorded
  /// drive loses its RTK attitude for up to 15–20 s): dead reckoning across
  /// it leaves σ_s of tens of metres on a road whose pitch repeats, and one
  /// Gaussian snapped onto the nearest stretch that fits.
  double gap_split_s = 1.0;
  double uncertain_nis_level = 2.0;
  std::size_t min_updates_before_lost = 100;
  double lost_sigma_m = 60.0;        ///< σ_s above this = lost
  double relocate_radius_m = 300.0;  ///< local particle search after a loss (0 = whole network)
  /// Standstill model (without odometer): while the measured pitch is constant
  /// within its white noise and the speed estimate is low, every hypothesis
  /// holds s with v = 0 exactly and takes no attitude update: repeated samples
  /// of one road point carry no new information, and fed to the constant-speed
  /// model they made it certain of v = 0 so that it lagged the pull-away. On
  /// leaving, [s, v] get a pull-away prior (pullaway_accel_mps2 ± 50 % since
  /// an unknown time within the detection delay).
  bool standstill_model = true;
  /// Enter only while the best speed estimate is below this (1, not 2: with
  /// the acceleration state the estimate follows the braking, and at 2 the
  /// test fired on vehicles creeping to the stop line).
  double standstill_speed_mps = 1.0;
  double standstill_window_s = 0.5;       ///< enter: the means of two such windows agree
  double standstill_exit_window_s = 0.2;  ///< leave: the mean over this departs from the stop's
  double standstill_sigmas = 4.0;         ///< threshold of both tests in standard deviations
  double pullaway_accel_mps2 = 1.5;
  /// After a standstill no new one is entered until the speed estimate
  /// reaches this or pullaway_max_s has passed.
  double pullaway_end_speed_mps = 6.0;
  double pullaway_max_s = 6.0;
  /// Windowed re-matching of the recent pitch history (track/window_matcher.hpp):
  /// a trajectory that fits it far better than the filter's own is added to
  /// the bank as a hypothesis.
  WindowMatchOptions window;
  /// Unknown start on a map with a mismatch model, with an odometer: the
  /// least-squares match over the whole map (track/global_matcher.hpp) beside
  /// the particle search; the first of the two to fix starts the bank.
  GlobalMatchOptions global_match;
  /// The guard particle filter beside the bank (track/guard_filter.hpp).
  GuardOptions guard;
  ParticleOptions particles;
  UkfOptions ukf;

  Status IsValid() const;
};

/// One IMU attitude sample as the tracker consumes it.
struct AttitudeSample {
  double t_s = 0.0;
  double pitch_deg = 0.0;
  double roll_deg = NAN;   ///< NaN when absent
  double speed_mps = NAN;  ///< odometer speed, NaN when absent
};

enum class SampleVerdict { kAccepted, kGated, kRejectedInput, kRejectedTime };
std::string_view to_string(SampleVerdict v);

struct TrackEstimate {
  double t_s = 0.0;
  SegmentId segment = kNoSegment;
  double s_m = 0.0, sigma_s_m = 0.0;
  double v_mps = 0.0, sigma_v_mps = 0.0;
  double bias_deg = 0.0;          ///< b: sensor bias + map offset
  double odometer_scale = 0.0;    ///< k: the odometer reads v·(1 + k)
  TrackStatus status = TrackStatus::kInitializing;
  double nis = 0.0;            ///< of the last update
  int nis_dof = 1;             ///< its measurement dimension (2 with roll)
  double r_scale = 1.0;        ///< adapted / modelled white measurement variance (covariance matching)
  bool model_fits = true;      ///< false while the adapted scale sits at a limit of its range
  double nis_average = 1.0;    ///< divergence monitor (per measurement dimension)
  std::size_t hypotheses = 0;
  double scale_m = 0.0;        ///< map resolution in use (0 = full resolution)
  Eigen::Matrix2d cov_sv = Eigen::Matrix2d::Identity();
};

/// A resolved intersection: which outgoing segment won and when.
struct BranchDecision {
  double t_s;
  NodeId node;
  SegmentId chosen;
  std::size_t candidates;
  double decided_after_s;  ///< time from branching to decision
};

struct TrackerCounters {
  std::size_t accepted = 0, gated = 0, rejected_input = 0, rejected_time = 0;
  std::size_t updates = 0, relocations = 0, branch_points = 0;
  std::size_t rematches = 0;  ///< hypotheses added by the windowed re-match
  std::size_t guard_corrections = 0;  ///< times the guard's cluster entered the bank
  std::size_t guard_starts = 0;       ///< guard (re)draws: start, fix, resume without its particles
  std::size_t guard_refused = 0;      ///< guard re-drawn around the bank after the bank refused it
  std::size_t guard_lost = 0;         ///< guard re-drawn around the tracking bank after unconfident_s
  std::size_t guard_stop_proposals = 0;  ///< guard particles that began braking under the stop proposal
  std::size_t guard_stop_overrides = 0;  ///< refusals a stopped cluster overrode by replacing the bank
  std::size_t odometer_only = 0;      ///< accepted samples with a speed and no attitude (dead reckoning)
  std::size_t off_map = 0;            ///< searches started because the estimate ran off a dead end
  std::size_t filter_failures = 0;    ///< UKF steps refused (state left as it was, the hypothesis discredited)
};

class TerrainTracker {
 public:
  /// The filter's state x = [s, v, b, a, k] (track/tracker_models.hpp).
  static constexpr int kStates = 5;  // s, v, b, a, k (odometer scale error)
  using State = Ukf<kStates>::State;
  using Cov = Ukf<kStates>::Cov;

  TerrainTracker(const AttitudeMap& map, const TrackerOptions& opts);

  /// Known start: (segment, s) with σ_s, speed v with σ_v, at time t0.
  void start_known(SegmentId segment, double s_m, double sigma_s_m, double v_mps, double sigma_v_mps,
                   double t0_s);
  /// Unknown start: the particle filter searches the whole network.
  void start_unknown(double t0_s, std::uint64_t seed);
  /// Follow this segment sequence at intersections (first = the start segment).
  void set_route(std::vector<SegmentId> route) { route_ = std::move(route); }

  /// Processes one sample in time order. Bad input (Inf pitch, NaN pitch
  /// without a speed, time not increasing) is rejected with a verdict and
  /// changes nothing. A NaN pitch and roll with a finite speed is an
  /// odometer reading: the bank dead-reckons on it.
  SampleVerdict step(const AttitudeSample& z);

  TrackEstimate estimate() const;
  const TrackerCounters& counters() const { return counters_; }
  const std::vector<BranchDecision>& decisions() const { return decisions_; }
  /// The guard's heaviest cluster (nullopt without a guard); *confident by its test.
  std::optional<ClusterStats> guard_cluster(bool* confident = nullptr) const;
  /// Time at which the particle filter first handed over (NaN if not yet / not used).
  double converged_at_s() const { return converged_at_; }

  /// Everything needed to resume this tracker (track/tracker_snapshot.hpp).
  /// with_guard false leaves the guard's particles out (28 B each, ≈ 28 kB at
  /// the default 1024): a tracker restored from it draws its guard anew
  /// around the best hypothesis (the server's checkpoints and hand-overs).
  TrackerSnapshot snapshot(bool with_guard = true) const;
  /// A tracker on `map` that continues exactly where the snapshot's left off
  /// (a particle search starts again with its seed). Refuses, naming the
  /// problem, a snapshot inconsistent with itself or taken on another map.
  static Result<std::unique_ptr<TerrainTracker>> restore(const AttitudeMap& map, const TrackerSnapshot& s);

 private:
  struct Hypothesis {
    Ukf<kStates> ukf;
    RoutePath path;
    double logw = 0.0;
    std::size_t route_pos = 0;   ///< index into route_ of path.last()
    double branched_at = NAN;
    NodeId branch_node = 0;
    std::size_t branch_candidates = 0;
    bool judged_from_junction = false;  ///< the split's weight was reset once all children passed
    double odo = 0.0;            ///< path origin shifts so far: odo + s is the distance driven
  };

  void init_hypothesis(SegmentId seg, double s, double sigma_s, double v, double sigma_v);
  void predict(double dt, double speed);
  void update_fine(const AttitudeSample& z, double scale_m);
  double detail_variance(double w) const;
  template <int NZ, typename H>
  /// white: the update's white variance at noise scale 1 (summed channels), for the adaptation.
  void apply_update(H&& h, const Eigen::Matrix<double, NZ, 1>& z, const Eigen::Matrix<double, NZ, NZ>& R,
                    double white);
  void extend_and_branch(double t);
  void normalize_and_prune(double t);
  void check_divergence(double t);
  /// Seconds since the first fix of an unknown start while no relocation has
  /// followed it (NaN otherwise): its probation runs while this is below probation_s.
  double first_fix_age(double t) const {
    return std::isfinite(converged_at_) && counters_.relocations == 0 ? t - converged_at_ : NAN;
  }
  void relocate(double t, bool global);
  void split_start();
  bool standstill_step(const AttitudeSample& z, double dt, bool* left);
  bool apply_pullaway();
  void record_history(const AttitudeSample& z, double dt);
  void rematch(double t);  ///< false: the standstill was too short to be a stop
  SampleVerdict step_bank(const AttitudeSample& z, double dt, double dt_bank);
  void start_guard(SegmentId seg, double s, double sigma_s, double v, double sigma_v);
  /// Compares the guard particle filter's cluster with the bank: on a lasting
  /// disagreement the bank is re-started at the guard's estimate.
  void arbitrate_guard(double t);
  bool guard_confident(const ClusterStats& k) const;
  void adapt_guard_count();
  void redraw_guard_around_best();
  static void project_speed(Hypothesis& h);
  void note_filter_status(Hypothesis& h, UkfStatus st);
  const Hypothesis& best() const;
  double sigma_s() const;

  const AttitudeMap* map_;
  TrackerOptions o_;
  std::vector<SegmentId> route_;
  std::vector<Hypothesis> hyps_;
  std::unique_ptr<ParticleLocalizer> pf_;
  std::unique_ptr<GuardFilter> guard_;
  std::unique_ptr<GlobalMatcher> matcher_;  // unknown start on a surveyed map (restarts on restore, like pf_)
  void start_fix(const ParticleFix& f, double t);
  void start_matcher();
  double guard_disagree_since_ = NAN;  // start of the current guard/bank disagreement
  double guard_corrected_t_ = -INFINITY;  // time of the last correction
  bool guard_independent_ = false;        // the drive started from a known position (not a particle fix)
  bool guard_pending_ = false;            // a wide start: drawn once the bank tracks
  double guard_confident_t_ = NAN;        // last block the guard was confident (NaN: since its draw)
  bool lost_ = false;
  double t_ = NAN;
  double t_att_ = NAN;  // time of the last attitude sample (odometer-only samples move t_ alone)
  double dt_ = 0.01;  // last sample interval
  double converged_at_ = NAN;
  std::uint64_t seed_ = 1;
  double scale_ = 0.0;                 // map resolution of the last update (0 = full)
  std::vector<double> detail_scales_;  // box widths [m]
  std::vector<double> detail_var_;     // map detail variance each removes [deg²]
  double last_nis_ = 0.0, nis_ema_ = 1.0;
  int last_nis_dof_ = 1;
  // Covariance matching: EMAs of the best hypothesis' ν², its H P Hᵀ and the
  // modelled white variance (sums over the measurement channels), the scale.
  double adapt_nu2_ = 0.0, adapt_hph_ = 0.0, adapt_rest_ = 0.0, adapt_white_ = 0.0, adapt_weight_ = 0.0;
  double r_scale_ = 1.0;
  void adapt_measurement_noise(double nu2, double hph, double r_total, double white);
  std::size_t updates_since_start_ = 0;
  std::size_t recent_updates_ = 0, recent_gated_ = 0;
  TrackerCounters counters_;
  std::vector<BranchDecision> decisions_;
  StandstillDetector standstill_;
  bool standstill_ready_ = false;      // built on the first sample interval
  bool pulling_away_ = false;          // accelerating out of a standstill
  double pullaway_since_ = 0.0;
  double pitch_change_per_m_ = 0.1;    // RMS pitch change over 1 m of the map [deg/m]
  AttitudeHistory history_;            // block means of recent pitch (windowed re-match)
  bool history_ready_ = false;
  double travelled_m_ = 0.0;           // the best hypothesis' odo + s at the last sample
  double last_match_t_ = -INFINITY;    // time of the last windowed re-match
  double last_slow_t_ = -INFINITY;     // last sample stopped, pulling away or below pullaway_end_speed_mps
};

}  // namespace terraloc
