// Survey import: CSV parsing, stationary/gap handling, smoothing, resampling.
#include "map/survey_import.hpp"

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <limits>
#include <numbers>
#include <sstream>

#include "io/quality_guard.hpp"
#include "io/text_file.hpp"
#include "map/map_builder.hpp"

namespace terraloc {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Fix {
  std::size_t row;
  double t, lat, lon, elev, pitch, roll;
};

/// The fields of a line, each without surrounding blanks and quotes.
bool split(io::LineReader& lr, std::string_view line, std::vector<std::string_view>* out) {
  if (!lr.split(line, out)) return false;
  for (auto& f : *out) {
    const auto a = f.find_first_not_of(" \t\"\r");
    const auto b = f.find_last_not_of(" \t\"\r");
    f = a == std::string_view::npos ? std::string_view() : f.substr(a, b - a + 1);
  }
  return true;
}

Result<std::vector<Fix>> read_csv(const std::string& path, const SurveyColumns& cols, bool* has_pitch,
                                  bool* has_roll, std::size_t* dropped_quality, bool keep_position,
                                  double quality_guard_s, std::size_t* guarded) {
  auto file = io::open_regular_file(path, kMaxSurveyBytes);
  if (!file) return Error{file.error()};
  io::LineReader lr(*file, io::TextLimits{.max_total_bytes = kMaxSurveyBytes});
  std::string_view line;
  std::vector<std::string_view> f;
  std::vector<std::string> header;
  while (lr.next(&line))
    if (!line.empty() && line[0] != '#') {
      if (!split(lr, line, &f)) return Error{fmt::format("{}: {}", path, lr.error())};
      header.assign(f.begin(), f.end());
      break;
    }
  if (lr.failed()) return Error{fmt::format("{}: {}", path, lr.error())};
  if (header.empty()) return Error{fmt::format("{}: no header line", path)};
  auto find = [&](const std::string& name) -> int {
    const auto it = std::find(header.begin(), header.end(), name);
    return it == header.end() ? -1 : static_cast<int>(it - header.begin());
  };
  std::string names;
  for (const auto& h : header) names += (names.empty() ? "" : ",") + h;
  names = io::shorten(names);
  int idx[6];
  const std::string* req[4] = {&cols.time, &cols.lat, &cols.lon, &cols.elev};
  for (int i = 0; i < 4; ++i) {
    idx[i] = find(*req[i]);
    if (idx[i] < 0) return Error{fmt::format("{}: header has no column '{}' (columns: {})", path, *req[i], names)};
  }
  const std::string pitch_name = cols.pitch.empty() ? "pitch_deg" : cols.pitch;
  const std::string roll_name = cols.roll.empty() ? "roll_deg" : cols.roll;
  idx[4] = find(pitch_name);
  idx[5] = find(roll_name);
  if (!cols.pitch.empty() && idx[4] < 0)
    return Error{fmt::format("{}: header has no column '{}' (columns: {})", path, cols.pitch, names)};
  if (!cols.roll.empty() && idx[5] < 0)
    return Error{fmt::format("{}: header has no column '{}' (columns: {})", path, cols.roll, names)};
  const int iq = cols.quality.empty() ? -1 : find(cols.quality);
  if (!cols.quality.empty() && iq < 0)
    return Error{fmt::format("{}: header has no quality column '{}' (columns: {})", path, cols.quality, names)};
  *has_pitch = idx[4] >= 0;
  *has_roll = idx[5] >= 0;
  const std::string col_names[6] = {cols.time, cols.lat, cols.lon, cols.elev, pitch_name, roll_name};

  std::vector<Fix> fixes;
  std::vector<double> failed_t;  // times of the rows failing the quality column
  std::size_t row = 0;
  while (lr.next(&line)) {
    if (line.empty() || line[0] == '#') continue;
    ++row;
    if (!split(lr, line, &f)) return Error{fmt::format("{}: row {}: {}", path, row, lr.error())};
    if (f.size() != header.size())
      return Error{fmt::format("{}: row {}: {} fields, header has {}", path, row, f.size(), header.size())};
    bool quality_ok = true;
    if (iq >= 0 && f[static_cast<std::size_t>(iq)] != "1") {
      char* qend = nullptr;
      const std::string qs(f[static_cast<std::size_t>(iq)]);
      const double q = std::strtod(qs.c_str(), &qend);
      if (qs.empty() || *qend != '\0' || q != 1.0) {
        ++*dropped_quality;
        if (!keep_position) {  // dropped unparsed: only its time is read, for the guard band
          const std::string ts(f[static_cast<std::size_t>(idx[0])]);
          char* tend = nullptr;
          const double t = std::strtod(ts.c_str(), &tend);
          if (!ts.empty() && *tend == '\0' && std::isfinite(t) && (failed_t.empty() || t >= failed_t.back()))
            failed_t.push_back(t);
          continue;
        }
        quality_ok = false;
      }
    }
    double v[6] = {kNaN, kNaN, kNaN, kNaN, kNaN, kNaN};
    for (int c = 0; c < 6; ++c) {
      if (idx[c] < 0) continue;
      const std::string s(f[static_cast<std::size_t>(idx[c])]);
      if (s.empty() && c >= 4) continue;  // attitude may be missing on some rows
      char* end = nullptr;
      v[c] = std::strtod(s.c_str(), &end);
      if (s.empty() || end == nullptr || *end != '\0' || !std::isfinite(v[c]))
        return Error{fmt::format("{}: row {}, column '{}': {} is not a finite number", path, row, col_names[c],
                                 io::quote_value(s))};
    }
    if (std::fabs(v[0]) > io::kMaxAbsTimeS)
      return Error{fmt::format("{}: row {}, column '{}': time {} s is beyond ±1e10 s", path, row, cols.time, v[0])};
    if (!(v[3] >= kMinElevationM && v[3] <= kMaxElevationM))
      return Error{fmt::format("{}: row {}, column '{}': elevation {} m is outside [{}, {}] m", path, row, cols.elev,
                               v[3], kMinElevationM, kMaxElevationM)};
    for (int c = 4; c < 6; ++c)
      if (std::isfinite(v[c]) && !(std::fabs(v[c]) < 90.0))
        return Error{fmt::format("{}: row {}, column '{}': {}° is not an attitude (|angle| < 90°)", path, row,
                                 col_names[c], v[c])};
    if (std::fabs(v[1]) > 90.0 || std::fabs(v[2]) > 180.0)
      return Error{fmt::format("{}: row {}, column '{}': latitude/longitude out of range", path, row,
                               std::fabs(v[1]) > 90.0 ? cols.lat : cols.lon)};
    if (!fixes.empty() && v[0] < fixes.back().t)
      return Error{fmt::format("{}: row {}, column '{}': time goes backwards ({} after {})", path, row, cols.time,
                               v[0], fixes.back().t)};
    if (!quality_ok) {  // its position counts, its attitude does not
      v[4] = v[5] = kNaN;
      failed_t.push_back(v[0]);
    }
    fixes.push_back({row, v[0], v[1], v[2], v[3], v[4], v[5]});
  }
  if (lr.failed()) return Error{fmt::format("{}: {}", path, lr.error())};
  // The guard band (io/quality_guard.hpp): a passing row next to a failing
  // one keeps its position, not its attitude.
  for (Fix& x : fixes)
    if (std::isfinite(x.pitch) || std::isfinite(x.roll))
      if (io::near_quality_failure(failed_t, x.t, quality_guard_s)) {
        x.pitch = x.roll = kNaN;
        ++*guarded;
      }
  if (fixes.size() < 2)
    return Error{*dropped_quality > 0 ? fmt::format("{}: fewer than 2 data rows pass the quality column '{}' ({} failed)",
                                                    path, cols.quality, *dropped_quality)
                                      : fmt::format("{}: fewer than 2 data rows", path)};
  return fixes;
}

/// Linear interpolation of y(x) at xq (x increasing); NaN-aware: NaN if a bracket is NaN.
double interp(const std::vector<double>& x, const std::vector<double>& y, double xq) {
  const auto it = std::upper_bound(x.begin(), x.end(), xq);
  std::size_t i = std::clamp<std::size_t>(static_cast<std::size_t>(it - x.begin()), 1, x.size() - 1) - 1;
  const double d = x[i + 1] - x[i];
  const double f = d > 0 ? std::clamp((xq - x[i]) / d, 0.0, 1.0) : 0.0;
  return y[i] + f * (y[i + 1] - y[i]);
}

/// Gaussian smoothing (σ in samples) with the kernel renormalised at the ends.
std::vector<double> gaussian_smooth(const std::vector<double>& z, double sigma) {
  if (sigma <= 0) return z;
  const int r = static_cast<int>(std::ceil(3.0 * sigma));
  std::vector<double> w(static_cast<std::size_t>(r) + 1);
  for (int i = 0; i <= r; ++i) w[static_cast<std::size_t>(i)] = std::exp(-0.5 * i * i / (sigma * sigma));
  std::vector<double> out(z.size());
  const auto n = static_cast<int>(z.size());
  for (int k = 0; k < n; ++k) {
    double s = 0, ws = 0;
    for (int j = std::max(0, k - r); j <= std::min(n - 1, k + r); ++j) {
      const double wj = w[static_cast<std::size_t>(std::abs(j - k))];
      s += wj * z[static_cast<std::size_t>(j)];
      ws += wj;
    }
    out[static_cast<std::size_t>(k)] = s / ws;
  }
  return out;
}

/// Position at arc length u along a polyline (clamped).
Eigen::Vector2d along(const std::vector<Eigen::Vector2d>& poly, const std::vector<double>& cum, double u) {
  const auto it = std::upper_bound(cum.begin(), cum.end(), u);
  const std::size_t i = std::clamp<std::size_t>(static_cast<std::size_t>(it - cum.begin()), 1, cum.size() - 1) - 1;
  const double d = cum[i + 1] - cum[i];
  const double f = d > 0 ? std::clamp((u - cum[i]) / d, 0.0, 1.0) : 0.0;
  return poly[i] + f * (poly[i + 1] - poly[i]);
}

std::vector<double> cumulative(const std::vector<Eigen::Vector2d>& poly) {
  std::vector<double> c(poly.size(), 0.0);
  for (std::size_t i = 1; i < poly.size(); ++i) c[i] = c[i - 1] + (poly[i] - poly[i - 1]).norm();
  return c;
}

/// Variance of x after removing its mean; NaN entries skipped.
double variance(const std::vector<double>& x) {
  double s = 0, s2 = 0;
  std::size_t n = 0;
  for (double v : x)
    if (std::isfinite(v)) s += v, s2 += v * v, ++n;
  return n > 1 ? std::max(0.0, s2 / static_cast<double>(n) - (s / static_cast<double>(n)) * (s / static_cast<double>(n)))
               : NAN;
}

/// Passes of one road onto the first pass's geometry: each pass's measured
/// pitch at the first pass's grid (its samples projected onto that
/// centreline), their mean and per-sample variance, and the mismatch model
/// from the pairwise differences: total variance split into a long-wave part
/// (what a 200 m box mean keeps) and the rest with the 1/e length of its
/// autocorrelation; a new drive against the mean of N passes sees a pass's
/// variance times 1 + 1/N.
Result<SegmentSpec> merge_passes(const std::vector<SegmentSpec>& specs,
                                 const std::vector<std::vector<double>>& measured, const SurveyOptions& opt,
                                 PassStats* stats) {
  const SegmentSpec& ref = specs[0];
  const std::size_t n = ref.pitch_deg.size();
  const double h = ref.length_m / static_cast<double>(n - 1);
  const std::vector<double> ref_cum = cumulative(ref.polyline);
  const double ref_scale = ref.length_m / ref_cum.back();
  std::vector<std::vector<double>> on_ref;  // per pass: pitch at the reference grid
  on_ref.push_back(measured[0]);
  for (std::size_t p = 1; p < specs.size(); ++p) {
    const SegmentSpec& sp = specs[p];
    const std::vector<double> cum = cumulative(sp.polyline);
    const std::size_t m = sp.pitch_deg.size();
    const double hp = sp.length_m / static_cast<double>(m - 1);
    std::vector<double> s_on, v_on;
    std::size_t seg = 0;  // the reference piece last matched (both passes run the same way)
    for (std::size_t k = 0; k < m; ++k) {
      if (!std::isfinite(measured[p][k])) continue;
      const Eigen::Vector2d q = along(sp.polyline, cum, static_cast<double>(k) * hp * cum.back() / sp.length_m);
      double best = INFINITY, best_s = 0;
      std::size_t best_i = seg;
      // The nearest point of reference pieces [lo, hi).
      auto scan = [&](std::size_t lo, std::size_t hi) {
        for (std::size_t i = lo; i + 1 < ref.polyline.size() && i < hi; ++i) {
          const Eigen::Vector2d ab = ref.polyline[i + 1] - ref.polyline[i];
          const double l2 = ab.squaredNorm();
          if (l2 <= 0) continue;
          const double f = std::clamp((q - ref.polyline[i]).dot(ab) / l2, 0.0, 1.0);
          const double d = (ref.polyline[i] + f * ab - q).norm();
          if (d < best) best = d, best_s = (ref_cum[i] + f * std::sqrt(l2)) * ref_scale, best_i = i;
        }
      };
      scan(seg > 50 ? seg - 50 : 0, seg + 400);
      // Not near where the last sample was: the first sample searches the whole reference.
      if (best > opt.merge_max_lateral_m && s_on.empty()) scan(0, ref.polyline.size());
      if (best > opt.merge_max_lateral_m) continue;
      seg = best_i;
      if (!s_on.empty() && best_s <= s_on.back()) continue;  // keep s increasing
      s_on.push_back(best_s);
      v_on.push_back(measured[p][k]);
    }
    std::vector<double> g(n, kNaN);
    if (s_on.size() >= 2)
      for (std::size_t k = 0; k < n; ++k) {
        const double sk = static_cast<double>(k) * h;
        if (sk < s_on.front() || sk > s_on.back()) continue;
        const auto it = std::lower_bound(s_on.begin(), s_on.end(), sk);
        const std::size_t j = std::clamp<std::size_t>(static_cast<std::size_t>(it - s_on.begin()), 1, s_on.size() - 1);
        if (s_on[j] - s_on[j - 1] > opt.merge_max_hole_m) continue;
        g[k] = interp(s_on, v_on, sk);
      }
    on_ref.push_back(std::move(g));
  }
  // Mean and per-sample variance over the passes that cover each sample.
  SegmentSpec out = ref;
  out.pitch_var_deg2.assign(n, 0.0f);
  std::vector<double> var(n, kNaN);
  std::size_t covered2 = 0;
  for (std::size_t k = 0; k < n; ++k) {
    double sum = 0, sum2 = 0;
    std::size_t c = 0;
    for (const auto& g : on_ref)
      if (std::isfinite(g[k])) sum += g[k], sum2 += g[k] * g[k], ++c;
    if (c > 0) out.pitch_deg[k] = static_cast<float>(sum / static_cast<double>(c));
    if (c >= 2) {
      var[k] = std::max(0.0, (sum2 - sum * sum / static_cast<double>(c)) / static_cast<double>(c - 1));
      ++covered2;
    }
  }
  std::vector<double> known;
  for (double v : var)
    if (std::isfinite(v)) known.push_back(v);
  if (known.empty()) return Error{"the passes do not overlap: no sample is covered by two of them"};
  std::nth_element(known.begin(), known.begin() + static_cast<std::ptrdiff_t>(known.size() / 2), known.end());
  const double median_var = known[known.size() / 2];
  for (std::size_t k = 0; k < n; ++k)
    out.pitch_var_deg2[k] = static_cast<float>(std::min(std::isfinite(var[k]) ? var[k] : median_var, 100.0));
  // The mismatch model from the pairwise differences, on a 2.5 m grid.
  const std::size_t stride = std::max<std::size_t>(1, static_cast<std::size_t>(std::round(2.5 / h)));
  const double step = static_cast<double>(stride) * h;
  double v_total = 0, v_long = 0, len_sum = 0;
  std::size_t pairs = 0;
  for (std::size_t i = 0; i < on_ref.size(); ++i)
    for (std::size_t j = i + 1; j < on_ref.size(); ++j) {
      std::vector<double> d;
      for (std::size_t k = 0; k < n; k += stride) d.push_back(on_ref[i][k] - on_ref[j][k]);
      const double vt = variance(d);
      if (!std::isfinite(vt)) continue;
      // Long-wave part: a 200 m box mean over the finite entries.
      const auto half = static_cast<std::ptrdiff_t>(100.0 / step);
      std::vector<double> lw(d.size(), kNaN), sw(d.size(), kNaN);
      for (std::ptrdiff_t k = 0; k < static_cast<std::ptrdiff_t>(d.size()); ++k) {
        if (!std::isfinite(d[static_cast<std::size_t>(k)])) continue;
        double s2 = 0;
        std::size_t c = 0;
        for (std::ptrdiff_t q = std::max<std::ptrdiff_t>(0, k - half);
             q <= std::min<std::ptrdiff_t>(static_cast<std::ptrdiff_t>(d.size()) - 1, k + half); ++q)
          if (std::isfinite(d[static_cast<std::size_t>(q)])) s2 += d[static_cast<std::size_t>(q)], ++c;
        lw[static_cast<std::size_t>(k)] = s2 / static_cast<double>(c);
        sw[static_cast<std::size_t>(k)] = d[static_cast<std::size_t>(k)] - lw[static_cast<std::size_t>(k)];
      }
      const double vl = variance(lw), vs = variance(sw);
      // 1/e length of the short part's autocorrelation.
      double len = 50.0;
      if (vs > 0) {
        for (std::size_t lag = 1; lag * step < 300.0; ++lag) {
          double acc = 0;
          std::size_t c = 0;
          for (std::size_t k = 0; k + lag < sw.size(); ++k)
            if (std::isfinite(sw[k]) && std::isfinite(sw[k + lag])) acc += sw[k] * sw[k + lag], ++c;
          if (c == 0) break;
          if (acc / static_cast<double>(c) < vs / std::exp(1.0)) {
            len = static_cast<double>(lag) * step;
            break;
          }
        }
      }
      v_total += vt;
      v_long += std::min(vl, vt);
      len_sum += len;
      ++pairs;
    }
  if (pairs == 0) return Error{"the passes do not overlap: no pair of passes shares a sample"};
  const double passes = static_cast<double>(on_ref.size());
  const double pass_var = v_total / static_cast<double>(pairs) / 2.0;  // a difference holds two passes' variance
  const double long_var = v_long / static_cast<double>(pairs) / 2.0;
  const double seen = 1.0 + 1.0 / passes;                             // a new drive against the mean of N passes
  stats->passes = on_ref.size();
  stats->pairs = pairs;
  stats->pass_to_pass_rms_deg = std::sqrt(v_total / static_cast<double>(pairs));
  stats->coverage = static_cast<double>(covered2) / static_cast<double>(n);
  stats->model = MismatchModel{true,
                               std::sqrt(long_var * seen),
                               opt.single_pass_mismatch.offset_length_m,
                               std::sqrt(std::max(pass_var - long_var, 0.0) * seen),
                               std::max(len_sum / static_cast<double>(pairs), 2.0 * h),
                               static_cast<std::uint32_t>(on_ref.size())};
  out.name = ref.name + " (" + std::to_string(on_ref.size()) + " passes)";
  return out;
}

}  // namespace

