// Validated construction of an AttitudeMap from nodes and segment profiles.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "map/attitude_map.hpp"

namespace terraloc {

/// One directed segment to add: centreline and profiles sampled uniformly
/// along s from 0 to length_m (first sample at the start node, last at the end).
struct SegmentSpec {
  NodeId start = 0;
  NodeId end = 0;
  std::vector<Eigen::Vector2d> polyline;  ///< ≥ 2 points, local ENU metres
  std::vector<float> pitch_deg;           ///< ≥ 2 samples
  std::vector<float> roll_deg;            ///< empty (no roll) or as many as pitch_deg
  std::string name;
  /// Segment length; 0 = the polyline's arc length. Must agree with the
  /// polyline length within 1 % (or 1 m).
  double length_m = 0.0;
  std::vector<float> pitch_var_deg2;      ///< empty, or the pass-to-pass variance of each pitch sample [deg²]
};

/// Accumulates nodes and segments straight into the map's contiguous arrays
/// (no second copy) and checks every input. Errors name the segment/node.
class MapBuilder {
 public:
  explicit MapBuilder(GeoOrigin origin = {}, double nominal_spacing_m = 0.5);

  /// Adds a node at a local ENU east/north position; returns its id.
  NodeId add_node(const Eigen::Vector2d& xy);

  /// Adds a one-way directed segment (reverse = kNoSegment until paired).
  Result<SegmentId> add_segment(const SegmentSpec& spec);

  /// Adds a two-way road: the segment as given plus its reverse (polyline and
  /// profiles reversed in s, pitch and roll negated). Returns the forward id;
  /// the reverse is forward id + 1.
  Result<SegmentId> add_two_way(const SegmentSpec& forward);

  /// The map's mismatch model (a survey's; docs/SCIENCE.md "Real roads").
  /// Refused by build() unless finite and >= 0 with positive lengths when known.
  void set_mismatch(const MismatchModel& m) { m_.mismatch_ = m; }

  /// Declares two existing segments each other's reverse (used by the loader).
  void pair_reverse(SegmentId a, SegmentId b);

  /// Reserves the sample arrays (optional; avoids regrowth for big maps).
  void reserve_samples(std::size_t samples, bool with_roll);

  /// Checks reverse pairing, computes the prefix integrals and outgoing lists,
  /// and hands the map over. The builder is empty afterwards.
  Result<AttitudeMap> build();

 private:
  Result<SegmentId> append(const SegmentSpec& spec, bool reversed);

  AttitudeMap m_;
  std::string deferred_error_;
};

/// Checks a spec against the nodes of a builder-in-progress; returns "" if fine.
std::string validate_segment_spec(const SegmentSpec& spec, std::size_t node_count,
                                  const std::vector<Eigen::Vector2d>& node_xy);

}  // namespace terraloc
