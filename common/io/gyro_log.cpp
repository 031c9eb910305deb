// CSV parsing for gyro logs with row/column-specific error messages.
#include "io/gyro_log.hpp"

#include <charconv>
#include <cstdio>
#include <cmath>
#include <fstream>
#include <string_view>

#include "io/text_file.hpp"

namespace terraloc::io {

Status GyroLogOptions::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  if (column.empty()) return fail("column name must not be empty");
  if (!std::isfinite(rate_hz) || rate_hz < 0) return fail("rate must be finite and >= 0 (0 = from t_s)");
  if (!(max_dt_deviation > 0 && max_dt_deviation < 1)) return fail("max_dt_deviation must be in (0, 1)");
  if (rate_hz > kMaxRateHz) return fail("rate must be <= 1e6 Hz");
  if (min_samples < 2) return fail("min_samples must be >= 2");
  return Status::Ok();
}

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

bool split(LineReader& lr, std::string_view line, std::vector<std::string_view>* out) {
  if (!lr.split(line, out)) return false;
  for (auto& f : *out) f = trim(f);
  return true;
}

bool to_double(std::string_view s, double* v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && !s.empty();
}

std::string fmtd(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

double value_bound(const std::string& column) {
  const std::string_view c(column);
  return c.size() >= 4 && c.substr(c.size() - 4) == "_dps" ? kMaxAbsRateDps : kMaxAbsValue;
}

}  // namespace

Result<GyroLog> parse_gyro_log(std::istream& in, const GyroLogOptions& opt) {
  if (const Status st = opt.IsValid(); !st) return Error{"log options: " + st.error()};
  LineReader lr(in, TextLimits{.max_total_bytes = kMaxGyroLogBytes});
  std::string_view line;
  std::size_t row = 0;
  std::vector<std::string> header;
  std::vector<std::string_view> f;
  // Header: the first line that is neither blank nor a comment.
  while (lr.next(&line)) {
    row = lr.line_number();
    const std::string_view t = trim(line);
    if (t.empty() || t.front() == '#') continue;
    if (!split(lr, t, &f)) return Error{lr.error()};
    for (auto v : f) header.emplace_back(v);
    break;
  }
  if (lr.failed()) return Error{lr.error()};
  if (header.empty()) return Error{"no header row (expected e.g. 't_s,rate_dps')"};
  auto find = [&](const std::string& name) -> int {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return static_cast<int>(i);
    return -1;
  };
  std::string names;
  for (const auto& h : header) names += (names.empty() ? "" : ", ") + h;
  const int col = find(opt.column);
  names = shorten(names);
  if (col < 0) return Error{"missing column '" + opt.column + "' (header at row " + std::to_string(row) + " has: " + names + ")"};
  const bool use_time = opt.rate_hz <= 0;
  const int tcol = find("t_s");
  if (use_time && tcol < 0)
    return Error{"missing column 't_s' (needed for the sample rate; or pass --rate) (header has: " + names + ")"};

  GyroLog log;
  log.column = opt.column;
  std::vector<double> t;
  std::vector<std::size_t> rows;
  const double bound = value_bound(opt.column);
  while (lr.next(&line)) {
    row = lr.line_number();
    const std::string_view s = trim(line);
    if (s.empty() || s.front() == '#') continue;
    if (!split(lr, s, &f)) return Error{lr.error()};
    if (f.size() != header.size())
      return Error{"row " + std::to_string(row) + ": expected " + std::to_string(header.size()) + " fields, got " +
                   std::to_string(f.size())};
    double v = 0;
    if (!to_double(f[col], &v) || !std::isfinite(v))
      return Error{"row " + std::to_string(row) + ", column " + opt.column + ": not a finite number: " +
                   quote_value(f[col])};
    if (std::fabs(v) > bound)
      return Error{"row " + std::to_string(row) + ", column " + opt.column + ": " + fmtd(v) + " is beyond ±" +
                   fmtd(bound) + (bound == kMaxAbsRateDps ? " °/s (no gyro measures a rate beyond it)"
                                                          : " (the bound of any logged value)")};
    log.values.push_back(v);
    if (use_time) {
      double tv = 0;
      if (!to_double(f[tcol], &tv) || !std::isfinite(tv))
        return Error{"row " + std::to_string(row) + ", column t_s: not a finite number: " + quote_value(f[tcol])};
      if (std::fabs(tv) > kMaxAbsTimeS)
        return Error{"row " + std::to_string(row) + ", column t_s: time " + fmtd(tv) + " s is beyond ±1e10 s"};
      if (!t.empty() && !(tv > t.back()))
        return Error{"row " + std::to_string(row) + ", column t_s: time " + fmtd(tv) +
                     " s is not after the previous row's " + fmtd(t.back()) + " s (time must increase)"};
      t.push_back(tv);
      rows.push_back(row);
    }
  }
  if (lr.failed()) return Error{lr.error()};
  if (log.values.size() < opt.min_samples)
    return Error{"log too short: " + std::to_string(log.values.size()) + " data rows, need at least " +
                 std::to_string(opt.min_samples)};
  if (use_time) {
    const double dt = (t.back() - t.front()) / static_cast<double>(t.size() - 1);
    if (!(dt >= 1.0 / kMaxRateHz))
      return Error{"column t_s: mean sample interval " + fmtd(dt) + " s is below 1 µs (rate above 1 MHz)"};
    for (std::size_t i = 1; i < t.size(); ++i) {
      const double d = t[i] - t[i - 1];
      if (std::fabs(d - dt) > opt.max_dt_deviation * dt)
        return Error{"row " + std::to_string(rows[i]) + ", column t_s: non-uniform sampling: step " + fmtd(d) +
                     " s vs mean " + fmtd(dt) + " s (tolerance " + fmtd(100 * opt.max_dt_deviation) + " %)"};
    }
    log.dt_s = dt;
  } else {
    log.dt_s = 1.0 / opt.rate_hz;
  }
  return log;
}

Result<GyroLog> read_gyro_log(const std::string& path, const GyroLogOptions& opt) {
  auto in = open_regular_file(path, kMaxGyroLogBytes);
  if (!in) return Error{in.error()};
  auto r = parse_gyro_log(*in, opt);
  if (!r) return Error{path + ": " + r.error()};
  return r;
}

}  // namespace terraloc::io
