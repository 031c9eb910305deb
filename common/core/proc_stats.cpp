// /proc readers (proc_stats.hpp).
#include "core/proc_stats.hpp"

#include <unistd.h>

#include <charconv>
#include <fstream>
#include <sstream>
#include <string>

namespace terraloc {
namespace {

/// The number after `key` at the start of a line of `text` (kB in /proc/*/status), or 0.
double status_value(std::string_view text, std::string_view key) {
  for (std::size_t at = 0; at < text.size();) {
    const std::size_t end = std::min(text.find('\n', at), text.size());
    std::string_view line = text.substr(at, end - at);
    if (line.substr(0, key.size()) == key) {
      line.remove_prefix(key.size());
      while (!line.empty() && (line.front() == ' ' || line.front() == '\t')) line.remove_prefix(1);
      double v = 0;
      std::from_chars(line.data(), line.data() + line.size(), v);
      return v;
    }
    at = end + 1;
  }
  return 0.0;
}

}  // namespace

std::optional<ProcSample> parse_proc(std::string_view stat_line, std::string_view status_text, double ticks_per_s) {
  // The command name may hold spaces and parentheses: the fields start after the last ')'.
  const auto close = stat_line.rfind(')');
  if (close == std::string_view::npos || close + 2 > stat_line.size() || !(ticks_per_s > 0)) return std::nullopt;
  std::istringstream rest{std::string(stat_line.substr(close + 2))};
  std::string field;
  unsigned long long utime = 0, stime = 0;
  int i = 3;  // the state is field 3
  for (; i <= 15 && rest >> field; ++i) {
    const auto parse = [&](unsigned long long& out) {
      return std::from_chars(field.data(), field.data() + field.size(), out).ec == std::errc{};
    };
    if (i == 14 && !parse(utime)) return std::nullopt;
    if (i == 15 && !parse(stime)) return std::nullopt;
  }
  if (i <= 15) return std::nullopt;  // the line ended before stime
  ProcSample p;
  p.cpu_s = static_cast<double>(utime + stime) / ticks_per_s;
  p.rss_kb = status_value(status_text, "VmRSS:");
  p.hwm_kb = status_value(status_text, "VmHWM:");
  return p;
}

std::optional<ProcSample> read_proc(int pid) {
  const std::string dir = pid > 0 ? "/proc/" + std::to_string(pid) : std::string("/proc/self");
  std::ifstream stat(dir + "/stat");
  std::string line;
  if (!stat || !std::getline(stat, line)) return std::nullopt;
  std::ifstream status(dir + "/status");
  std::stringstream text;
  text << status.rdbuf();
  return parse_proc(line, text.str(), static_cast<double>(sysconf(_SC_CLK_TCK)));
}

}  // namespace terraloc
