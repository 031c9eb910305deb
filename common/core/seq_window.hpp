// Which sequence numbers of one stream have been seen: the highest one and a
// bitmap of the kWidth below it. An answer re-sent after a failover (the new
// server replays the last second's answers) is recognised and dropped, so the
// receiver gets every seq once. Seqs more than kWidth below the highest are
// reported new (nothing older is ever replayed: the replay depth is 1000).
#pragma once

#include <bitset>
#include <cstddef>
#include <cstdint>
#include <optional>

namespace terraloc {

class SeqWindow {
 public:
  static constexpr std::size_t kWidth = 4096;

  /// True the first time `seq` is offered (within the window), false for a repeat.
  bool insert(std::uint64_t seq) {
    if (!top_ || seq > *top_) {
      const std::uint64_t shift = top_ ? seq - *top_ : kWidth;
      if (shift >= kWidth) {
        bits_.reset();
      } else {
        for (std::uint64_t s = *top_ + 1; s <= seq; ++s) bits_.reset(slot(s));
      }
      top_ = seq;
      bits_.set(slot(seq));
      return true;
    }
    if (*top_ - seq >= kWidth) return true;  // older than the window: cannot tell
    if (bits_.test(slot(seq))) return false;
    bits_.set(slot(seq));
    return true;
  }
  void reset() {
    top_.reset();
    bits_.reset();
  }

 private:
  static std::size_t slot(std::uint64_t seq) { return static_cast<std::size_t>(seq % kWidth); }
  std::optional<std::uint64_t> top_;
  std::bitset<kWidth> bits_;
};

}  // namespace terraloc
