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
  if (it < 0 || ip < 0) return Error{"need columns t_s and pitch_deg (have: " + line + ")"};
  std::vector<AttitudeLogRow> out;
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
    const AttitudeLogRow r{at(it), at(ip), at(ir), at(iy), at(iv)};
    if (!std::isfinite(r.t_s)) return Error{fmt::format("line {}: t_s must be a finite number", row)};
    if (!out.empty() && !(r.t_s > out.back().t_s))
      return Error{fmt::format("line {}: t_s {} is not after the previous row's {}", row, r.t_s, out.back().t_s)};
    out.push_back(r);
  }
  if (out.empty()) return Error{"no samples"};
  return out;
}

}  // namespace terraloc::io
