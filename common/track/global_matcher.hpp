// Unknown start on a surveyed road with an odometer: the last stretch of
// measured pitch, on the odometer's distance axis, matched against every
// position of the map by least squares — a deterministic search that weighs
// the correlated map mismatch honestly, where a particle cloud fed short
// blocks collapses early onto a wrong stretch (docs/SCIENCE.md "Real roads").
#pragma once

#include <deque>
#include <optional>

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
  /// A fix needs the best candidate's χ² to beat every candidate farther
  /// than exclusion_m from it by min_delta_chi2 (a likelihood ratio of e^25):
  /// on a smooth highway the cost rises only slowly within tens of metres.
  /// The fix is drawn σ_s = fix_sigma_m wide: the bank's split start refines it.
  double exclusion_m = 100.0;
  double min_delta_chi2 = 100.0;
  /// ... and its χ² per block at most this (the match must be plausible).
  double max_chi2_per_block = 4.0;
  double fix_sigma_m = 10.0;

  Status IsValid() const;
};

class GlobalMatcher {
 public:
  /// `mismatch`: the map's mismatch model. Each part's variance counts once
  /// per its correlation length; the window's mean removes the long-wave
  /// offset only where it is constant over the window: of an offset
  /// correlated over L, a window of W keeps 1 − 2/x²·(x − 1 + e^−x) of its
  /// variance (x = W/L; the variance of an exponentially correlated process
  /// about its own mean over W). Without that part a 2 km window on a road
  /// whose offset decorrelates over 300 m was scored ~4× too confident: wrong
  /// first fixes kilometres off (docs/SCIENCE.md "Real roads").
  GlobalMatcher(const AttitudeMap& map, const GlobalMatchOptions& opts, const MismatchModel& mismatch);

  /// The variance of one block's residual in a window of span_m (the
  /// formula above), for the χ².
  double block_variance(double span_m) const;

  /// Feeds one sample; only samples with a speed move the distance axis
  /// (without an odometer the matcher stays silent).
  void step(double t_s, double dt, double pitch_deg, double speed_mps);
  /// The fix, once the evidence is decisive (it stays set).
  const std::optional<ParticleFix>& fix() const { return fix_; }
  /// Distance driven since the start [m].
  double driven_m() const { return driven_m_; }

 private:
  void search();

  const AttitudeMap* map_;
  GlobalMatchOptions o_;
  double white_block_var_;        // the rest's variance per block, inflated for its correlation
  double offset_var_, offset_length_m_;
  std::deque<double> blocks_;     // block mean pitch, oldest first, each block_m long
  double open_sum_ = 0.0, open_m_ = 0.0;
  std::size_t open_n_ = 0;
  double driven_m_ = 0.0, last_speed_ = 0.0, last_search_t_ = -INFINITY;
  std::optional<ParticleFix> fix_;
};

}  // namespace terraloc
