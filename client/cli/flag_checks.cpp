// Range checks of number flags, with an error that names the range.
#include "cli/flag_checks.hpp"

#include <charconv>
#include <cmath>
#include <string_view>
#include <fmt/format.h>

#include "io/text_file.hpp"

namespace terraloc::cli {

CLI::Validator finite_in(double lo, double hi, bool open_lo, bool open_hi) {
  const std::string range = fmt::format("{}{:g}, {:g}{}", open_lo ? '(' : '[', lo, hi, open_hi ? ')' : ']');
  return CLI::Validator(
      [=](std::string& input) -> std::string {
        double v = 0;
        const bool number = CLI::detail::lexical_cast(input, v);
        const bool ok = number && std::isfinite(v) && (open_lo ? v > lo : v >= lo) && (open_hi ? v < hi : v <= hi);
        if (ok) return "";
        return fmt::format("must be a finite number in {} (got {})", range, io::quote_value(input));
      },
      "NUMBER in " + range);
}

Result<StartFlag> parse_start_flag(const std::string& text) {
  const std::string_view t(text);
  std::size_t c1 = t.find(','), c2 = c1 == std::string_view::npos ? c1 : t.find(',', c1 + 1);
  auto number = [](std::string_view f, auto* v) {
    const auto r = std::from_chars(f.data(), f.data() + f.size(), *v);
    return !f.empty() && r.ec == std::errc() && r.ptr == f.data() + f.size();
  };
  StartFlag st;
  const bool ok = c1 != std::string_view::npos && number(t.substr(0, c1), &st.segment) &&
                  number(t.substr(c1 + 1, c2 == std::string_view::npos ? c2 : c2 - c1 - 1), &st.s_m) &&
                  (c2 == std::string_view::npos || number(t.substr(c2 + 1), &st.v_mps)) &&
                  st.s_m >= 0 && st.s_m <= 1e7 && st.v_mps >= 0 && st.v_mps <= 100;
  if (!ok)
    return Error{"--start must be SEGMENT,S_M[,V_MPS] with s in [0, 1e7] m and v in [0, 100] m/s, not " +
                 io::quote_value(text)};
  return st;
}

}  // namespace terraloc::cli
