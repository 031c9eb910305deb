// Unknown start on a surveyed road with an odometer: the last stretch of
// measured pitch, on the odometer's distance axis, matched against every
// position of the map by least squares — a deterministic search that weighs
// the correlated map mismatch honestly, where a particle cloud fed short
// blocks collapses early onto a wrong stretch (docs/SCIENCE.md "Real roads").
#pragma once

#include <deque>
#include <optional>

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

  bool IsValid(const char** why) const;
};

class GlobalMatcher {
 public:
  /// mismatch_var_deg2: the map mismatch's variance, correlated over
  /// mismatch_length_m (its variance counts once per that length).
  GlobalMatcher(const AttitudeMap& map, const GlobalMatchOptions& opts, double mismatch_var_deg2,
                double mismatch_length_m);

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
  double block_var_;              // variance of one block's mismatch, inflated for its correlation
  std::deque<double> blocks_;     // block mean pitch, oldest first, each block_m long
  double open_sum_ = 0.0, open_m_ = 0.0;
  std::size_t open_n_ = 0;
  double driven_m_ = 0.0, last_speed_ = 0.0, last_search_t_ = -INFINITY;
  std::optional<ParticleFix> fix_;
};

}  // namespace terraloc
