// Rate limit for warning lines about bad input: at most one line per key per
// interval, with the number of lines held back since the last one written.
#pragma once

#include <chrono>
#include <cstddef>
#include <vector>

namespace terraloc::service {

class LogThrottle {
 public:
  using Clock = std::chrono::steady_clock;

  /// `keys` distinct keys (0..keys-1); `interval_s` <= 0 lets every line through.
  /// The slots are allocated on the first line (one throttle per session: an
  /// idle session should not pay for them).
  LogThrottle(std::size_t keys, double interval_s) : keys_(keys), interval_(interval_s) {}

  /// True if a line for `key` may be written at `now`; then `*suppressed` is the
  /// number of lines held back for this key since the previous one written.
  bool allow(std::size_t key, Clock::time_point now, std::size_t* suppressed) {
    if (key >= keys_) return false;
    if (slots_.empty()) slots_.resize(keys_);
    Slot& s = slots_[key];
    if (s.written && std::chrono::duration<double>(now - s.last).count() < interval_) {
      s.held++;
      return false;
    }
    if (suppressed) *suppressed = s.held;
    s = Slot{true, now, 0};
    return true;
  }

 private:
  struct Slot {
    bool written = false;
    Clock::time_point last{};
    std::size_t held = 0;
  };
  std::size_t keys_;
  std::vector<Slot> slots_;  ///< empty until the first allow()
  double interval_;
};

}  // namespace terraloc::service
