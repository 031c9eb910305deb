// malloc_trim policy after bursts of session changes, and the trim itself.
#include "app/memory_trim_policy.hpp"

#include <malloc.h>  // malloc_trim (glibc)
#include <spdlog/spdlog.h>

#include <chrono>

namespace terraloc::service {

std::optional<std::size_t> MemoryTrimPolicy::on_tick(std::size_t changes, double t_s) {
  std::optional<std::size_t> due;
  if (changes >= at_trim_ + o_.min_changes && (changes == last_tick_ || t_s >= next_forced_s_)) {
    due = changes - at_trim_;
    at_trim_ = changes;
    next_forced_s_ = t_s + o_.max_period_s;
  }
  last_tick_ = changes;
  return due;
}

std::size_t MemoryTrimPolicy::changes_of(const SessionManagerSummary& sum) {
  return sum.sessions_opened + sum.sessions_closed + sum.sessions_timed_out + sum.opens_refused +
         sum.estimates_released;
}

void return_freed_memory(std::size_t changes) {
  const auto t0 = std::chrono::steady_clock::now();
  malloc_trim(0);
  spdlog::info("returned freed memory to the system after {} session changes (malloc_trim, {:.1f} ms)",
               changes,
               std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
}

}  // namespace terraloc::service
