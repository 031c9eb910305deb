// Implementation of the band split of a road network into regions.
#include "map/map_regions.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace terraloc {

Result<MapRegions> MapRegions::split(const AttitudeMap& map, std::uint32_t regions) {
  if (regions < 1 || regions > 64) return Error{"region count must be in [1, 64], not " + std::to_string(regions)};
  if (map.segment_count() == 0) return Error{"cannot split an empty map into regions"};
  MapRegions r;
  r.count_ = regions;
  // Midpoints of every segment; the longer axis of their bounding box.
  std::vector<Eigen::Vector2d> mid(map.segment_count());
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (SegmentId s = 0; s < map.segment_count(); ++s) {
    mid[s] = map.xy(s, 0.5 * map.segment(s).length_m);
    lo = lo.cwiseMin(mid[s]);
    hi = hi.cwiseMax(mid[s]);
  }
  r.axis_ = (hi.y() - lo.y()) > (hi.x() - lo.x()) ? 1 : 0;
  const double a = lo[r.axis_], width = std::max(hi[r.axis_] - a, 1e-9);
  for (std::uint32_t k = 0; k <= regions; ++k) r.edges_.push_back(a + width * k / regions);
  r.of_.resize(map.segment_count());
  for (SegmentId s = 0; s < map.segment_count(); ++s) {
    const double f = (mid[s][r.axis_] - a) / width * regions;
    r.of_[s] = static_cast<RegionId>(std::clamp(std::floor(f), 0.0, static_cast<double>(regions - 1)));
  }
  // A segment starts at a border when a segment of another region ends at its start node.
  std::vector<std::vector<RegionId>> into(map.node_count());
  for (SegmentId s = 0; s < map.segment_count(); ++s) into[map.segment(s).end].push_back(r.of_[s]);
  r.border_.resize(map.segment_count());
  for (SegmentId s = 0; s < map.segment_count(); ++s) {
    const auto& in = into[map.segment(s).start];
    r.border_[s] = std::any_of(in.begin(), in.end(), [&](RegionId x) { return x != r.of_[s]; });
  }
  return r;
}

std::size_t MapRegions::segments_in(RegionId region) const {
  return static_cast<std::size_t>(std::count(of_.begin(), of_.end(), region));
}

}  // namespace terraloc
