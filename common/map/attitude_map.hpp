// The terrain attitude map: an immutable directed road graph whose segments
// carry pitch (and optionally roll) profiles sampled along arc length.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace terraloc {

using NodeId = std::uint32_t;
using SegmentId = std::uint32_t;
inline constexpr SegmentId kNoSegment = 0xFFFFFFFF;

/// A profile value and its derivative along s at one position.
struct ProfileSample {
  double value_deg;        ///< interpolated value
  double slope_deg_per_m;  ///< d value / d s of the interpolant (one-sided at sample points)
};

/// WGS-84 geodetic latitude/longitude.
struct LatLon {
  double lat_deg, lon_deg;
};

/// Geodetic origin of the local east/north/up frame of a map.
struct GeoOrigin {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double height_m = 0.0;  ///< ellipsoidal height of the origin
};

/// A directed road segment between two intersections (nodes).
/// Positions on it are s = distance from the start node, s ∈ [0, length_m].
struct Segment {
  NodeId start, end;
  double length_m;
  double spacing_m;   ///< profile sample spacing: length_m / (samples − 1)
  SegmentId reverse;  ///< the opposite direction of the same road; kNoSegment if one-way
  std::string name;
};

/// How the road as driven differs from this map, when the map knows it
/// (a surveyed map: measured between its passes, or the survey default for
/// one pass); docs/SCIENCE.md "Real roads". The tracker's road model.
struct MismatchModel {
  bool known = false;
  double offset_std_deg = 0.0;    ///< long-wave offset (a Gauss–Markov process in distance)
  double offset_length_m = 0.0;   ///< its correlation length
  double white_std_deg = 0.0;     ///< the rest: correlated over white_length_m
  double white_length_m = 0.0;
  std::uint32_t passes = 0;       ///< passes the map was built from (0: not a survey)
};

class MapBuilder;

/// Terrain attitude database in memory. Immutable after MapBuilder::build()
/// or load_map(). Node and segment ids are dense indices.
///
/// Layout: all pitch samples of all segments in one contiguous float array
/// (per-segment offsets); per-sample float trapezoid prefix integrals relative
/// to a double anchor every kAnchorStride samples (so box means are O(1) and
/// keep float precision on arbitrarily long segments); roll likewise in one
/// float array when present.
class AttitudeMap {
 public:
  /// Samples per double anchor of the prefix integrals.
  static constexpr std::size_t kAnchorStride = 256;

  AttitudeMap() = default;

  std::size_t node_count() const { return node_xy_.size(); }
  std::size_t segment_count() const { return segments_.size(); }
  const Segment& segment(SegmentId id) const { return segments_[id]; }
  /// Directed segments starting at node n.
  const std::vector<SegmentId>& outgoing(NodeId n) const { return outgoing_[n]; }
  /// Local ENU east/north position of a node [m].
  Eigen::Vector2d node_xy(NodeId n) const { return node_xy_[n]; }
  const GeoOrigin& origin() const { return origin_; }
  /// Nominal sample spacing the map was built with [m] (per-segment spacing may differ slightly).
  double nominal_spacing_m() const { return nominal_spacing_m_; }

