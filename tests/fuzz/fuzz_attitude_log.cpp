// Fuzz target: the attitude log CSV reader that `terraloc replay` streams from.
// Rows it accepts have a finite, strictly increasing time.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "io/attitude_log.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  auto r = terraloc::io::parse_attitude_log(in);
  if (!r) {
    if (r.error().empty()) std::abort();
    return 0;
  }
  if (r->empty()) std::abort();
  for (std::size_t i = 0; i < r->size(); ++i) {
    const double t = (*r)[i].t_s;
    if (!std::isfinite(t) || (i > 0 && !(t > (*r)[i - 1].t_s))) std::abort();
    // Every value is absent (NaN) or within its physical bound.
    const auto& row = (*r)[i];
    auto within = [](double v, double bound) { return std::isnan(v) || std::fabs(v) <= bound; };
    if (!within(row.pitch_deg, terraloc::io::kMaxAbsAngleDeg) || !within(row.roll_deg, terraloc::io::kMaxAbsAngleDeg) ||
        !within(row.yaw_deg, terraloc::io::kMaxAbsYawDeg) || !within(row.speed_mps, terraloc::io::kMaxAbsSpeedMps))
      std::abort();
  }
  return 0;
}
