// Tests of RoutePath (track/route_path.hpp) on chains of default_map()
// segments: path distances across joins, append/advance/drop of the front,
// locate, and look-ups that equal the map's own.
#include "track/route_path.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "map/synth_network.hpp"

namespace terraloc {
namespace {

const AttitudeMap& test_map() {
  static const AttitudeMap map = default_map();
  return map;
}

// A chain of `n` consecutive segments from segment 0, never a U-turn.
std::vector<SegmentId> chain(std::size_t n) {
  const AttitudeMap& map = test_map();
  std::vector<SegmentId> c{0};
  while (c.size() < n) {
    const Segment& last = map.segment(c.back());
    SegmentId next = kNoSegment;
    for (SegmentId o : map.outgoing(last.end))
      if (o != last.reverse) {
        next = o;
        break;
      }
    EXPECT_NE(next, kNoSegment);
    c.push_back(next);
  }
  return c;
}

double len(SegmentId id) { return test_map().segment(id).length_m; }

RoutePath path_of(const std::vector<SegmentId>& c) {
  RoutePath p(&test_map(), c[0]);
  for (std::size_t i = 1; i < c.size(); ++i) EXPECT_TRUE(p.append(c[i]));
  return p;
}

TEST(RoutePath, OneSegmentStartsAtZeroAndEndsAtItsLength) {
  const RoutePath p(&test_map(), 5);
  EXPECT_EQ(p.size(), 1u);
  EXPECT_EQ(p.current(), 5u);
  EXPECT_EQ(p.last(), 5u);
  EXPECT_EQ(p.current_index(), 0u);
  EXPECT_EQ(p.start_at(0), 0.0);
  EXPECT_DOUBLE_EQ(p.current_length(), len(5));
  EXPECT_DOUBLE_EQ(p.end_distance(), len(5));
}

TEST(RoutePath, AppendedSegmentsStartWhereThePreviousEnds) {
  const auto c = chain(4);
  const RoutePath p = path_of(c);
  ASSERT_EQ(p.size(), 4u);
  double start = 0.0;
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(p.at(i), c[i]);
    EXPECT_DOUBLE_EQ(p.start_at(i), start) << i;
    start += len(c[i]);
  }
  EXPECT_DOUBLE_EQ(p.end_distance(), start);
  EXPECT_EQ(p.last(), c[3]);
  EXPECT_EQ(p.current(), c[0]);
}

TEST(RoutePath, FullChainAheadOfTheOriginRefusesAnAppend) {
  const auto c = chain(RoutePath::kCapacity + 1);
  RoutePath p(&test_map(), c[0]);
  for (std::size_t i = 1; i < RoutePath::kCapacity; ++i) ASSERT_TRUE(p.append(c[i]));
  EXPECT_TRUE(p.full());
  const double end = p.end_distance();
  EXPECT_FALSE(p.append(c[RoutePath::kCapacity]));
  EXPECT_EQ(p.size(), RoutePath::kCapacity);
  EXPECT_EQ(p.end_distance(), end);
  EXPECT_EQ(p.last(), c[RoutePath::kCapacity - 1]);
}

TEST(RoutePath, AdvanceShiftsDistancesAndKeepsOnePreviousSegment) {
  const auto c = chain(4);
  RoutePath p = path_of(c);
  EXPECT_DOUBLE_EQ(p.advance(), len(c[0]));
  EXPECT_EQ(p.current(), c[1]);
  EXPECT_EQ(p.current_index(), 1u);
  EXPECT_EQ(p.size(), 4u);
  EXPECT_DOUBLE_EQ(p.start_at(0), -len(c[0]));
  EXPECT_EQ(p.start_at(1), 0.0);
  EXPECT_DOUBLE_EQ(p.end_distance(), len(c[1]) + len(c[2]) + len(c[3]));

  // The second advance drops c[0]: only one segment behind the origin.
  EXPECT_DOUBLE_EQ(p.advance(), len(c[1]));
  EXPECT_EQ(p.size(), 3u);
  EXPECT_EQ(p.at(0), c[1]);
  EXPECT_EQ(p.current(), c[2]);
  EXPECT_EQ(p.current_index(), 1u);
  EXPECT_DOUBLE_EQ(p.start_at(0), -len(c[1]));
  EXPECT_EQ(p.start_at(1), 0.0);
  EXPECT_DOUBLE_EQ(p.start_at(2), len(c[2]));
}

TEST(RoutePath, AdvanceOnTheLastSegmentDoesNothing) {
  RoutePath p(&test_map(), 3);
  EXPECT_EQ(p.advance(), 0.0);
  EXPECT_EQ(p.current(), 3u);
  EXPECT_EQ(p.size(), 1u);
}

TEST(RoutePath, AppendToAFullChainWithAPreviousSegmentDropsTheFront) {
  const auto c = chain(RoutePath::kCapacity + 1);
  RoutePath p(&test_map(), c[0]);
  for (std::size_t i = 1; i < RoutePath::kCapacity; ++i) ASSERT_TRUE(p.append(c[i]));
  p.advance();  // current c[1], c[0] behind
  const double end = p.end_distance();
  ASSERT_TRUE(p.append(c[RoutePath::kCapacity]));
  EXPECT_EQ(p.size(), RoutePath::kCapacity);
  EXPECT_EQ(p.at(0), c[1]);
  EXPECT_EQ(p.current(), c[1]);
  EXPECT_EQ(p.current_index(), 0u);
  EXPECT_EQ(p.last(), c[RoutePath::kCapacity]);
  EXPECT_DOUBLE_EQ(p.start_at(RoutePath::kCapacity - 1), end);
  EXPECT_DOUBLE_EQ(p.end_distance(), end + len(c[RoutePath::kCapacity]));
}

TEST(RoutePath, LocateFindsTheSegmentAndTheDistanceInIt) {
  const auto c = chain(3);
  const RoutePath p = path_of(c);
  const double l0 = len(c[0]), l1 = len(c[1]);
  struct Case {
    double d;
    SegmentId seg;
    double s;
  };
  const Case cases[] = {
      {0.0, c[0], 0.0},          {10.0, c[0], 10.0},        {l0 - 0.5, c[0], l0 - 0.5},
      {l0, c[1], 0.0},           {l0 + 7.25, c[1], 7.25},   {l0 + l1 + 1.0, c[2], 1.0},
      {-3.0, c[0], 0.0},  // before the chain: clamped to its start
  };
  for (const Case& k : cases) {
    const auto [seg, s] = p.locate(k.d);
    EXPECT_EQ(seg, k.seg) << "d " << k.d;
    EXPECT_NEAR(s, k.s, 1e-9) << "d " << k.d;
  }
  EXPECT_EQ(p.locate(p.end_distance() + 50.0).first, c[2]);  // past the end: the last segment
}

TEST(RoutePath, LocateBehindTheOriginUsesThePreviousSegment) {
  const auto c = chain(3);
  RoutePath p = path_of(c);
  p.advance();
  const auto [seg, s] = p.locate(-2.0);
  EXPECT_EQ(seg, c[0]);
  EXPECT_NEAR(s, len(c[0]) - 2.0, 1e-9);
}

TEST(RoutePath, PitchRollAndSlopeEqualTheMapsAtTheLocatedPoint) {
  const AttitudeMap& map = test_map();
  const auto c = chain(4);
  RoutePath p = path_of(c);
  p.advance();
  ASSERT_TRUE(p.has_roll());  // default_map() has roll
  for (double d = p.start_at(0); d < p.end_distance(); d += 3.7) {
    const auto [seg, s] = p.locate(d);
    EXPECT_EQ(p.pitch(d), map.pitch(seg, s).value_deg) << d;
    EXPECT_EQ(p.pitch_slope(d), map.pitch(seg, s).slope_deg_per_m) << d;
    EXPECT_EQ(p.roll(d), map.roll(seg, s).value_deg) << d;
  }
  // And at the join, the next segment's start.
  EXPECT_EQ(p.pitch(p.start_at(2)), map.pitch(c[2], 0.0).value_deg);
}

TEST(RoutePath, PitchMeanWithinASegmentIsTheMapsBoxMean) {
  const AttitudeMap& map = test_map();
  const auto c = chain(2);
  const RoutePath p = path_of(c);
  EXPECT_NEAR(p.pitch_mean(20.0, 30.0), map.pitch_box_mean(c[0], 25.0, 10.0), 1e-12);
  EXPECT_EQ(p.pitch_mean(20.0, 20.0), p.pitch(20.0));  // empty interval: the point value
}

TEST(RoutePath, PitchMeanAcrossAJoinIsTheLengthWeightedMeanOfBothParts) {
  const AttitudeMap& map = test_map();
  const auto c = chain(2);
  const RoutePath p = path_of(c);
  const double l0 = len(c[0]);
  const double a = l0 - 4.0, b = l0 + 6.0;
  const double want = (map.pitch_box_mean(c[0], l0 - 2.0, 4.0) * 4.0 + map.pitch_box_mean(c[1], 3.0, 6.0) * 6.0) / 10.0;
  EXPECT_NEAR(p.pitch_mean(a, b), want, 1e-12);
}

TEST(RoutePath, PitchMeanBeyondTheChainHoldsTheEndValue) {
  const AttitudeMap& map = test_map();
  const RoutePath p(&test_map(), 0);
  const double l = len(0);
  // [l - 2, l + 2]: 2 m of the segment, then 2 m of its end value.
  const double want = (map.pitch_box_mean(0, l - 1.0, 2.0) * 2.0 + map.pitch(0, l).value_deg * 2.0) / 4.0;
  EXPECT_NEAR(p.pitch_mean(l - 2.0, l + 2.0), want, 1e-12);
}

TEST(RoutePath, PastNodeMeasuresFromTheIntersection) {
  const AttitudeMap& map = test_map();
  const auto c = chain(3);
  const RoutePath p = path_of(c);
  const NodeId n1 = map.segment(c[1]).start;
  EXPECT_DOUBLE_EQ(p.past_node(n1, p.start_at(1) + 12.0), 12.0);
  EXPECT_DOUBLE_EQ(p.past_node(map.segment(c[0]).start, 5.0), 5.0);
  NodeId absent = 0;
  while (absent == map.segment(c[0]).start || absent == map.segment(c[1]).start ||
         absent == map.segment(c[2]).start)
    ++absent;
  EXPECT_TRUE(std::isnan(p.past_node(absent, 5.0)));
}

TEST(RoutePath, RebuiltFromItsPartsEqualsTheOriginal) {
  const auto c = chain(5);
  RoutePath p = path_of(c);
  p.advance();
  SegmentId segs[RoutePath::kCapacity];
  double starts[RoutePath::kCapacity];
  for (std::size_t i = 0; i < p.size(); ++i) {
    segs[i] = p.at(i);
    starts[i] = p.start_at(i);
  }
  const RoutePath q(&test_map(), segs, starts, p.size(), p.current_index());
  EXPECT_EQ(q.size(), p.size());
  EXPECT_EQ(q.current(), p.current());
  EXPECT_EQ(q.end_distance(), p.end_distance());
  for (double d = -20.0; d < p.end_distance(); d += 11.0) {
    EXPECT_EQ(q.locate(d), p.locate(d)) << d;
    EXPECT_EQ(q.pitch(d), p.pitch(d)) << d;
  }
}

}  // namespace
}  // namespace terraloc
