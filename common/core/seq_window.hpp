// Which answers of one stream have been delivered: per sequence number in a
// window of the kWidth below the highest, whether one was and a digest of its
// content. An answer re-sent after a failover (the new server replays the
// last second's answers, the same as the first by construction) is recognised
// and dropped, so the receiver gets it once; an answer for a seq already
// delivered but with other content (a server restarted from its checkpoint
// answers again what it tracked anew) is delivered. Seqs more than kWidth
// below the highest are reported new.
#pragma once

#include <array>
#include <bitset>
#include <cstddef>
#include <cstdint>
#include <optional>

namespace terraloc {

class SeqWindow {
 public:
  static constexpr std::size_t kWidth = 1024;  ///< 1 s at up to 1 kHz: the replay window

  /// True unless `seq` was offered before (within the window) with the same `digest`.
  bool insert(std::uint64_t seq, std::uint32_t digest) {
    if (!top_ || seq > *top_) {
      const std::uint64_t shift = top_ ? seq - *top_ : kWidth;
      if (shift >= kWidth) {
        seen_.reset();
      } else {
        for (std::uint64_t s = *top_ + 1; s <= seq; ++s) seen_.reset(slot(s));
      }
      top_ = seq;
    } else if (*top_ - seq >= kWidth) {
      return true;  // older than the window: cannot tell
    } else if (seen_.test(slot(seq)) && digest_[slot(seq)] == digest) {
      return false;
    }
    seen_.set(slot(seq));
    digest_[slot(seq)] = digest;
    return true;
  }
  void reset() {
    top_.reset();
    seen_.reset();
  }

 private:
  static std::size_t slot(std::uint64_t seq) { return static_cast<std::size_t>(seq % kWidth); }
  std::optional<std::uint64_t> top_;
  std::bitset<kWidth> seen_;
  std::array<std::uint32_t, kWidth> digest_{};
};

}  // namespace terraloc
