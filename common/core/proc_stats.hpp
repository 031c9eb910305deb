// CPU time and memory of a process from /proc (Linux): the one reader behind
// the server's process_* metrics and the load tool's server measurements.
#pragma once

#include <optional>
#include <string_view>

namespace terraloc {

struct ProcSample {
  double cpu_s = 0.0;   ///< user + system CPU time since the process started
  double rss_kb = 0.0;  ///< VmRSS
  double hwm_kb = 0.0;  ///< VmHWM (peak RSS)
};

/// Reads /proc/<pid>/stat and /proc/<pid>/status; nullopt if the process is
/// gone or the files do not parse. `pid` 0 means this process.
std::optional<ProcSample> read_proc(int pid = 0);

/// The parse behind read_proc: a stat line (utime and stime, fields 14 and 15
/// after the parenthesised command name, in `ticks_per_s` ticks) and a status
/// text (VmRSS, VmHWM in kB). nullopt when the stat line is malformed.
std::optional<ProcSample> parse_proc(std::string_view stat_line, std::string_view status_text, double ticks_per_s);

}  // namespace terraloc
