// /proc readers for `terraloc load` (see proc_stats.hpp).
#include "cli/proc_stats.hpp"

#include <unistd.h>

#include <fstream>
#include <sstream>
#include <string>

namespace terraloc::cli {

std::optional<ProcSample> read_proc(int pid) {
  const std::string dir = pid > 0 ? "/proc/" + std::to_string(pid) : std::string("/proc/self");
  std::ifstream stat(dir + "/stat");
  std::string line;
  if (!stat || !std::getline(stat, line)) return std::nullopt;
  // Fields after the parenthesised command name: state is field 3, utime 14, stime 15.
  const auto close = line.rfind(')');
  if (close == std::string::npos) return std::nullopt;
  std::istringstream rest(line.substr(close + 2));
  std::string field;
  double utime = 0, stime = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i == 14) utime = std::stod(field);
    if (i == 15) stime = std::stod(field);
  }
  ProcSample p;
  p.cpu_s = (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
  std::ifstream status(dir + "/status");
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) p.rss_kb = std::stod(line.substr(6));
    if (line.rfind("VmHWM:", 0) == 0) p.hwm_kb = std::stod(line.substr(6));
  }
  return p;
}

}  // namespace terraloc::cli
