// Fuzz target: the gyro/attitude log CSV reader (t_s,rate_dps[,attitude_deg]).
// The first byte picks the options (column, fixed rate or t_s, minimum rows).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "io/gyro_log.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  terraloc::io::GyroLogOptions opt;
  opt.column = (data[0] & 1) ? "attitude_deg" : "rate_dps";
  opt.rate_hz = (data[0] & 2) ? 100.0 : 0.0;
  opt.min_samples = (data[0] & 4) ? 2 : 10;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data + 1), size - 1));
  auto r = terraloc::io::parse_gyro_log(in, opt);
  if (!r) {
    if (r.error().empty()) std::abort();
    return 0;
  }
  // What the Allan analysis relies on: enough finite values, a positive finite step.
  if (r->values.size() < opt.min_samples || !(r->dt_s > 0) || !std::isfinite(r->dt_s)) std::abort();
  // ... within the bound of the column (rate ±1e4 °/s, angle ±1e6 °), at most 1 MHz.
  const double bound = (data[0] & 1) ? terraloc::io::kMaxAbsValue : terraloc::io::kMaxAbsRateDps;
  for (double v : r->values)
    if (!std::isfinite(v) || std::fabs(v) > bound) std::abort();
  if (r->dt_s < 1.0 / terraloc::io::kMaxRateHz) std::abort();
  return 0;
}