Status SurveyOptions::IsValid() const {
  auto bad = [&](const char* m) {
    return Error{m};
  };
  if (!(spacing_m >= 0.05 && spacing_m <= 50)) return bad("spacing must be in [0.05, 50] m");
  if (!(min_step_m >= 0 && gap_time_s > 0 && gap_distance_m > 0 && max_gap_m >= 0)) return bad("gap/step thresholds must be ≥ 0");
  if (!(quality_guard_s >= 0 && quality_guard_s <= 60)) return bad("quality_guard_s must be within [0, 60] s");
  if (!(elevation_sigma_m >= 0 && elevation_sigma_m < 1000)) return bad("elevation sigma must be in [0, 1000) m");
  if (!(std::isfinite(min_step_m) && std::isfinite(gap_time_s) && std::isfinite(gap_distance_m) &&
        std::isfinite(max_gap_m)))
    return bad("gap/step thresholds must be finite");
  if (!(max_speed_mps > 0 && max_speed_mps <= 1000)) return bad("max speed must be in (0, 1000] m/s");
  if (!(position_jitter_m >= 0 && position_jitter_m <= 1000)) return bad("position jitter must be in [0, 1000] m");
  if (!(max_length_m > 0 && max_length_m <= 1e7)) return bad("max length must be in (0, 1e7] m");
  if (!(merge_max_lateral_m > 0 && merge_max_lateral_m <= 1000 && merge_max_hole_m > 0 && merge_max_hole_m <= 1e4))
    return bad("merge thresholds must be finite and > 0");
  if (columns.time.empty() || columns.lat.empty() || columns.lon.empty() || columns.elev.empty())
    return bad("time/lat/lon/elev column names must not be empty");
  return Status::Ok();
}

