// Region split of a road network: deterministic, complete, banded, borders.
#include "map/map_regions.hpp"

#include <gtest/gtest.h>

#include "map/synth_network.hpp"

namespace terraloc {
namespace {

TEST(MapRegions, BuiltinGridSplitsInThreeBandsOfSixteenSegments) {
  const AttitudeMap map = default_map();
  auto r = MapRegions::split(map, 3);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->count(), 3u);
  std::size_t total = 0;
  for (RegionId k = 0; k < 3; ++k) {
    EXPECT_GT(r->segments_in(k), 0u);
    total += r->segments_in(k);
  }
  EXPECT_EQ(total, map.segment_count());
  // Every segment's midpoint lies in its band.
  for (SegmentId s = 0; s < map.segment_count(); ++s) {
    const double x = map.xy(s, 0.5 * map.segment(s).length_m)[r->axis()];
    const RegionId k = r->region_of(s);
    ASSERT_LT(k, 3u);
    EXPECT_GE(x, r->edges()[k] - 1e-6);
    EXPECT_LE(x, r->edges()[k + 1] + 1e-6);
  }
  EXPECT_EQ(r->region_of(static_cast<SegmentId>(map.segment_count())), kNoRegion);
}

TEST(MapRegions, SameMapSameSplit) {
  const AttitudeMap map = default_map();
  auto a = MapRegions::split(map, 3), b = MapRegions::split(default_map(), 3);
  ASSERT_TRUE(a.ok() && b.ok());
  for (SegmentId s = 0; s < map.segment_count(); ++s) EXPECT_EQ(a->region_of(s), b->region_of(s));
}

TEST(MapRegions, BorderSegmentsStartWhereAnotherRegionEnds) {
  const AttitudeMap map = default_map();
  auto r = MapRegions::split(map, 3);
  ASSERT_TRUE(r.ok());
  std::size_t borders = 0;
  for (SegmentId s = 0; s < map.segment_count(); ++s) {
    bool other = false;
    for (SegmentId p = 0; p < map.segment_count(); ++p)
      other = other || (map.segment(p).end == map.segment(s).start && r->region_of(p) != r->region_of(s));
    EXPECT_EQ(r->starts_at_border(s), other) << "segment " << s;
    borders += other;
  }
  EXPECT_GT(borders, 0u);
}

TEST(MapRegions, OneRegionHasNoBorders) {
  const AttitudeMap map = default_map();
  auto r = MapRegions::split(map, 1);
  ASSERT_TRUE(r.ok());
  for (SegmentId s = 0; s < map.segment_count(); ++s) {
    EXPECT_EQ(r->region_of(s), 0u);
    EXPECT_FALSE(r->starts_at_border(s));
  }
}

TEST(MapRegions, RejectsBadCountsAndEmptyMap) {
  const AttitudeMap map = default_map();
  auto zero = MapRegions::split(map, 0);
  ASSERT_FALSE(zero.ok());
  EXPECT_NE(zero.error().find("region count"), std::string::npos);
  EXPECT_FALSE(MapRegions::split(map, 65).ok());
  auto empty = MapRegions::split(AttitudeMap{}, 3);
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.error().find("empty"), std::string::npos);
}

}  // namespace
}  // namespace terraloc
