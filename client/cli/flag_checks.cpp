// Range checks of number flags, with an error that names the range.
#include "cli/flag_checks.hpp"

#include <cmath>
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

}  // namespace terraloc::cli
