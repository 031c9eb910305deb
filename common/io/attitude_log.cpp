// CSV parsing of attitude logs with line-specific error messages.
#include "io/attitude_log.hpp"

#include <charconv>
#include <cmath>
#include <fmt/format.h>
#include <string>
#include <string_view>

namespace terraloc::io {
namespace {

std::vector<std::string_view> split(std::string_view line) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    out.push_back(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
    if (comma == std::string_view::npos) return out;
    start = comma + 1;
  }
}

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

Result<std::vector<AttitudeLogRow>> parse_attitude_log(std::istream& in) {
  auto log = parse_attitude_log(in, AttitudeLogOptions{});
  if (!log) return Error{log.error()};
  return std::move(log->rows);
}

Result<AttitudeLog> parse_attitude_log(std::istream& in, const AttitudeLogOptions& opt) {
  std::string line;
  if (!std::getline(in, line)) return Error{"empty file"};
  const std::vector<std::string_view> cols = split(line);
  auto col = [&](std::string_view name) -> int {
    for (std::size_t i = 0; i < cols.size(); ++i)
      if (cols[i] == name) return static_cast<int>(i);
    return -1;
  };
  const int it = col("t_s"), ip = col("pitch_deg"), ir = col("roll_deg"), iy = col("yaw_deg"),
            iv = col("speed_mps");
  const int ilat = col("lat_deg"), ilon = col("lon_deg");
  const int iq = opt.quality_column.empty() ? -1 : col(opt.quality_column);
  if (it < 0 || ip < 0) return Error{"need columns t_s and pitch_deg (have: " + line + ")"};
  if (!opt.quality_column.empty() && iq < 0)
    return Error{"no quality column '" + opt.quality_column + "' (have: " + line + ")"};
  if ((ilat < 0) != (ilon < 0)) return Error{"a truth track needs both lat_deg and lon_deg (have: " + line + ")"};
  AttitudeLog log;
  log.has_roll = ir >= 0;
  log.has_speed = iv >= 0;
  log.has_truth = ilat >= 0;
  std::vector<AttitudeLogRow>& out = log.rows;
  std::vector<double> v;
  std::size_t row = 1;
  while (std::getline(in, line)) {
    row++;
    if (line.empty() || line == "\r") continue;
    const std::vector<std::string_view> f = split(line);
    if (f.size() != cols.size())
      return Error{fmt::format("line {}: {} fields, header has {}", row, f.size(), cols.size())};
    v.resize(f.size());
    for (std::size_t c = 0; c < f.size(); ++c)
      if (!to_double(f[c], &v[c])) return Error{fmt::format("line {}: '{}' is not a number", row, f[c])};
    auto at = [&](int c) { return c >= 0 ? v[static_cast<std::size_t>(c)] : NAN; };
    const AttitudeLogRow r{at(it), at(ip), at(ir), at(iy), at(iv), at(ilat), at(ilon)};
    if (!std::isfinite(r.t_s)) return Error{fmt::format("line {}: t_s must be a finite number", row)};
    if (!out.empty() && !(r.t_s > out.back().t_s))
      return Error{fmt::format("line {}: t_s {} is not after the previous row's {}", row, r.t_s, out.back().t_s)};
    if (log.has_truth && std::isfinite(r.lat_deg) && !(std::fabs(r.lat_deg) <= 90 && std::fabs(r.lon_deg) <= 180))
      return Error{fmt::format("line {}: lat_deg/lon_deg out of range ({}, {})", row, r.lat_deg, r.lon_deg)};
    log.rows_read++;
    if (iq >= 0 && at(iq) != 1.0) {
      if (opt.keep_failed_speed && std::isfinite(r.speed_mps)) {
        AttitudeLogRow odo = r;
        odo.pitch_deg = odo.roll_deg = odo.yaw_deg = NAN;
        out.push_back(odo);
        log.odometer_only++;
      } else {
        log.dropped_quality++;
      }
      continue;
    }
    out.push_back(r);
  }
  if (out.size() == log.odometer_only)
    return Error{log.rows_read == 0 ? std::string("no samples")
                                    : fmt::format("no samples: all {} rows fail the quality column '{}'",
                                                  log.rows_read, opt.quality_column)};
  return log;
}

}  // namespace terraloc::io
