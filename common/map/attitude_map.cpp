// Lookups of the terrain attitude map: interpolation, box means, geometry.
#include "map/attitude_map.hpp"

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>

namespace terraloc {
namespace {

/// Sample interval index k ∈ [0, n−2] and fraction f ∈ [0, 1] of position s.
inline void locate(double s, double inv_h, std::uint32_t n, std::size_t* k, double* f) {
  const double u = s * inv_h;
  const double last = static_cast<double>(n - 2);
  double fl = std::floor(u);
  if (fl > last) fl = last;
  if (!(fl >= 0.0)) fl = 0.0;  // also NaN: no out-of-range index, the value stays NaN
  *k = static_cast<std::size_t>(fl);
  *f = u - fl;
}

}  // namespace

ProfileSample AttitudeMap::interpolate(const float* v, const SegData& d, double s_m,
                                       double length) const {
  const double s = std::clamp(s_m, 0.0, length);
  std::size_t k = 0;
  double f = 0.0;
  locate(s, d.inv_spacing, d.count, &k, &f);
  const double a = v[k];
  const double b = v[k + 1];
  return {a + f * (b - a), (b - a) * d.inv_spacing};
}

ProfileSample AttitudeMap::pitch(SegmentId id, double s_m) const {
  const SegData& d = seg_data_[id];
  return interpolate(pitch_.data() + d.pitch_offset, d, s_m, segments_[id].length_m);
}

ProfileSample AttitudeMap::roll(SegmentId id, double s_m) const {
  const SegData& d = seg_data_[id];
  if (d.roll_offset == kNoOffset) return {0.0, 0.0};
  return interpolate(roll_.data() + d.roll_offset, d, s_m, segments_[id].length_m);
}

double AttitudeMap::pitch_integral(const SegData& d, double spacing, double s) const {
  std::size_t k = 0;
  double f = 0.0;
  locate(s, d.inv_spacing, d.count, &k, &f);
  const float* p = pitch_.data() + d.pitch_offset;
  const double t_k = anchors_[d.anchor_offset + k / kAnchorStride] +
                     static_cast<double>(prefix_[d.pitch_offset + k]);
  const double a = p[k];
  const double b = p[k + 1];
  // Trapezoid integral of the linear interpolant up to sample k, plus the
  // partial interval ∫_0^f (a + t(b − a)) dt = f a + f²(b − a)/2.
  return spacing * (t_k + f * a + 0.5 * f * f * (b - a));
}

double AttitudeMap::pitch_box_mean(SegmentId id, double s_m, double width_m) const {
  const Segment& seg = segments_[id];
  const SegData& d = seg_data_[id];
  const double half = 0.5 * std::max(width_m, 0.0);
  const double lo = std::clamp(s_m - half, 0.0, seg.length_m);
  const double hi = std::clamp(s_m + half, 0.0, seg.length_m);
  if (!(hi - lo > 1e-9)) return pitch(id, s_m).value_deg;
  return (pitch_integral(d, seg.spacing_m, hi) - pitch_integral(d, seg.spacing_m, lo)) / (hi - lo);
}

std::span<const float> AttitudeMap::pitch_samples(SegmentId id) const {
  const SegData& d = seg_data_[id];
  return {pitch_.data() + d.pitch_offset, d.count};
}

std::span<const float> AttitudeMap::pitch_variance_samples(SegmentId id) const {
  const SegData& d = seg_data_[id];
  if (d.var_offset == kNoOffset) return {};
  return {pitch_var_.data() + d.var_offset, d.count};
}

double AttitudeMap::pitch_variance(SegmentId id, double s_m) const {
  const SegData& d = seg_data_[id];
  if (d.var_offset == kNoOffset || std::isnan(s_m)) return NAN;
  return interpolate(pitch_var_.data() + d.var_offset, d, s_m, segments_[id].length_m).value_deg;
}

std::span<const float> AttitudeMap::roll_samples(SegmentId id) const {
  const SegData& d = seg_data_[id];
  if (d.roll_offset == kNoOffset) return {};
  return {roll_.data() + d.roll_offset, d.count};
}

std::span<const Eigen::Vector2d> AttitudeMap::polyline(SegmentId id) const {
  const SegData& d = seg_data_[id];
  return {poly_.data() + d.poly_offset, d.poly_count};
}

Eigen::Vector2d AttitudeMap::xy(SegmentId id, double s_m) const {
  const Segment& seg = segments_[id];
  const SegData& d = seg_data_[id];
  const double s = std::clamp(s_m, 0.0, seg.length_m) * d.poly_scale;
  const double* cs = poly_s_.data() + d.poly_offset;
  const Eigen::Vector2d* pts = poly_.data() + d.poly_offset;
  // Index of the polyline edge containing s (binary search on cumulative length).
  const double* it = std::upper_bound(cs, cs + d.poly_count, s);
  std::size_t i = static_cast<std::size_t>(it - cs);
  i = std::clamp<std::size_t>(i, 1, d.poly_count - 1) - 1;
  const double edge = cs[i + 1] - cs[i];
  const double f = edge > 0.0 ? std::clamp((s - cs[i]) / edge, 0.0, 1.0) : 0.0;
  return pts[i] + f * (pts[i + 1] - pts[i]);
}

LatLon AttitudeMap::latlon(SegmentId id, double s_m) const {
  const GeographicLib::LocalCartesian lc(origin_.lat_deg, origin_.lon_deg, origin_.height_m);
  const Eigen::Vector2d p = xy(id, s_m);
  double lat = 0, lon = 0, h = 0;
  lc.Reverse(p.x(), p.y(), 0.0, lat, lon, h);
  return {lat, lon};
}

std::size_t AttitudeMap::memory_bytes() const {
  std::size_t b = sizeof(*this);
  b += node_xy_.capacity() * sizeof(Eigen::Vector2d);
  b += segments_.capacity() * sizeof(Segment);
  for (const Segment& s : segments_) b += s.name.capacity() > 15 ? s.name.capacity() + 1 : 0;
  b += seg_data_.capacity() * sizeof(SegData);
  b += outgoing_.capacity() * sizeof(std::vector<SegmentId>);
  for (const auto& o : outgoing_) b += o.capacity() * sizeof(SegmentId);
  b += pitch_.capacity() * sizeof(float) + prefix_.capacity() * sizeof(float);
  b += pitch_var_.capacity() * sizeof(float);
  b += anchors_.capacity() * sizeof(double) + roll_.capacity() * sizeof(float);
  b += poly_.capacity() * sizeof(Eigen::Vector2d) + poly_s_.capacity() * sizeof(double);
  return b;
}

void AttitudeMap::compute_detail_stats() {
  // Sampled over the network with a deterministic stride (at most 20,000
  // points per statistic): the variance of the map detail a box filter of
  // width w removes, and how fast pitch changes along the road.
  for (std::size_t k = 0; k < DetailStats::kWidths; ++k) {
    const double w = static_cast<double>(std::size_t{1} << k);
    double acc = 0.0;
    std::size_t n = 0;
    for (SegmentId id = 0; id < segment_count() && n < 20000; ++id) {
      const double len = segment(id).length_m;
      for (double s = 0.5 * w; s < len - 0.5 * w && n < 20000; s += 7.3) {
        const double d = pitch(id, s).value_deg - pitch_box_mean(id, s, w);
        acc += d * d;
        ++n;
      }
    }
    detail_stats_.width_m[k] = w;
    detail_stats_.variance_deg2[k] = n > 0 ? acc / static_cast<double>(n) : 0.0;
  }
  double acc = 0.0;
  std::size_t n = 0;
  for (SegmentId id = 0; id < segment_count() && n < 20000; ++id)
    for (double s = 0.0; s + 1.0 < segment(id).length_m && n < 20000; s += 7.3, ++n) {
      const double d = pitch(id, s + 1.0).value_deg - pitch(id, s).value_deg;
      acc += d * d;
    }
  detail_stats_.pitch_change_per_m = n > 0 && acc > 0 ? std::sqrt(acc / static_cast<double>(n)) : 0.1;
}

}  // namespace terraloc
