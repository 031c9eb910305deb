// Standstill detection from the measured attitude alone: a stopped vehicle
// sees one road attitude, so its pitch is constant within the sensor's white
// noise; a moving one sees the road's grade change under it.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/status.hpp"

namespace terraloc {

/// Two-state (moving / stopped) switch on the measured pitch.
///  enter: the means of the last two windows of `window` samples agree within
///         (k/2)·√(2σ²/window), their sample variance is within
///         σ²(1 + (k/2)·√(2/(2·window − 1))) (strict: a false stop freezes a
///         moving vehicle) and the caller's speed estimate is low;
///  leave: the mean of the last `exit_window` samples departs from the mean
///         of the stop's earlier samples by k·√(σ²/n_exit + σ²/n_ref).
/// σ² is the per-sample white variance; `floor_deg` protects the test against a
/// perfect sensor. Keeps a fixed ring buffer: no allocation after construction
/// with a window (a default-constructed detector allocates it on its first push).
class StandstillDetector {
 public:
  StandstillDetector() = default;
  StandstillDetector(std::size_t window, std::size_t exit_window, double white_var_deg2, double k,
                     double floor_deg)
      : window_(std::max<std::size_t>(window, 2)),
        exit_window_(std::clamp<std::size_t>(exit_window, 1, std::max<std::size_t>(window, 2))),
        var_(white_var_deg2),
        k_(k),
        floor2_(floor_deg * floor_deg),
        ring_(2 * window_, 0.0) {}

  /// Feeds one pitch sample; `speed_low` says the tracker's speed estimate
  /// allows a stop. Returns true while the vehicle is judged stopped.
  bool push(double pitch_deg, bool speed_low) {
    if (ring_.empty()) ring_.assign(2 * window_, 0.0);  // a default detector allocates on first use
    ring_[head_] = pitch_deg;
    head_ = (head_ + 1) % ring_.size();
    count_ = std::min(count_ + 1, ring_.size());
    if (stopped_) {
      if (count_ >= exit_window_ && departed()) {
        stopped_ = false;
        just_left_ = true;
      } else {
        ref_sum_ += at(exit_window_);  // the sample that just left the exit window
        ref_n_ += 1.0;
      }
    } else if (speed_low && count_ == ring_.size() && constant()) {
      stopped_ = true;
      samples_stopped_ = 0;
      ref_sum_ = ref_n_ = 0.0;
      // The reference: both windows except the newest exit_window samples,
      // which the leave test compares against it.
      for (std::size_t i = exit_window_; i < ring_.size(); ++i) {
        ref_sum_ += at(i);
        ref_n_ += 1.0;
      }
    }
    if (stopped_) samples_stopped_++;
    return stopped_;
  }

  bool stopped() const { return stopped_; }
  /// The entry test's constancy alone, whatever the speed estimate: the last
  /// two windows are full and agree (false before they are).
  bool pitch_constant() const { return !ring_.empty() && count_ == ring_.size() && constant(); }
  /// True once, on the sample that ended a standstill.
  bool take_left() {
    const bool l = just_left_;
    just_left_ = false;
    return l;
  }
  /// Samples spent in the standstill that is current (or just ended).
  std::size_t samples_stopped() const { return samples_stopped_; }
  /// Samples of each of the two windows the entry test compares.
  std::size_t window() const { return window_; }
  /// Samples the leave test needs to see a departure: it is decided on them.
  std::size_t exit_window() const { return exit_window_; }
  /// The departure threshold [deg] the leave test uses with the current reference.
  double exit_threshold_deg() const {
    const double n = std::max(ref_n_, 1.0);
    return k_ * std::sqrt(var_ / static_cast<double>(exit_window_) + var_ / n + floor2_);
  }
  void reset() {
    count_ = head_ = samples_stopped_ = 0;
    stopped_ = just_left_ = false;
  }

