// Unknown start on a surveyed road with an odometer: the last stretch of
// measured pitch, on the odometer's distance axis, scored against every
// position of the map by its exact Gaussian likelihood under the map's
// mismatch model — a deterministic search, where a particle cloud fed short
// blocks collapses early onto a wrong stretch (docs/SCIENCE.md "Real roads").
#pragma once

#include <deque>
#include <future>
#include <optional>
#include <vector>

#include "core/status.hpp"
#include "map/attitude_map.hpp"
#include "track/particle_localizer.hpp"

namespace terraloc {

struct GlobalMatchOptions {
  double block_m = 5.0;          ///< block means of the measured pitch every this many metres driven
  double window_m = 2000.0;      ///< the stretch matched (the newest blocks)
  double min_window_m = 300.0;   ///< no fix before this much has been driven
  double step_m = 2.0;           ///< candidate end positions along each segment
  double period_s = 2.0;         ///< a search at most this often
  /// A fix needs the best candidate's χ² (−2 log likelihood) to beat every
  /// other mode — a local minimum over ±mode_halfwidth_m — farther than
  /// exclusion_m by min_delta_chi2 (a likelihood ratio of e^50), the margin
  /// divided by the χ² per block where that exceeds 1 (a mismatch larger
  /// than the model).
  double exclusion_m = 100.0;
  double mode_halfwidth_m = 50.0;
  double min_delta_chi2 = 100.0;
  /// ... and its χ² per block at most this (the match must be plausible).
  double max_chi2_per_block = 4.0;
  /// The fix is drawn where χ² stays within 4 of its minimum (±2σ), at least
  /// fix_sigma_m wide.
  double fix_sigma_m = 5.0;
  /// Per block, noise beside the mismatch model (sensor noise over a block).
  double block_noise_deg = 0.05;
  /// The odometer's scale is searched over 1 ± k·scale_step, k ≤ scale_steps
  /// (a 0.5 % scale error shifts the far end of a 2 km window by 10 m).
  int scale_steps = 2;
  double scale_step = 0.005;
  /// Each search runs off the caller's thread on a copy of the window, and
  /// its verdict is taken at the first sample verdict_delay_s later,
  /// whatever the machine's load (waiting there if it is still running):
  /// the same fix at the same sample either way (false: computed on the
  /// caller's thread then). One search is ~20-100 ms (docs/PERFORMANCE.md):
  /// inline, on a server's session worker, it holds every other vehicle of
  /// that worker. The delay costs the fix ~12 m of driving at 25 m/s.
  bool background = true;
  double verdict_delay_s = 0.5;

  Status IsValid() const;
};

class GlobalMatcher {
 public:
  /// `mismatch`: the map's mismatch model. The window's residual against a
  /// candidate, its mean removed (a constant offset: the map's datum, an
  /// IMU's mounting), is the long-wave offset plus the rest, each a
  /// Gauss–Markov process in distance with its std and correlation length; a
  /// two-state Kalman filter run along the blocks gives its exact χ².
  /// (Weighing each block alone with its variance inflated per correlation
  /// length, the earlier statistic, was honest but ~25× less decisive: the
  /// first fixes came after 2.9–9.3 km on I-376, docs/SCIENCE.md.)
  GlobalMatcher(const AttitudeMap& map, const GlobalMatchOptions& opts, const MismatchModel& mismatch);
  // A running search reads this object: it stays where it was made.
  GlobalMatcher(const GlobalMatcher&) = delete;
  GlobalMatcher& operator=(const GlobalMatcher&) = delete;

  /// Feeds one sample; only samples with a speed move the distance axis
  /// (without an odometer the matcher stays silent).
  void step(double t_s, double dt, double pitch_deg, double speed_mps);
  /// The fix, once the evidence is decisive (it stays set): taken
  /// verdict_delay_s after the search that found it, moved on by the
  /// distance driven since.
  const std::optional<ParticleFix>& fix() const { return fix_; }
  /// Distance driven since the start [m].
  double driven_m() const { return driven_m_; }
  /// The χ² of the current window ending at (seg, end_s), the best over the
  /// odometer scales; NaN before any block has a pitch.
  double score(SegmentId seg, double end_s) const;
  /// Blocks in the window that have a pitch.
  std::size_t valid_blocks() const;
  /// Searches whose verdict has been taken.
  std::size_t searches() const { return searches_; }

 private:
  struct Gain {
    double k0, k1, s;  // Kalman gains and innovation variance (s = 0: block without pitch)
  };
  struct Gains {
    double fo = 0, fw = 0;
    std::vector<Gain> k;
    std::size_t valid = 0;
    double z_sum = 0.0;  // the measured block means' sum
  };
  /// What a search reads: the blocks (oldest first) and the open block's length.
  struct Window {
    std::vector<double> blocks;
    double open_m = 0.0;
  };
  struct Found {
    SegmentId seg;
    double s_m, sigma_m;
  };
  Window window() const;
  Gains gains(const Window& w) const;
  /// χ² of the window ending at e; once the running sum passes `bound` it
  /// stops and returns that partial sum (already more than bound).
  double score(const Window& w, const Gains& g, SegmentId seg, double e, double bound) const;
  /// Reads only `w` and what the constructor set: safe off the caller's thread.
  std::optional<Found> search(const Window& w) const;
  void take_pending();

  const AttitudeMap* map_;
  GlobalMatchOptions o_;
  double white_var_, white_length_m_, offset_var_, offset_length_m_, noise_var_;
  std::deque<double> blocks_;     // block mean pitch, oldest first, each block_m long
  double open_sum_ = 0.0, open_m_ = 0.0;
  std::size_t open_n_ = 0;
  double driven_m_ = 0.0, last_speed_ = 0.0, last_search_t_ = -INFINITY;
  std::optional<ParticleFix> fix_;
  std::size_t searches_ = 0;
  struct Pending {
    double due_t, driven_m;
    std::future<std::optional<Found>> found;
  };
  // Last: destroyed first, so a search still running finishes while the
  // members it reads exist.
  std::optional<Pending> pending_;
};

}  // namespace terraloc
