// Offline tracking of a recorded drive: truth projection and scoring.
#include "track/recorded_run.hpp"

#include "allan/confidence.hpp"

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

namespace terraloc {
namespace {

/// Two-sided 95 % band of χ² with 1 and 2 degrees of freedom.
const double kChi2Lo1 = allan::chi2_quantile(0.025, 1), kChi2Hi1 = allan::chi2_quantile(0.975, 1);
const double kChi2Lo2 = allan::chi2_quantile(0.025, 2), kChi2Hi2 = allan::chi2_quantile(0.975, 2);

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  const auto k = static_cast<std::size_t>(std::clamp(q * static_cast<double>(v.size() - 1), 0.0,
                                                     static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

MapProjector::MapProjector(const AttitudeMap& map) : map_(&map) {}

Eigen::Vector2d MapProjector::to_xy(LatLon p) const {
  const GeoOrigin& o = map_->origin();
  const GeographicLib::LocalCartesian lc(o.lat_deg, o.lon_deg, o.height_m);
  double x = 0, y = 0, z = 0;
  lc.Forward(p.lat_deg, p.lon_deg, o.height_m, x, y, z);
  return {x, y};
}

std::optional<MapPosition> MapProjector::project(LatLon p, double max_lateral_m,
                                                 const Eigen::Vector2d* heading) const {
  if (!std::isfinite(p.lat_deg) || !std::isfinite(p.lon_deg)) return std::nullopt;
  const Eigen::Vector2d q = to_xy(p);
  std::optional<MapPosition> best;
  for (SegmentId id = 0; id < map_->segment_count(); ++id) {
    const auto poly = map_->polyline(id);
    const double len = map_->segment(id).length_m;
    double arc = 0.0, total = 0.0;
    for (std::size_t i = 1; i < poly.size(); ++i) total += (poly[i] - poly[i - 1]).norm();
    const double scale = total > 0 ? len / total : 1.0;  // polyline arc length -> s
    for (std::size_t i = 1; i < poly.size(); ++i) {
      const Eigen::Vector2d ab = poly[i] - poly[i - 1];
      const double l2 = ab.squaredNorm();
      const double l = std::sqrt(l2);
      if (l2 <= 0) continue;
      const double fu = (q - poly[i - 1]).dot(ab) / l2;
      const double f = std::clamp(fu, 0.0, 1.0);
      // Beyond the segment's ends the point is not on this segment.
      const bool off_end = (i == 1 && fu * l < -0.5) || (i + 1 == poly.size() && (fu - 1.0) * l > 0.5);
      const double d = (poly[i - 1] + f * ab - q).norm();
      if (!off_end && d <= max_lateral_m && (!best || d < best->lateral_m) &&
          (heading == nullptr || heading->dot(ab) >= 0.0))
        best = MapPosition{id, std::clamp((arc + f * l) * scale, 0.0, len), d};
      arc += l;
    }
  }
  return best;
}

double along_road_difference(const AttitudeMap& map, const MapPosition& t, SegmentId est_seg, double est_s) {
  if (est_seg == t.segment) return t.s_m - est_s;
  if (est_seg >= map.segment_count()) return NAN;
  const Segment& ts = map.segment(t.segment);
  const Segment& es = map.segment(est_seg);
  if (es.start == ts.end) return -((ts.length_m - t.s_m) + est_s);  // the estimate is ahead, past the node
  if (ts.start == es.end) return t.s_m + (es.length_m - est_s);     // the estimate is behind
  return (map.xy(t.segment, t.s_m) - map.xy(est_seg, est_s)).norm();
}

AttitudeSample to_sample(const io::AttitudeLogRow& r, bool use_roll, bool use_odometer) {
  AttitudeSample z;
  z.t_s = r.t_s;
  z.pitch_deg = r.pitch_deg;
  z.roll_deg = use_roll ? r.roll_deg : NAN;
  z.speed_mps = use_odometer ? r.speed_mps : NAN;
  return z;
}

Result<RecordedRunResult> run_recorded(const AttitudeMap& map, const io::AttitudeLog& log,
                                       const RecordedRunOptions& o) {
  if (const Status st = o.tracker.IsValid(); !st) return Error{"tracker: " + st.error()};
  if (!(o.rate_hz > 0) || !std::isfinite(o.rate_hz)) return Error{"rate_hz must be finite and > 0"};
  if (log.rows.empty()) return Error{"the log has no samples"};
  if (map.segment_count() == 0) return Error{"the map has no segments"};
  const auto& rows = log.rows;

  // Truth: each row's GNSS position on the map, the heading from its neighbours.
  const MapProjector proj(map);
  std::vector<std::optional<MapPosition>> truth(rows.size());
  std::vector<Eigen::Vector2d> xy(rows.size(), Eigen::Vector2d::Constant(NAN));
  if (log.has_truth) {
    for (std::size_t k = 0; k < rows.size(); ++k) xy[k] = proj.to_xy({rows[k].lat_deg, rows[k].lon_deg});
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const std::size_t a = k == 0 ? 0 : k - 1, b = std::min(rows.size() - 1, k + 1);
      Eigen::Vector2d hd = xy[b] - xy[a];
      const bool moving = hd.allFinite() && hd.norm() > 0.2;
      if (moving) hd.normalize();
      truth[k] = proj.project({rows[k].lat_deg, rows[k].lon_deg}, o.max_lateral_m, moving ? &hd : nullptr);
    }
  }

  // A known start without a given position begins where the truth track
  // first meets the map on a row that is scored (one with attitude: a row
  // that failed the quality column has a position of that quality, an
  // RTK float fix metres off); the rows before are skipped.
  std::size_t first = 0;
  if (!o.start && !o.unknown_start)
    while (first < rows.size() && (!truth[first] || !std::isfinite(rows[first].pitch_deg))) ++first;
  RecordedStart st;
  if (o.start) {
    st = *o.start;
    if (st.segment >= map.segment_count())
      return Error{fmt::format("start segment {} is not in the map ({} segments)", st.segment, map.segment_count())};
  } else if (!o.unknown_start) {
    if (first == rows.size())
      return Error{fmt::format("no known start given and no position of the log with attitude is within {} m of the map",
                               o.max_lateral_m)};
    st.segment = truth[first]->segment;
    double v = rows[first].speed_mps;
    if (!std::isfinite(v) && first + 1 < rows.size() && xy[first + 1].allFinite())
      v = (xy[first + 1] - xy[first]).norm() / (rows[first + 1].t_s - rows[first].t_s);
    st.v_mps = std::isfinite(v) ? v : 0.0;
    // The start time is one declared interval before the first row.
    st.s_m = std::max(0.0, truth[first]->s_m - st.v_mps / o.rate_hz);
  }

  TerrainTracker tracker(map, o.tracker);
  const double t0 = rows[first].t_s - 1.0 / o.rate_hz;
  if (o.unknown_start) tracker.start_unknown(t0, o.seed);
  else tracker.start_known(st.segment, st.s_m, st.sigma_s_m, st.v_mps, st.sigma_v_mps, t0);

  RecordedRunResult r;
  r.samples = rows.size() - first;
  r.skipped_before_map = first;
  std::vector<double> abs_err;
  double nees_sum = 0, sq_sum = 0;
  std::size_t nees_in = 0, tracking = 0, nis_n = 0, nis_in = 0, fits = 0;
  double nis_sum = 0;
  std::size_t updates_before = 0;
  double first_truth_d = NAN, fix_truth_d = NAN, last_truth_d = NAN;
  double path_d = 0.0;  // distance along the truth track
  Eigen::Vector2d last_xy = Eigen::Vector2d::Constant(NAN);
  for (std::size_t k = first; k < rows.size(); ++k) {
    const AttitudeSample z = to_sample(rows[k], o.use_roll, o.use_odometer);
    const SampleVerdict verdict = tracker.step(z);
    const TrackEstimate e = tracker.estimate();
    if (xy[k].allFinite()) {
      if (last_xy.allFinite()) path_d += (xy[k] - last_xy).norm();
      last_xy = xy[k];
    }
    const bool new_update = tracker.counters().updates > updates_before;
    updates_before = tracker.counters().updates;
    if (new_update && std::isfinite(e.nis)) {
      const int dof = std::isfinite(z.roll_deg) && e.nis_dof == 2 ? 2 : 1;
      nis_sum += e.nis / dof;
      nis_n++;
      const double lo = dof == 2 ? kChi2Lo2 : kChi2Lo1, hi = dof == 2 ? kChi2Hi2 : kChi2Hi1;
      nis_in += e.nis >= lo && e.nis <= hi ? 1 : 0;
    }
    const bool fixed = e.segment != kNoSegment && e.status != TrackStatus::kInitializing &&
                       e.status != TrackStatus::kLost;
    if (fixed && !r.converged) {
      r.converged = true;
      r.converged_after_s = rows[k].t_s - rows[first].t_s;
      fix_truth_d = path_d;
    }
    if (std::isnan(first_truth_d) && truth[k]) first_truth_d = path_d;
    fits += e.model_fits ? 1 : 0;
    RecordedSeriesPoint p;
    p.t_s = rows[k].t_s;
    p.verdict = verdict;
    p.status = e.status;
    p.segment_est = e.segment;
    p.s_est_m = e.s_m;
    p.sigma_m = e.sigma_s_m;
    p.v_est_mps = e.v_mps;
    p.v_true_mps = rows[k].speed_mps;
    p.nis = e.nis;
    p.nis_average = e.nis_average;
    p.r_scale = e.r_scale;
    p.offset_deg = e.bias_deg;
    p.odometer_scale = e.odometer_scale;
    p.hypotheses = e.hypotheses;
    if (truth[k]) {
      p.segment_true = truth[k]->segment;
      p.s_true_m = truth[k]->s_m;
    }
    // Odometer-only rows (no attitude: their quality column failed) are not scored.
    if (truth[k] && r.converged && e.segment != kNoSegment && std::isfinite(z.pitch_deg)) {
      const double err = along_road_difference(map, *truth[k], e.segment, e.s_m);
      if (std::isfinite(err)) {
        p.error_m = err;
        abs_err.push_back(std::abs(err));
        sq_sum += err * err;
        const double nees = err * err / std::max(e.sigma_s_m * e.sigma_s_m, 1e-6);
        nees_sum += nees;
        nees_in += nees >= kChi2Lo1 && nees <= kChi2Hi1 ? 1 : 0;
        tracking += e.status == TrackStatus::kTracking ? 1 : 0;
        r.final_abs_error_m = std::abs(err);
        last_truth_d = path_d;
      }
    }
    if (o.keep_series) r.series.push_back(p);
  }
  r.counters = tracker.counters();
  r.scored = abs_err.size();
  r.model_fit_fraction = r.samples > 0 ? static_cast<double>(fits) / static_cast<double>(r.samples) : 1.0;
  if (r.converged && std::isfinite(first_truth_d)) r.converged_after_m = std::max(0.0, fix_truth_d - first_truth_d);
  if (o.unknown_start == false) r.converged_after_m = r.converged_after_s = 0.0;
  if (r.scored > 0) {
    const double n = static_cast<double>(r.scored);
    r.distance_m = std::isfinite(last_truth_d) && std::isfinite(first_truth_d) ? last_truth_d - first_truth_d : 0.0;
    r.median_abs_error_m = quantile(abs_err, 0.5);
    r.p95_abs_error_m = quantile(abs_err, 0.95);
    r.max_abs_error_m = *std::max_element(abs_err.begin(), abs_err.end());
    double sum = 0;
    for (double a : abs_err) sum += a;
    r.mean_abs_error_m = sum / n;
    r.rms_error_m = std::sqrt(sq_sum / n);
    r.nees_mean = nees_sum / n;
    r.nees_in_band = static_cast<double>(nees_in) / n;
    r.tracking_fraction = static_cast<double>(tracking) / n;
  }
  if (nis_n > 0) {
    r.nis_mean = nis_sum / static_cast<double>(nis_n);
    r.nis_in_band = static_cast<double>(nis_in) / static_cast<double>(nis_n);
  }
  r.lost = log.has_truth && (!r.converged || !(r.final_abs_error_m <= o.lost_error_m));
  return r;
}

}  // namespace terraloc
