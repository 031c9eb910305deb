// Tests of the road-as-driven presets of PerturbOptions: the calibrated
// two-part Gauss–Markov mismatch (RMS and correlation), the ISO preset equal
// bit for bit to the perturbation before the presets, reverse segments, and
// option validation.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include "map/map_builder.hpp"
#include "map/road_roughness.hpp"
#include "map/synth_network.hpp"
#include "map/synth_profile.hpp"

namespace terraloc {
namespace {

/// A flat, straight two-way road of `length_m` (pitch 0: the perturbed pitch
/// is the perturbation itself).
AttitudeMap flat_road(double length_m, double spacing_m = 0.5) {
  MapBuilder b({}, spacing_m);
  const NodeId a = b.add_node({0.0, 0.0}), z = b.add_node({length_m, 0.0});
  SegmentSpec s;
  s.start = a;
  s.end = z;
  s.polyline = {{0.0, 0.0}, {length_m, 0.0}};
  s.pitch_deg.assign(static_cast<std::size_t>(std::lround(length_m / spacing_m)) + 1, 0.0F);
  EXPECT_TRUE(b.add_two_way(s));
  return b.build().value();
}

/// Sample autocorrelation of x (mean removed) at lag k samples.
double autocorrelation(const std::vector<double>& x, std::size_t k) {
  double mean = 0;
  for (double v : x) mean += v;
  mean /= static_cast<double>(x.size());
  double c0 = 0, ck = 0;
  for (std::size_t i = 0; i < x.size(); ++i) c0 += (x[i] - mean) * (x[i] - mean);
  for (std::size_t i = 0; i + k < x.size(); ++i) ck += (x[i] - mean) * (x[i + k] - mean);
  return ck / c0;
}

TEST(PerturbedSurveyed, RmsAndCorrelationMatchTheTwoGaussMarkovParts) {
  // Arrange: 100 km of flat road (200 long correlation lengths).
  const PerturbOptions po = PerturbOptions::surveyed_highway();
  const AttitudeMap m = flat_road(100000.0);
  // Act
  const AttitudeMap t = perturbed_map(m, po, 11).value();
  // Assert
  const auto p = t.pitch_samples(0);
  std::vector<double> x(p.begin(), p.end());
  double s2 = 0;
  for (double v : x) s2 += v * v;
  const double vs = po.gm_short_std_deg * po.gm_short_std_deg, vl = po.gm_long_std_deg * po.gm_long_std_deg;
  EXPECT_NEAR(std::sqrt(s2 / static_cast<double>(x.size())), std::sqrt(vs + vl), 0.05 * std::sqrt(vs + vl));
  const double h = m.segment(0).spacing_m;
  for (double lag_m : {2.5, 30.0, 100.0, 500.0}) {
    const double model = (vs * std::exp(-lag_m / po.gm_short_length_m) + vl * std::exp(-lag_m / po.gm_long_length_m)) /
                         (vs + vl);
    EXPECT_NEAR(autocorrelation(x, static_cast<std::size_t>(std::lround(lag_m / h))), model, 0.05)
        << "lag " << lag_m << " m";
  }
}

TEST(PerturbedSurveyed, ReverseSegmentGetsTheSamePerturbationReversedAndNegated) {
  const AttitudeMap m = flat_road(5000.0);
  const AttitudeMap t = perturbed_map(m, PerturbOptions::surveyed_highway(), 5).value();
  const auto f = t.pitch_samples(0), r = t.pitch_samples(m.segment(0).reverse);
  ASSERT_EQ(f.size(), r.size());
  for (std::size_t k = 0; k < f.size(); ++k) ASSERT_FLOAT_EQ(f[k], -r[f.size() - 1 - k]) << k;
}

TEST(PerturbedSurveyed, DeterministicPerSeedAndDifferentAcrossSeeds) {
  const AttitudeMap m = flat_road(2000.0);
  const auto po = PerturbOptions::surveyed_highway();
  const AttitudeMap a = perturbed_map(m, po, 3).value(), b = perturbed_map(m, po, 3).value(),
                    c = perturbed_map(m, po, 4).value();
  const auto pa = a.pitch_samples(0), pb = b.pitch_samples(0), pc = c.pitch_samples(0);
  EXPECT_TRUE(std::equal(pa.begin(), pa.end(), pb.begin()));
  EXPECT_NE(pa[1000], pc[1000]);
}

TEST(PerturbedSurveyed, MismatchModelIsTheTwoParts) {
  const auto po = PerturbOptions::surveyed_highway();
  const MismatchModel mm = po.mismatch_model();
  EXPECT_TRUE(mm.known);
  EXPECT_EQ(mm.offset_std_deg, po.gm_long_std_deg);
  EXPECT_EQ(mm.offset_length_m, po.gm_long_length_m);
  EXPECT_EQ(mm.white_std_deg, po.gm_short_std_deg);
  EXPECT_EQ(mm.white_length_m, po.gm_short_length_m);
  EXPECT_FALSE(PerturbOptions::iso_roughness().mismatch_model().known);
}

/// The perturbation as it was before the presets (the ISO component through
/// the wheelbase, white roll noise), written out from the public pieces.
std::vector<float> reference_iso_pitch(const AttitudeMap& map, SegmentId id, const PerturbOptions& opt,
                                       std::uint64_t seed, std::vector<float>* roll) {
  constexpr double kRadToDeg = 180.0 / std::numbers::pi;
  const Segment& seg = map.segment(id);
  const SegmentId canon = seg.reverse == kNoSegment ? id : std::min(id, seg.reverse);
  const bool flipped = canon != id;
  const auto p = map.pitch_samples(id);
  const auto r = map.roll_samples(id);
  const std::size_t n = p.size();
  Rng rng = Rng::stream(seed, canon);
  RoughnessOptions ro;
  ro.road_class = opt.road_class;
  ro.gd_scale = opt.independent_fraction * opt.independent_fraction;
  ro.n_min = opt.n_min;
  ro.n_max = opt.n_max;
  ro.components = opt.components;
  const RoughnessProfile extra(ro, rng);
  std::vector<double> dz(n, 0.0);
  extra.add_wheelbase_difference_grid(0.0, seg.spacing_m, n, opt.wheelbase_m, dz.data());
  std::vector<float> out(n);
  const double sign = flipped ? -1.0 : 1.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double t = std::tan(p[k] / kRadToDeg) + sign * dz[flipped ? n - 1 - k : k] / opt.wheelbase_m;
    out[k] = static_cast<float>(std::atan(t) * kRadToDeg + sign * opt.pitch_bias_deg);
  }
  roll->clear();
  if (!r.empty()) {
    std::vector<double> e(n);
    for (auto& v : e) v = opt.roll_noise_deg * rng.normal();
    for (std::size_t k = 0; k < n; ++k) roll->push_back(static_cast<float>(r[k] + sign * e[flipped ? n - 1 - k : k]));
  }
  return out;
}

TEST(PerturbedIso, PresetIsTheDefaultAndBitIdenticalToThePerturbationBeforePresets) {
  const PerturbOptions iso = PerturbOptions::iso_roughness(), def{};
  EXPECT_EQ(iso.independent_fraction, def.independent_fraction);
  EXPECT_EQ(iso.gm_short_std_deg, 0.0);
  EXPECT_EQ(iso.gm_long_std_deg, 0.0);
  NetworkOptions no = default_map_options();
  no.profile.with_roll = true;  // roll too
  const AttitudeMap m = synth_network(no).value();
  PerturbOptions biased = iso;
  biased.pitch_bias_deg = -0.1;
  for (const PerturbOptions& po : {iso, biased}) {
    const AttitudeMap t = perturbed_map(m, po, 42).value();
    for (SegmentId s = 0; s < m.segment_count(); ++s) {
      std::vector<float> roll;
      const std::vector<float> want = reference_iso_pitch(m, s, po, 42, &roll);
      const auto got = t.pitch_samples(s), got_roll = t.roll_samples(s);
      ASSERT_EQ(got.size(), want.size());
      for (std::size_t k = 0; k < want.size(); ++k)
        ASSERT_EQ(std::bit_cast<std::uint32_t>(got[k]), std::bit_cast<std::uint32_t>(want[k])) << s << "/" << k;
      ASSERT_EQ(got_roll.size(), roll.size());
      for (std::size_t k = 0; k < roll.size(); ++k)
        ASSERT_EQ(std::bit_cast<std::uint32_t>(got_roll[k]), std::bit_cast<std::uint32_t>(roll[k])) << s << "/" << k;
    }
  }
}

TEST(PerturbedOptions, IsValidRejectsBadGaussMarkovFields) {
  EXPECT_EQ(PerturbOptions::surveyed_highway().IsValid().error(), "");
  EXPECT_EQ(PerturbOptions::iso_roughness().IsValid().error(), "");
  auto bad = [](auto edit) {
    PerturbOptions o = PerturbOptions::surveyed_highway();
    edit(o);
    const Status s = o.IsValid();
    return !s && !s.error().empty();
  };
  EXPECT_TRUE(bad([](PerturbOptions& o) { o.gm_short_std_deg = -0.1; }));
  EXPECT_TRUE(bad([](PerturbOptions& o) { o.gm_long_std_deg = NAN; }));
  EXPECT_TRUE(bad([](PerturbOptions& o) { o.gm_long_std_deg = INFINITY; }));
  EXPECT_TRUE(bad([](PerturbOptions& o) { o.gm_short_length_m = 0.0; }));
  EXPECT_TRUE(bad([](PerturbOptions& o) { o.gm_long_length_m = -5.0; }));
  EXPECT_TRUE(bad([](PerturbOptions& o) { o.gm_long_length_m = NAN; }));
  // perturbed_map refuses them with the reason.
  PerturbOptions o = PerturbOptions::surveyed_highway();
  o.gm_short_length_m = 0.0;
  const auto r = perturbed_map(flat_road(100.0), o, 1);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("correlation length"), std::string::npos);
}

TEST(PerturbedOptions, RoadNamesRoundTrip) {
  for (RoadMismatch r : {RoadMismatch::kIsoRoughness, RoadMismatch::kSurveyedHighway})
    EXPECT_EQ(parse_road_mismatch(to_string(r)), r);
  EXPECT_FALSE(parse_road_mismatch("smooth"));
}

}  // namespace
}  // namespace terraloc