  /// Everything the detector holds (tracker snapshots).
  struct State {
    std::uint64_t window = 50, exit_window = 20;
    double var = 1e-4, k = 4.0, floor2 = 0.0;
    std::vector<double> ring = std::vector<double>(100, 0.0);
    std::uint64_t head = 0, count = 0, samples_stopped = 0;
    bool stopped = false, just_left = false;
    double ref_sum = 0.0, ref_n = 0.0;
  };
  State state() const {
    return {window_, exit_window_, var_, k_, floor2_, ring_.empty() ? std::vector<double>(2 * window_, 0.0) : ring_,
            head_, count_, samples_stopped_, stopped_, just_left_, ref_sum_, ref_n_};
  }
  /// The detector holding `s`, or the reason `s` is inconsistent.
  static Result<StandstillDetector> from_state(const State& s) {
    auto fail = [](const char* m) { return Error{m}; };
    if (s.window < 2 || s.exit_window < 1 || s.exit_window > s.window) return fail("standstill windows out of range");
    if (s.ring.size() != 2 * s.window) return fail("standstill ring size is not twice the window");
    if (s.head >= s.ring.size() || s.count > s.ring.size()) return fail("standstill ring position out of range");
    for (double v : s.ring)
      if (!std::isfinite(v)) return fail("standstill ring holds a non-finite pitch");
    if (!std::isfinite(s.var) || !std::isfinite(s.k) || !std::isfinite(s.floor2) || !std::isfinite(s.ref_sum) ||
        !(s.ref_n >= 0))
      return fail("standstill statistics not finite");
    StandstillDetector d;
    d.window_ = s.window;
    d.exit_window_ = s.exit_window;
    d.var_ = s.var;
    d.k_ = s.k;
    d.floor2_ = s.floor2;
    d.ring_ = s.ring;
    d.head_ = s.head;
    d.count_ = s.count;
    d.samples_stopped_ = s.samples_stopped;
    d.stopped_ = s.stopped;
    d.just_left_ = s.just_left;
    d.ref_sum_ = s.ref_sum;
    d.ref_n_ = s.ref_n;
    return d;
  }

 private:
  /// i-th newest sample (0 = the one just pushed).
  double at(std::size_t i) const { return ring_[(head_ + ring_.size() - 1 - i) % ring_.size()]; }
  double mean(std::size_t from, std::size_t n) const {
    double s = 0.0;
    for (std::size_t i = from; i < from + n; ++i) s += at(i);
    return s / static_cast<double>(n);
  }
  bool constant() const {
    const double d = mean(0, window_) - mean(window_, window_);
    if (std::abs(d) > 0.5 * k_ * std::sqrt(2.0 * var_ / static_cast<double>(window_) + floor2_)) return false;
    // A vehicle rolling over a rough road keeps the window means close yet
    // spreads the samples beyond the white noise: the sample variance of
    // both windows must be white too (its relative std is √(2/(n−1))).
    const std::size_t n = ring_.size();
    const double m = mean(0, n);
    double ss = 0.0;
    for (std::size_t i = 0; i < n; ++i) ss += (at(i) - m) * (at(i) - m);
    const double var = ss / static_cast<double>(n - 1);
    return var <= var_ * (1.0 + 0.5 * k_ * std::sqrt(2.0 / static_cast<double>(n - 1))) + floor2_;
  }
  bool departed() const {
    return std::abs(mean(0, exit_window_) - ref_sum_ / std::max(ref_n_, 1.0)) > exit_threshold_deg();
  }

  std::size_t window_ = 50, exit_window_ = 20;
  double var_ = 1e-4, k_ = 4.0, floor2_ = 0.0;
  std::vector<double> ring_;  ///< 2 x window_ once used (empty: all zeros, not yet allocated)
  std::size_t head_ = 0, count_ = 0, samples_stopped_ = 0;
  bool stopped_ = false, just_left_ = false;
  double ref_sum_ = 0.0, ref_n_ = 0.0;
};

}  // namespace terraloc
