// A short chain of directed map segments that one tracking hypothesis moves
// along; positions are path distances from the start of the current segment.
#pragma once

#include <array>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>

#include "map/attitude_map.hpp"

namespace terraloc {

/// Up to kCapacity consecutive segments: [previous?], current, successors.
/// Path distance 0 is the start of the current segment, so the tracker's s is
/// the seed's "distance from the last intersection".
class RoutePath {
 public:
  static constexpr std::size_t kCapacity = 6;

  RoutePath() = default;
  RoutePath(const AttitudeMap* map, SegmentId current) : map_(map) {
    seg_[0] = current;
    start_[0] = 0.0;
    n_ = 1;
    cur_ = 0;
  }

  /// A chain rebuilt from its parts (tracker snapshots); the caller checks
  /// that 1 <= n <= kCapacity, cur < n and the segments exist.
  RoutePath(const AttitudeMap* map, const SegmentId* segs, const double* starts, std::size_t n, std::size_t cur)
      : map_(map), n_(n), cur_(cur) {
    for (std::size_t i = 0; i < n; ++i) {
      seg_[i] = segs[i];
      start_[i] = starts[i];
    }
  }

  SegmentId current() const { return seg_[cur_]; }
  double current_length() const { return map_->segment(seg_[cur_]).length_m; }
  SegmentId last() const { return seg_[n_ - 1]; }
  /// Path distance of the end of the last segment.
  double end_distance() const { return start_[n_ - 1] + map_->segment(seg_[n_ - 1]).length_m; }
  bool full() const { return n_ == kCapacity; }
  std::size_t size() const { return n_; }
  SegmentId at(std::size_t i) const { return seg_[i]; }
  /// Path distance of the start of the i-th chain segment.
  double start_at(std::size_t i) const { return start_[i]; }
  /// Index of the current segment within the chain.
  std::size_t current_index() const { return cur_; }

  /// Appends a successor of the last segment (caller checks topology).
  /// Returns false when the chain is full of segments ahead of the origin.
  bool append(SegmentId next) {
    if (n_ == kCapacity) {
      if (cur_ == 0) return false;
      drop_front();
    }
    start_[n_] = end_distance();
    seg_[n_++] = next;
    return true;
  }

  /// Moves the origin to the next segment once the estimate has passed the
  /// current segment's end; returns the distance the origin moved.
  double advance() {
    if (cur_ + 1 >= n_) return 0.0;
    const double shift = start_[cur_ + 1];
    ++cur_;
    for (std::size_t i = 0; i < n_; ++i) start_[i] -= shift;
    // Keep one previous segment for look-ups slightly behind the origin.
    while (cur_ > 1) drop_front();
    return shift;
  }

  /// Segment and in-segment distance for a path distance d (clamped to the chain).
  std::pair<SegmentId, double> locate(double d) const {
    std::size_t i = 0;
    while (i + 1 < n_ && d >= start_[i + 1]) ++i;
    double s = d - start_[i];
    if (s < 0) s = 0;
    return {seg_[i], s};
  }

  /// Path distance d measured from the first chain segment that starts at
  /// `node` (how far past that intersection d lies); NaN if none does.
  double past_node(NodeId node, double d) const {
    for (std::size_t i = 0; i < n_; ++i)
      if (map_->segment(seg_[i]).start == node) return d - start_[i];
    return NAN;
  }

  /// Pitch of the map at path distance d (deg).
  double pitch(double d) const {
    const auto [seg, s] = locate(d);
    return map_->pitch(seg, s).value_deg;
  }
  double pitch_slope(double d) const {
    const auto [seg, s] = locate(d);
    return map_->pitch(seg, s).slope_deg_per_m;
  }
  double roll(double d) const {
    const auto [seg, s] = locate(d);
    return map_->roll(seg, s).value_deg;
  }
  bool has_roll() const { return map_->has_roll(current()); }

  /// Mean map pitch over the path interval [a, b] (a < b), across segment joins.
  double pitch_mean(double a, double b) const {
    if (b - a < 1e-9) return pitch(b);
    double acc = 0.0;
    for (std::size_t i = 0; i < n_; ++i) {
      const double s0 = start_[i];
      const double s1 = s0 + map_->segment(seg_[i]).length_m;
      const double lo = std::max(a, i == 0 ? -1e300 : s0);
      const double hi = std::min(b, i + 1 == n_ ? 1e300 : s1);
      if (hi <= lo) continue;
      // Clamp the part outside the chain to the end values via box mean.
      const double clo = std::max(lo, s0), chi = std::min(hi, s1);
      double part = 0.0;
      if (chi > clo) part += map_->pitch_box_mean(seg_[i], 0.5 * (clo + chi) - s0, chi - clo) * (chi - clo);
      if (lo < clo) part += map_->pitch(seg_[i], 0.0).value_deg * (clo - lo);
      if (hi > chi) part += map_->pitch(seg_[i], s1 - s0).value_deg * (hi - chi);
      acc += part;
    }
    return acc / (b - a);
  }

 private:
  void drop_front() {
    for (std::size_t i = 1; i < n_; ++i) {
      seg_[i - 1] = seg_[i];
      start_[i - 1] = start_[i];
    }
    --n_;
    if (cur_ > 0) --cur_;
  }

  const AttitudeMap* map_ = nullptr;
  std::array<SegmentId, kCapacity> seg_{};
  std::array<double, kCapacity> start_{};
  std::size_t n_ = 0;
  std::size_t cur_ = 0;
};

}  // namespace terraloc
