// MapBuilder: input validation, reverse-segment derivation, prefix integrals.
#include "map/map_builder.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

namespace terraloc {
namespace {

double polyline_length(const std::vector<Eigen::Vector2d>& p) {
  double len = 0.0;
  for (std::size_t i = 1; i < p.size(); ++i) len += (p[i] - p[i - 1]).norm();
  return len;
}

constexpr double kEndpointToleranceM = 1.0;

}  // namespace

std::string validate_segment_spec(const SegmentSpec& spec, std::size_t node_count,
                                  const std::vector<Eigen::Vector2d>& node_xy) {
  if (spec.start >= node_count)
    return fmt::format("start node {} does not exist ({} nodes)", spec.start, node_count);
  if (spec.end >= node_count)
    return fmt::format("end node {} does not exist ({} nodes)", spec.end, node_count);
  if (spec.polyline.size() < 2)
    return fmt::format("polyline has {} points, needs at least 2", spec.polyline.size());
  for (std::size_t i = 0; i < spec.polyline.size(); ++i)
    if (!spec.polyline[i].allFinite()) return fmt::format("polyline point {} is not finite", i);
  if (spec.pitch_deg.size() < 2)
    return fmt::format("pitch profile has {} samples, needs at least 2", spec.pitch_deg.size());
  if (spec.pitch_deg.size() > 0xFFFFFFF0u) return "pitch profile has too many samples";
  for (std::size_t i = 0; i < spec.pitch_deg.size(); ++i)
    if (!std::isfinite(spec.pitch_deg[i]) || std::fabs(spec.pitch_deg[i]) >= 90.0f)
      return fmt::format("pitch sample {} is {} (must be finite, |pitch| < 90°)", i, spec.pitch_deg[i]);
  if (!spec.roll_deg.empty() && spec.roll_deg.size() != spec.pitch_deg.size())
    return fmt::format("roll profile has {} samples but pitch has {}", spec.roll_deg.size(),
                       spec.pitch_deg.size());
  for (std::size_t i = 0; i < spec.roll_deg.size(); ++i)
    if (!std::isfinite(spec.roll_deg[i]) || std::fabs(spec.roll_deg[i]) >= 90.0f)
      return fmt::format("roll sample {} is {} (must be finite, |roll| < 90°)", i, spec.roll_deg[i]);
  if (!spec.pitch_var_deg2.empty() && spec.pitch_var_deg2.size() != spec.pitch_deg.size())
    return fmt::format("pitch variance has {} samples but pitch has {}", spec.pitch_var_deg2.size(),
                       spec.pitch_deg.size());
  for (std::size_t i = 0; i < spec.pitch_var_deg2.size(); ++i)
    if (!std::isfinite(spec.pitch_var_deg2[i]) || spec.pitch_var_deg2[i] < 0.0f || spec.pitch_var_deg2[i] > 100.0f)
      return fmt::format("pitch variance sample {} is {} (must be finite, in [0, 100] deg²)", i,
                         spec.pitch_var_deg2[i]);
  const double plen = polyline_length(spec.polyline);
  if (!(plen > 0.0)) return "polyline has zero length";
  if (!std::isfinite(spec.length_m) || spec.length_m < 0.0)
    return fmt::format("length {} m is not a positive finite number", spec.length_m);
  const double len = spec.length_m > 0.0 ? spec.length_m : plen;
  if (std::fabs(plen - len) > std::max(1.0, 0.01 * len))
    return fmt::format("length {:.3f} m disagrees with the polyline length {:.3f} m", len, plen);
  const double d0 = (spec.polyline.front() - node_xy[spec.start]).norm();
  const double d1 = (spec.polyline.back() - node_xy[spec.end]).norm();
  if (d0 > kEndpointToleranceM)
    return fmt::format("polyline starts {:.2f} m from its start node {}", d0, spec.start);
  if (d1 > kEndpointToleranceM)
    return fmt::format("polyline ends {:.2f} m from its end node {}", d1, spec.end);
  return "";
}

MapBuilder::MapBuilder(GeoOrigin origin, double nominal_spacing_m) {
  m_.origin_ = origin;
  m_.nominal_spacing_m_ = nominal_spacing_m;
}

NodeId MapBuilder::add_node(const Eigen::Vector2d& xy) {
  m_.node_xy_.push_back(xy);
  if (!xy.allFinite() && deferred_error_.empty())
    deferred_error_ = fmt::format("node {} has a non-finite position", m_.node_xy_.size() - 1);
  return static_cast<NodeId>(m_.node_xy_.size() - 1);
}

void MapBuilder::reserve_samples(std::size_t samples, bool with_roll) {
  m_.pitch_.reserve(samples);
  m_.prefix_.reserve(samples);
  if (with_roll) m_.roll_.reserve(samples);
}

Result<SegmentId> MapBuilder::append(const SegmentSpec& spec, bool reversed) {
  const auto id = static_cast<SegmentId>(m_.segments_.size());
  const double len = spec.length_m > 0.0 ? spec.length_m : polyline_length(spec.polyline);
  const std::size_t n = spec.pitch_deg.size();
  AttitudeMap::SegData d;
  d.count = static_cast<std::uint32_t>(n);
  d.pitch_offset = m_.pitch_.size();
  const double spacing = len / static_cast<double>(n - 1);
  d.inv_spacing = 1.0 / spacing;
  const float sign = reversed ? -1.0f : 1.0f;
  for (std::size_t i = 0; i < n; ++i)
    m_.pitch_.push_back(sign * spec.pitch_deg[reversed ? n - 1 - i : i]);
  if (!spec.roll_deg.empty()) {
    d.roll_offset = m_.roll_.size();
    for (std::size_t i = 0; i < n; ++i)
      m_.roll_.push_back(sign * spec.roll_deg[reversed ? n - 1 - i : i]);
  }
  if (!spec.pitch_var_deg2.empty()) {
    d.var_offset = m_.pitch_var_.size();
    for (std::size_t i = 0; i < n; ++i) m_.pitch_var_.push_back(spec.pitch_var_deg2[reversed ? n - 1 - i : i]);
  }
  d.poly_offset = m_.poly_.size();
  d.poly_count = static_cast<std::uint32_t>(spec.polyline.size());
  double cs = 0.0;
  for (std::size_t i = 0; i < spec.polyline.size(); ++i) {
    const std::size_t j = reversed ? spec.polyline.size() - 1 - i : i;
    if (i > 0) cs += (spec.polyline[j] - m_.poly_.back()).norm();
    m_.poly_.push_back(spec.polyline[j]);
    m_.poly_s_.push_back(cs);
  }
  d.poly_scale = cs / len;
  m_.seg_data_.push_back(d);
  m_.segments_.push_back(Segment{reversed ? spec.end : spec.start, reversed ? spec.start : spec.end,
                                 len, spacing, kNoSegment, spec.name});
  return id;
}

Result<SegmentId> MapBuilder::add_segment(const SegmentSpec& spec) {
  const std::string why = validate_segment_spec(spec, m_.node_xy_.size(), m_.node_xy_);
  if (!why.empty())
    return Error{fmt::format("segment {} ('{}'): {}", m_.segments_.size(), spec.name, why)};
  return append(spec, false);
}

Result<SegmentId> MapBuilder::add_two_way(const SegmentSpec& forward) {
  auto f = add_segment(forward);
  if (!f) return f;
  auto r = append(forward, true);
  pair_reverse(*f, *r);
  return f;
}

void MapBuilder::pair_reverse(SegmentId a, SegmentId b) {
  const auto n = m_.segments_.size();
  if (a >= n || b >= n || a == b) {
    if (deferred_error_.empty())
      deferred_error_ = fmt::format("cannot pair segments {} and {} as reverses ({} segments)", a, b, n);
    return;
  }
  m_.segments_[a].reverse = b;
  m_.segments_[b].reverse = a;
}

Result<AttitudeMap> MapBuilder::build() {
  if (!deferred_error_.empty()) return Error{deferred_error_};
  if (m_.segments_.empty()) return Error{"map has no segments"};
  if (const MismatchModel& mm = m_.mismatch_; mm.known) {
    const bool ok = std::isfinite(mm.offset_std_deg) && mm.offset_std_deg >= 0 && mm.offset_std_deg < 10 &&
                    std::isfinite(mm.white_std_deg) && mm.white_std_deg >= 0 && mm.white_std_deg < 10 &&
                    std::isfinite(mm.offset_length_m) && mm.offset_length_m > 0 && mm.offset_length_m < 1e6 &&
                    std::isfinite(mm.white_length_m) && mm.white_length_m > 0 && mm.white_length_m < 1e6;
    if (!ok)
      return Error{"mismatch model: std devs must be finite in [0, 10) deg and correlation lengths in (0, 1e6) m"};
  }
  const auto& segs = m_.segments_;
  for (SegmentId i = 0; i < segs.size(); ++i) {
    const SegmentId r = segs[i].reverse;
    if (r == kNoSegment) continue;
    if (r >= segs.size() || segs[r].reverse != i)
      return Error{fmt::format("segment {}: reverse {} does not point back", i, r)};
    if (segs[r].start != segs[i].end || segs[r].end != segs[i].start)
      return Error{fmt::format("segment {}: reverse {} does not join the same nodes", i, r)};
    if (std::fabs(segs[r].length_m - segs[i].length_m) > 1e-6 * segs[i].length_m)
      return Error{fmt::format("segment {}: reverse {} has a different length", i, r)};
  }
  // Trapezoid prefix integrals in deg·samples: T[0] = 0, T[k+1] = T[k] + (p_k + p_{k+1})/2,
  // accumulated in double; stored as float offsets from a double anchor every
  // kAnchorStride samples (error ≤ float eps × |T within one stride|).
  m_.prefix_.resize(m_.pitch_.size());
  m_.anchors_.clear();
  m_.total_length_m_ = 0.0;
  for (SegmentId i = 0; i < segs.size(); ++i) {
    AttitudeMap::SegData& d = m_.seg_data_[i];
    const float* p = m_.pitch_.data() + d.pitch_offset;
    d.anchor_offset = m_.anchors_.size();
    double t = 0.0, anchor = 0.0;
    for (std::size_t k = 0; k < d.count; ++k) {
      if (k > 0) t += 0.5 * (static_cast<double>(p[k - 1]) + static_cast<double>(p[k]));
      if (k % AttitudeMap::kAnchorStride == 0) {
        anchor = t;
        m_.anchors_.push_back(anchor);
      }
      m_.prefix_[d.pitch_offset + k] = static_cast<float>(t - anchor);
    }
    m_.total_length_m_ += segs[i].length_m;
  }
  m_.outgoing_.assign(m_.node_xy_.size(), {});
  for (SegmentId i = 0; i < segs.size(); ++i) m_.outgoing_[segs[i].start].push_back(i);
  for (auto& o : m_.outgoing_) o.shrink_to_fit();
  m_.pitch_.shrink_to_fit();
  m_.prefix_.shrink_to_fit();
  m_.roll_.shrink_to_fit();
  m_.pitch_var_.shrink_to_fit();
  m_.anchors_.shrink_to_fit();
  m_.poly_.shrink_to_fit();
  m_.poly_s_.shrink_to_fit();
  AttitudeMap out = std::move(m_);
  m_ = AttitudeMap{};
  deferred_error_.clear();
  out.compute_detail_stats();
  return out;
}

}  // namespace terraloc