  /// Pitch [deg] by linear interpolation of the samples; s clamped to [0, length].
  /// A NaN s gives a NaN value (never an out-of-range read).
  ProfileSample pitch(SegmentId id, double s_m) const;
  bool has_roll(SegmentId id) const { return seg_data_[id].roll_offset != kNoOffset; }
  /// Roll [deg], as pitch(); {0, 0} if the segment has no roll profile.
  ProfileSample roll(SegmentId id, double s_m) const;
  /// Mean of the interpolated pitch over [s − w/2, s + w/2] ∩ [0, length], exact
  /// for the piecewise-linear interpolant, O(1) from the prefix integrals.
  /// Degenerates to pitch(s) when the clamped window is empty.
  double pitch_box_mean(SegmentId id, double s_m, double width_m) const;
  /// Raw pitch samples, spacing_m apart, sample 0 at s = 0, last at s = length.
  std::span<const float> pitch_samples(SegmentId id) const;
  /// Raw roll samples (empty if the segment has no roll).
  std::span<const float> roll_samples(SegmentId id) const;
  /// Pass-to-pass variance of the pitch samples [deg²] (a map built from
  /// several passes; empty otherwise).
  std::span<const float> pitch_variance_samples(SegmentId id) const;
  bool has_pitch_variance(SegmentId id) const { return seg_data_[id].var_offset != kNoOffset; }
  /// That variance at s by linear interpolation; NaN where the segment has none.
  double pitch_variance(SegmentId id, double s_m) const;
  /// The map's own mismatch model (known = false: synthetic or older maps).
  const MismatchModel& mismatch() const { return mismatch_; }
  /// Centreline polyline in local ENU metres (first point at the start node).
  std::span<const Eigen::Vector2d> polyline(SegmentId id) const;

  /// Local ENU east/north position [m] at s (s mapped proportionally onto the polyline).
  Eigen::Vector2d xy(SegmentId id, double s_m) const;
  /// Geodetic position at s, through GeographicLib::LocalCartesian at origin().
  LatLon latlon(SegmentId id, double s_m) const;

  /// Sum of length_m over all directed segments.
  double total_length_m() const { return total_length_m_; }
  /// Heap bytes held by the map's arrays (capacity, not just size).
  std::size_t memory_bytes() const;

  /// Roughness statistics of the pitch profiles, computed once when the map
  /// is built (MapBuilder::build), so every tracker on the map shares them.
  struct DetailStats {
    static constexpr std::size_t kWidths = 7;
    std::array<double, kWidths> width_m{};        ///< box widths 1, 2, 4 … 64 m
    std::array<double, kWidths> variance_deg2{};  ///< variance of pitch − box mean of that width
    double pitch_change_per_m = 0.1;              ///< RMS pitch change over 1 m [deg/m]
  };
  const DetailStats& detail_stats() const { return detail_stats_; }

 private:
  friend class MapBuilder;
  static constexpr std::uint64_t kNoOffset = ~std::uint64_t{0};

  struct SegData {
    std::uint64_t pitch_offset = 0;       ///< into pitch_ and prefix_
    std::uint64_t roll_offset = kNoOffset;
    std::uint64_t var_offset = kNoOffset;  ///< into pitch_var_
    std::uint64_t anchor_offset = 0;      ///< into anchors_
    std::uint32_t count = 0;              ///< samples (≥ 2)
    std::uint64_t poly_offset = 0;        ///< into poly_ and poly_s_
    std::uint32_t poly_count = 0;
    double inv_spacing = 0.0;
    double poly_scale = 1.0;              ///< polyline arc length / length_m
  };

  /// ∫_0^s pitch du for the interpolant, s already clamped.
  double pitch_integral(const SegData& d, double spacing, double s) const;
  ProfileSample interpolate(const float* v, const SegData& d, double s_m, double length) const;
  /// Fills detail_stats_ from the finished profiles.
  void compute_detail_stats();

  GeoOrigin origin_;
  double nominal_spacing_m_ = 0.5;
  double total_length_m_ = 0.0;
  std::vector<Eigen::Vector2d> node_xy_;
  std::vector<Segment> segments_;
  std::vector<SegData> seg_data_;
  std::vector<std::vector<SegmentId>> outgoing_;
  std::vector<float> pitch_;    ///< all pitch samples
  std::vector<float> prefix_;   ///< trapezoid prefix integral in deg·samples, minus its anchor
  std::vector<double> anchors_; ///< prefix integral at every kAnchorStride-th sample
  std::vector<float> roll_;
  std::vector<float> pitch_var_;  ///< pass-to-pass pitch variance per sample [deg²]
  MismatchModel mismatch_;
  std::vector<Eigen::Vector2d> poly_;
  std::vector<double> poly_s_;  ///< cumulative polyline arc length per point
  DetailStats detail_stats_;
};

}  // namespace terraloc
