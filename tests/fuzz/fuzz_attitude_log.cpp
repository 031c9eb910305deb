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
  }
  return 0;
}
