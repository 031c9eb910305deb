// When the server hands freed heap back to the system (glibc malloc_trim):
// after a burst of session changes, once it has settled, at most once a
// period while it goes on.
#pragma once

#include <cstddef>
#include <optional>

#include "session/session_manager.hpp"

namespace terraloc::service {

struct MemoryTrimOptions {
  /// Session changes (opens, ends, refusals, releases) since the last trim
  /// that make one worth it: glibc keeps the pages of freed blocks between
  /// live ones until trimmed (docs/PERFORMANCE.md, "Memory per idle session").
  std::size_t min_changes = 1000;
  /// While changes keep coming, trim at most this often [s].
  double max_period_s = 60.0;
};

/// Pure decision, one call per status tick (the main loop's second); no clock, no malloc.
class MemoryTrimPolicy {
 public:
  explicit MemoryTrimPolicy(MemoryTrimOptions options = {}) : o_(options) {}

  /// `changes`: the manager's running session-change count; `t_s`: uptime.
  /// Returns the changes since the last trim when a trim is due now (at least
  /// min_changes, and none since the last tick or max_period_s since the last
  /// trim) and counts it as done; nullopt otherwise.
  std::optional<std::size_t> on_tick(std::size_t changes, double t_s);

  /// The session changes the policy counts, from a manager summary.
  static std::size_t changes_of(const SessionManagerSummary& sum);

 private:
  MemoryTrimOptions o_;
  std::size_t at_trim_ = 0, last_tick_ = 0;
  double next_forced_s_ = 0.0;
};

/// Returns freed heap to the system (malloc_trim(0)) and logs how long it took.
void return_freed_memory(std::size_t changes);

}  // namespace terraloc::service
