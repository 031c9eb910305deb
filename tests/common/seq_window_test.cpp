#include "core/seq_window.hpp"

#include <gtest/gtest.h>

#include <random>
#include <set>
#include <vector>

namespace terraloc {
namespace {

// The same content for a seq (digest = seq): a repeat.
struct Window : SeqWindow {
  bool insert_seq(std::uint64_t seq) { return insert(seq, static_cast<std::uint32_t>(seq * 2654435761u)); }
};

TEST(SeqWindow, EverySeqIsNewOnceWhateverTheOrder) {
  Window w;
  EXPECT_TRUE(w.insert_seq(5));
  EXPECT_FALSE(w.insert_seq(5));
  EXPECT_TRUE(w.insert_seq(3));   // late, not seen before
  EXPECT_FALSE(w.insert_seq(3));
  EXPECT_TRUE(w.insert_seq(4));
  EXPECT_TRUE(w.insert_seq(6));
  EXPECT_FALSE(w.insert_seq(4));
  EXPECT_TRUE(w.insert_seq(0));
}

TEST(SeqWindow, AReplayOfTheLastSecondIsDroppedAndOnlyTheGapIsDelivered) {
  // 100 Hz: answers 0..499 arrive, 500..549 are lost, then a new server replays
  // 400..549 and goes on live from 550.
  Window w;
  for (std::uint64_t s = 0; s < 500; ++s) ASSERT_TRUE(w.insert_seq(s));
  std::vector<std::uint64_t> delivered;
  for (std::uint64_t s = 400; s < 600; ++s)
    if (w.insert_seq(s)) delivered.push_back(s);
  ASSERT_EQ(delivered.size(), 100u);
  EXPECT_EQ(delivered.front(), 500u);
  EXPECT_EQ(delivered.back(), 599u);
}

TEST(SeqWindow, AJumpBeyondTheWindowForgetsTheOldBits) {
  Window w;
  EXPECT_TRUE(w.insert_seq(10));
  EXPECT_TRUE(w.insert_seq(10 + SeqWindow::kWidth + 5));
  EXPECT_TRUE(w.insert_seq(10));  // fell out of the window: reported new
  EXPECT_FALSE(w.insert_seq(10 + SeqWindow::kWidth + 5));
  // A slot reused after the top moved on is clear again.
  EXPECT_TRUE(w.insert_seq(10 + SeqWindow::kWidth + 5 + SeqWindow::kWidth - 1));
  EXPECT_TRUE(w.insert_seq(10 + 2 * SeqWindow::kWidth));
}

TEST(SeqWindow, MatchesASetOnRandomRepeatsWithinTheWindow) {
  std::mt19937_64 rng(7);
  Window w;
  std::set<std::uint64_t> seen;
  std::uint64_t top = 0;
  for (int i = 0; i < 200000; ++i) {
    top += rng() % 3;
    const std::uint64_t back = rng() % (SeqWindow::kWidth - 1);
    const std::uint64_t s = back > top ? top : top - back;
    const std::uint64_t hi = seen.empty() ? s : std::max(s, *seen.rbegin());
    // Only seqs within the window of the highest so far are exact.
    if (hi - s >= SeqWindow::kWidth) continue;
    ASSERT_EQ(w.insert_seq(s), seen.insert(s).second) << "seq " << s << " at step " << i;
  }
}

TEST(SeqWindow, ASeqAgainWithOtherContentIsDelivered) {
  SeqWindow w;
  EXPECT_TRUE(w.insert(7, 111));
  EXPECT_FALSE(w.insert(7, 111));  // the same answer re-sent
  EXPECT_TRUE(w.insert(7, 222));   // answered anew (a restarted server)
  EXPECT_FALSE(w.insert(7, 222));
}

TEST(SeqWindow, ResetStartsANewStream) {
  Window w;
  EXPECT_TRUE(w.insert_seq(0));
  w.reset();
  EXPECT_TRUE(w.insert_seq(0));
}

}  // namespace
}  // namespace terraloc