Result<SurveyImport> import_surveys(const std::vector<std::string>& paths, const SurveyOptions& opt) {
  if (const Status st = opt.IsValid(); !st) return Error{"survey options: " + st.error()};
  if (paths.empty()) return Error{"no survey files given"};
  SurveyImport out;
  GeographicLib::LocalCartesian lc;
  MapBuilder b;
  std::vector<SegmentSpec> specs;
  std::vector<std::vector<double>> measured_pitch;  // per file: pitch on its grid, NaN where it has none
  for (std::size_t fi = 0; fi < paths.size(); ++fi) {
    const std::string& path = paths[fi];
    bool has_pitch = false, has_roll = false;
    std::size_t dropped_quality = 0;
    std::size_t guarded = 0;
    auto fr = read_csv(path, opt.columns, &has_pitch, &has_roll, &dropped_quality, opt.quality_keeps_position,
                       opt.columns.quality.empty() ? 0.0 : opt.quality_guard_s, &guarded);
    if (!fr) return Error{fr.error()};
    const std::vector<Fix>& fixes = *fr;
    if (fi == 0) {
      lc.Reset(fixes[0].lat, fixes[0].lon, fixes[0].elev);
      b = MapBuilder(GeoOrigin{fixes[0].lat, fixes[0].lon, fixes[0].elev}, opt.spacing_m);
    }
    SurveyReport rep;
    rep.source = path;
    rep.rows = fixes.size() + (opt.quality_keeps_position ? 0 : dropped_quality);
    rep.dropped_quality = dropped_quality;
    rep.quality_guarded = guarded;
    // Keep a fix only once the vehicle has moved min_step_m from the last kept one.
    std::vector<Eigen::Vector2d> xy;
    std::vector<double> s, elev, pitch, roll;
    const Fix* last = nullptr;
    for (const Fix& f : fixes) {
      double x = 0, y = 0, z = 0;
      lc.Forward(f.lat, f.lon, f.elev, x, y, z);
      const Eigen::Vector2d p(x, y);
      if (last != nullptr) {
        const double d = (p - xy.back()).norm();
        if (d < opt.min_step_m || f.t == last->t) {
          ++rep.dropped;
          continue;
        }
        const double dt = f.t - last->t;
        // A road vehicle cannot cover more than max_speed·Δt plus the fixes'
        // own position error: a longer jump is a wrong fix, not a GPS gap.
        const double reach = opt.max_speed_mps * dt + opt.position_jitter_m;
        if (d > reach)
          return Error{fmt::format("{}: row {}: position jumps {:.1f} m in {:.3g} s ({:.0f} m/s; a road vehicle "
                                   "reaches at most {:.1f} m: {:.0f} m/s plus {:.0f} m of GPS error)",
                                   path, f.row, d, dt, d / dt, reach, opt.max_speed_mps, opt.position_jitter_m)};
        if (d > opt.gap_distance_m || (dt > opt.gap_time_s && d > 2.0 * opt.min_step_m)) {
          if (d > opt.max_gap_m)
            return Error{fmt::format("{}: row {}: GPS gap of {:.1f} m over {:.1f} s exceeds the {:.0f} m bridging limit",
                                     path, f.row, d, dt, opt.max_gap_m)};
          rep.gaps.push_back({f.row, f.t, dt, d});
          rep.gap_length_m += d;
        }
        s.push_back(s.back() + d);
      } else {
        s.push_back(0.0);
      }
      xy.push_back(p);
      elev.push_back(f.elev);
      pitch.push_back(f.pitch);
      roll.push_back(f.roll);
      last = &f;
    }
    rep.kept = xy.size();
    if (xy.size() < 2 || s.back() < 2.0 * opt.spacing_m)
      return Error{fmt::format("{}: the vehicle never moves ({} fixes kept, {:.2f} m)", path, xy.size(), s.back())};
    const double L = s.back();
    rep.length_m = L;
    if (L > opt.max_length_m)
      return Error{fmt::format("{}: the drive is {:.1f} km long, beyond the {:g} km limit of one survey (split it)",
                               path, L / 1000.0, opt.max_length_m / 1000.0)};
    if (L / opt.spacing_m > static_cast<double>(kMaxSurveySamples))
      return Error{fmt::format("{}: {:.1f} km at {} m spacing is {:.0f} samples, beyond the {} sample limit of one "
                               "segment (a larger --spacing or a shorter drive)",
                               path, L / 1000.0, opt.spacing_m, L / opt.spacing_m, kMaxSurveySamples)};
    const std::size_t n = static_cast<std::size_t>(std::round(L / opt.spacing_m)) + 1;
    const double h = L / static_cast<double>(n - 1);
    std::vector<double> zg(n);
    for (std::size_t k = 0; k < n; ++k) zg[k] = interp(s, elev, static_cast<double>(k) * h);
    const std::vector<double> zs = gaussian_smooth(zg, opt.elevation_sigma_m / h);
    double res2 = 0;
    std::vector<double> sg(n);
    for (std::size_t k = 0; k < n; ++k) sg[k] = static_cast<double>(k) * h;
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double r = elev[i] - interp(sg, zs, s[i]);
      res2 += r * r;
    }
    rep.elevation_residual_std_m = std::sqrt(res2 / static_cast<double>(s.size()));

    SegmentSpec spec;
    // Merged passes share the first pass's nodes.
    const bool own_nodes = !opt.merge_passes || fi == 0;
    spec.start = own_nodes ? b.add_node(xy.front()) : 0;
    spec.end = own_nodes ? b.add_node(xy.back()) : 1;
    spec.polyline = xy;
    spec.length_m = L;
    spec.name = std::filesystem::path(path).stem().string();
    spec.pitch_deg.resize(n);
    // Attitude is interpolated between the fixes that have it (rows failing
    // the quality column, or with an empty field, have none).
    std::vector<double> s_pitch, v_pitch, s_roll, v_roll;
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (std::isfinite(pitch[i])) s_pitch.push_back(s[i]), v_pitch.push_back(pitch[i]);
      if (std::isfinite(roll[i])) s_roll.push_back(s[i]), v_roll.push_back(roll[i]);
    }
    if (has_pitch && s_pitch.size() < 2)
      return Error{fmt::format("{}: fewer than 2 rows with a pitch{}", path,
                               opt.columns.quality.empty() ? "" : " that pass the quality column")};
    std::size_t measured = 0;
    std::vector<double> raw(n, kNaN);
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t k0 = k == 0 ? 0 : k - 1, k1 = std::min(n - 1, k + 1);
      const double derived = std::atan((zs[k1] - zs[k0]) / (static_cast<double>(k1 - k0) * h)) * 180.0 / std::numbers::pi;
      const double m = has_pitch ? interp(s_pitch, v_pitch, sg[k]) : kNaN;
      measured += std::isfinite(m) ? 1 : 0;
      spec.pitch_deg[k] = static_cast<float>(std::isfinite(m) ? m : derived);
      if (std::isfinite(m)) {
        const auto it = std::lower_bound(s_pitch.begin(), s_pitch.end(), sg[k]);
        double near = INFINITY;
        if (it != s_pitch.end()) near = *it - sg[k];
        if (it != s_pitch.begin()) near = std::min(near, sg[k] - *(it - 1));
        if (near <= opt.merge_max_hole_m) raw[k] = m;
      }
    }
    measured_pitch.push_back(std::move(raw));
    rep.pitch_measured = has_pitch && measured == n;
    if (has_roll) {
      spec.roll_deg.resize(n);
      for (std::size_t k = 0; k < n; ++k) {
        const double r = s_roll.size() >= 2 ? interp(s_roll, v_roll, sg[k]) : kNaN;
        spec.roll_deg[k] = static_cast<float>(std::isfinite(r) ? r : 0.0);
      }
      rep.roll_measured = true;
    }
    out.reports.push_back(std::move(rep));
    specs.push_back(std::move(spec));
  }
  if (opt.merge_passes && specs.size() >= 2) {
    auto merged = merge_passes(specs, measured_pitch, opt, &out.passes);
    if (!merged) return Error{merged.error()};
    specs = {std::move(merged).value()};
    b.set_mismatch(out.passes.model);
  } else {
    b.set_mismatch(opt.single_pass_mismatch);
  }
  for (std::size_t i = 0; i < specs.size(); ++i) {
    auto added = b.add_segment(specs[i]);
    if (!added) return Error{fmt::format("{}: {}", paths[i], added.error())};
  }
  auto m = b.build();
  if (!m) return Error{m.error()};
  out.map = std::move(m).value();
  return out;
}

}  // namespace terraloc
