// Deterministic split of a road network into regions for sharding servers:
// K bands of equal extent along the network's longer axis, each segment in
// the band of its midpoint. Computed from the map alone, so every server that
// loads the same map agrees on every segment's region.
#pragma once

#include <cstdint>
#include <vector>

#include "core/status.hpp"
#include "map/attitude_map.hpp"

namespace terraloc {

using RegionId = std::uint32_t;
inline constexpr RegionId kNoRegion = 0xFFFFFFFF;

class MapRegions {
 public:
  /// Splits `map` into `regions` bands (1..64); an error names a bad count or an empty map.
  static Result<MapRegions> split(const AttitudeMap& map, std::uint32_t regions);

  std::uint32_t count() const { return count_; }
  /// Region of a segment; kNoRegion for an id outside the map.
  RegionId region_of(SegmentId id) const { return id < of_.size() ? of_[id] : kNoRegion; }
  /// True if the segment starts at an intersection reached by a segment of another region.
  bool starts_at_border(SegmentId id) const { return id < border_.size() && border_[id]; }
  /// Number of segments in region r.
  std::size_t segments_in(RegionId r) const;
  /// The split axis (0: east, 1: north) and the band boundaries [m] (count + 1 values).
  int axis() const { return axis_; }
  const std::vector<double>& edges() const { return edges_; }

 private:
  std::uint32_t count_ = 1;
  int axis_ = 0;
  std::vector<double> edges_;
  std::vector<RegionId> of_;
  std::vector<bool> border_;
};

}  // namespace terraloc
