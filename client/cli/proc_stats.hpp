// CPU time and resident memory of a process from /proc (Linux), for the load
// tool's server measurements.
#pragma once

#include <optional>

namespace terraloc::cli {

struct ProcSample {
  double cpu_s = 0.0;   ///< user + system CPU time since the process started
  double rss_kb = 0.0;  ///< VmRSS
  double hwm_kb = 0.0;  ///< VmHWM (peak RSS)
};

/// Reads /proc/<pid>/stat and /proc/<pid>/status; nullopt if the process is gone.
/// `pid` 0 means this process.
std::optional<ProcSample> read_proc(int pid);

}  // namespace terraloc::cli
