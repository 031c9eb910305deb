// CSV parsing of attitude logs with line-specific error messages.
#include "io/attitude_log.hpp"

#include <charconv>
#include <cmath>
#include <fmt/format.h>
#include <string>
#include <tuple>
#include <string_view>

#include "io/text_file.hpp"

namespace terraloc::io {
namespace {

/// An empty field is NaN; otherwise the whole field must be a number.
bool to_double(std::string_view s, double* v) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  if (s.empty()) {
    *v = NAN;
    return true;
  }
  if (s.front() == '+') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

}  // namespace

Result<AttitudeLog> read_attitude_log(const std::string& path, const AttitudeLogOptions& opt) {
  auto in = open_regular_file(path, kMaxAttitudeLogBytes);
  if (!in) return Error{in.error()};
  auto r = parse_attitude_log(*in, opt);
  if (!r) return Error{path + ": " + r.error()};
  return r;
}

Result<std::vector<AttitudeLogRow>> parse_attitude_log(std::istream& in) {
  auto log = parse_attitude_log(in, AttitudeLogOptions{});
  if (!log) return Error{log.error()};
  return std::move(log->rows);
}

Result<AttitudeLog> parse_attitude_log(std::istream& in, const AttitudeLogOptions& opt) {
  LineReader lr(in, TextLimits{.max_total_bytes = kMaxAttitudeLogBytes});
  std::string_view first;
  if (!lr.next(&first)) return Error{lr.failed() ? lr.error() : std::string("empty file")};
  const std::string line(first);  // the header, kept: later lines reuse the reader's buffer
  std::vector<std::string_view> cols;
  if (!lr.split(line, &cols)) return Error{lr.error()};
  const std::string have = shorten(line);
  auto col = [&](std::string_view name) -> int {
    for (std::size_t i = 0; i < cols.size(); ++i)
      if (cols[i] == name) return static_cast<int>(i);
    return -1;
  };
  const int it = col("t_s"), ip = col("pitch_deg"), ir = col("roll_deg"), iy = col("yaw_deg"),
            iv = col("speed_mps");
  const int ilat = col("lat_deg"), ilon = col("lon_deg");
  const int iq = opt.quality_column.empty() ? -1 : col(opt.quality_column);
  if (it < 0 || ip < 0) return Error{"need columns t_s and pitch_deg (have: " + have + ")"};
  if (!opt.quality_column.empty() && iq < 0)
    return Error{"no quality column '" + opt.quality_column + "' (have: " + have + ")"};
  if ((ilat < 0) != (ilon < 0)) return Error{"a truth track needs both lat_deg and lon_deg (have: " + have + ")"};
  if (!(opt.quality_guard_s >= 0 && opt.quality_guard_s <= 60))
    return Error{fmt::format("the quality guard band must be within [0, 60] s, not {}", opt.quality_guard_s)};
  AttitudeLog log;
  log.has_roll = ir >= 0;
  log.has_speed = iv >= 0;
  log.has_truth = ilat >= 0;
  std::vector<AttitudeLogRow>& out = log.rows;
  // Every row first (the guard band looks both ways in time), then the
  // filter compacts `out` in place.
  std::vector<unsigned char> passed;
  std::vector<double> failed_t;
  std::vector<double> v;
  std::vector<std::string_view> f;
  std::string_view text;
  while (lr.next(&text)) {
    const std::size_t row = lr.line_number();
    if (text.empty()) continue;
    if (!lr.split(text, &f)) return Error{lr.error()};
    if (f.size() != cols.size())
      return Error{fmt::format("line {}: {} fields, header has {}", row, f.size(), cols.size())};
    v.resize(f.size());
    for (std::size_t c = 0; c < f.size(); ++c)
      if (!to_double(f[c], &v[c])) return Error{fmt::format("line {}: {} is not a number", row, quote_value(f[c]))};
    auto at = [&](int c) { return c >= 0 ? v[static_cast<std::size_t>(c)] : NAN; };
    const AttitudeLogRow r{at(it), at(ip), at(ir), at(iy), at(iv), at(ilat), at(ilon)};
    if (!std::isfinite(r.t_s) || std::fabs(r.t_s) > kMaxAbsTimeS)
      return Error{fmt::format("line {}: t_s must be a finite number within ±1e10 s", row)};
    // Absent (empty or NaN) is allowed; ±inf or beyond the physical bound is not.
    for (auto [c, bound, unit] : {std::tuple{ip, kMaxAbsAngleDeg, "°"}, std::tuple{ir, kMaxAbsAngleDeg, "°"},
                                  std::tuple{iy, kMaxAbsYawDeg, "°"}, std::tuple{iv, kMaxAbsSpeedMps, " m/s"}}) {
      const double x = at(c);
      if (c >= 0 && !std::isnan(x) && !(std::fabs(x) <= bound))
        return Error{fmt::format("line {}, column {}: {} is beyond ±{}{}", row, cols[static_cast<std::size_t>(c)],
                                 x, bound, unit)};
    }
    if (log.has_truth && std::isfinite(r.lat_deg) && !(std::fabs(r.lat_deg) <= 90 && std::fabs(r.lon_deg) <= 180))
      return Error{fmt::format("line {}: lat_deg/lon_deg out of range ({}, {})", row, r.lat_deg, r.lon_deg)};
    if (!out.empty() && !(r.t_s > out.back().t_s))
      return Error{fmt::format("line {}: t_s {} is not after the previous row's {}", row, r.t_s, out.back().t_s)};
    log.rows_read++;
    const bool failed = iq >= 0 && at(iq) != 1.0;
    if (failed) failed_t.push_back(r.t_s);
    out.push_back(r);
    passed.push_back(failed ? 0 : 1);
  }
  if (lr.failed()) return Error{lr.error()};
  std::size_t kept = 0;
  for (std::size_t k = 0; k < out.size(); ++k) {
    AttitudeLogRow r = out[k];
    bool failed = passed[k] == 0;
    if (!failed && near_quality_failure(failed_t, r.t_s, opt.quality_guard_s)) {
      failed = true;
      log.guarded++;
    }
    if (failed) {
      if (!(opt.keep_failed_speed && std::isfinite(r.speed_mps))) {
        log.dropped_quality++;
        continue;
      }
      r.pitch_deg = r.roll_deg = r.yaw_deg = NAN;
      log.odometer_only++;
    }
    out[kept++] = r;
  }
  out.resize(kept);
  if (out.size() == log.odometer_only)
    return Error{log.rows_read == 0 ? std::string("no samples")
                                    : fmt::format("no samples: all {} rows fail the quality column '{}'",
                                                  log.rows_read, opt.quality_column)};
  return log;
}

}  // namespace terraloc::io
