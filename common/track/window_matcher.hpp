// Windowed re-matching: the last seconds of measured pitch, kept as block
// means, correlated against the map along a hypothesis' path to find where
// (and how fast) the vehicle must have driven to produce them.
#pragma once

#include <cstddef>
#include <vector>

#include "core/status.hpp"
#include "track/route_path.hpp"

namespace terraloc {

struct WindowMatchOptions {
  /// On by default: on held-out seeds 31–90 it keeps more ADIS16367 and
  /// Landmark runs than it loses (docs/SCIENCE.md, "Windowed re-matching").
  bool enabled = true;
  double block_s = 0.2;        ///< pitch samples are averaged over blocks this long
  double window_s = 8.0;       ///< history matched (at least 3/4 of it must be present)
  double period_s = 1.0;       ///< match this often while the filter is in doubt
  double calm_period_s = 4.0;  ///< and this often while it is tracking
  double search_m = 25.0;      ///< end-position offsets searched: ±search_m around the estimate
  double step_m = 0.5;         ///< offset grid (the map spacing)
  /// Act only when the best trajectory beats the filter's own by this much
  /// χ² (offset-fitted, over the window's blocks).
  double min_gain = 20.0;
  /// Share of that χ² gain the re-seeded hypothesis gets as log weight (the
  /// blocks are not independent: map mismatch is correlated over metres).
  double evidence_share = 0.1;
  double reseed_sigma_s_m = 1.0;
  double reseed_sigma_v_mps = 0.7;

  Status IsValid() const;
};

/// Ring of block means of measured pitch with the tracker's travelled distance.
class AttitudeHistory {
 public:
  struct Block {
    double t0_s, t1_s;  ///< block start and end time
    double d0_m, d1_m;  ///< tracker's travelled distance at both (its speed integrated)
    double pitch_deg;   ///< mean measured pitch
    std::size_t n;      ///< samples averaged
  };

  AttitudeHistory() = default;
  AttitudeHistory(std::size_t capacity, std::size_t block_samples);

  /// One sample at t with the tracker's travelled distance d after it.
  void push(double t_s, double d_m, double pitch_deg);
  void clear();
  std::size_t size() const { return count_; }
  std::size_t capacity() const { return ring_.size(); }
  std::size_t block_samples() const { return per_block_; }
  /// i = 0 is the oldest complete block.
  const Block& at(std::size_t i) const { return ring_[(head_ + ring_.size() - count_ + i) % ring_.size()]; }
  double span_s() const { return count_ == 0 ? 0.0 : at(count_ - 1).t1_s - at(0).t0_s; }

  /// Re-places every block along a new trajectory ending at d_now at t_now:
  /// speed ≥ 0: d(t) = d_now − speed·(t_now − t); else d(t) = d_now −
  /// scale·(d_now − d(t)) (the old profile scaled).
  void replace_profile(double t_now, double d_now, double scale, double speed_mps);

  /// Raw state for snapshots.
  struct State {
    std::vector<Block> blocks;  ///< oldest first
    std::size_t capacity = 0, block_samples = 0;
    Block open{};  ///< the block being filled
    std::size_t open_n = 0;
    double open_sum = 0.0;
  };
  State state() const;
  /// The history holding `s`, or the reason `s` is inconsistent.
  static Result<AttitudeHistory> from_state(const State& s);

 private:
  std::vector<Block> ring_;
  std::size_t head_ = 0, count_ = 0, per_block_ = 1;
  Block open_{};
  std::size_t open_n_ = 0;
  double open_sum_ = 0.0;
};

/// A trajectory family member: position at block boundary time t is
/// s_end + offset − scale·(D_now − D(t)) (the filter's own speed profile,
/// scaled) or, with speed ≥ 0, s_end + offset − speed·(t_now − t).
struct WindowMatch {
  double offset_m = 0.0;
  double scale = 1.0;
  double speed_mps = -1.0;  ///< ≥ 0: constant-speed member
  double chi2 = 0.0;
  double own_chi2 = 0.0;  ///< best of the filter's own trajectory shifted by at most near_m
  std::size_t blocks = 0;
  bool valid = false;
};

/// Searches the trajectory family around path position s_end (the filter's
/// current estimate) for the one whose map pitch, block-averaged like the
/// measurements, fits the history best. A block mean of n samples over ℓ
/// metres of the filter's own profile has variance white/n + mismatch ·
/// min(corr/ℓ, max_inflation): the map mismatch is correlated over corr, so
/// blocks closer than that (a stop) repeat it rather than add evidence.
/// v_now: the filter's current speed (centre of the constant-speed grid).
/// t_now, d_now: the time of s_end and the travelled distance then (the
/// history's last complete block may end earlier). near_m: the filter's own
/// trajectory shifted by up to this much (its position uncertainty) is what
/// the best member is compared with. min_speed_mps > 0: only the own profile
/// and constant speeds of at least that are tried (a window through a stop).
WindowMatch match_window(const RoutePath& path, double s_end, double v_now, double t_now, double d_now,
                         double near_m, double min_speed_mps, const AttitudeHistory& h,
                         const WindowMatchOptions& o, double white_var_deg2, double mismatch_var_deg2,
                         double mismatch_corr_m, double max_inflation);

}  // namespace terraloc
