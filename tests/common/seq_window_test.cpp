#include "core/seq_window.hpp"

#include <gtest/gtest.h>

#include <random>
#include <set>
#include <vector>

namespace terraloc {
namespace {

TEST(SeqWindow, EverySeqIsNewOnceWhateverTheOrder) {
  SeqWindow w;
  EXPECT_TRUE(w.insert(5));
  EXPECT_FALSE(w.insert(5));
  EXPECT_TRUE(w.insert(3));   // late, not seen before
  EXPECT_FALSE(w.insert(3));
  EXPECT_TRUE(w.insert(4));
  EXPECT_TRUE(w.insert(6));
  EXPECT_FALSE(w.insert(4));
  EXPECT_TRUE(w.insert(0));
}

TEST(SeqWindow, AReplayOfTheLastSecondIsDroppedAndOnlyTheGapIsDelivered) {
  // 100 Hz: answers 0..499 arrive, 500..549 are lost, then a new server replays
  // 400..549 and goes on live from 550.
  SeqWindow w;
  for (std::uint64_t s = 0; s < 500; ++s) ASSERT_TRUE(w.insert(s));
  std::vector<std::uint64_t> delivered;
  for (std::uint64_t s = 400; s < 600; ++s)
    if (w.insert(s)) delivered.push_back(s);
  ASSERT_EQ(delivered.size(), 100u);
  EXPECT_EQ(delivered.front(), 500u);
  EXPECT_EQ(delivered.back(), 599u);
}

TEST(SeqWindow, AJumpBeyondTheWindowForgetsTheOldBits) {
  SeqWindow w;
  EXPECT_TRUE(w.insert(10));
  EXPECT_TRUE(w.insert(10 + SeqWindow::kWidth + 5));
  EXPECT_TRUE(w.insert(10));  // fell out of the window: reported new
  EXPECT_FALSE(w.insert(10 + SeqWindow::kWidth + 5));
  // A slot reused after the top moved on is clear again.
  EXPECT_TRUE(w.insert(10 + SeqWindow::kWidth + 5 + SeqWindow::kWidth - 1));
  EXPECT_TRUE(w.insert(10 + 2 * SeqWindow::kWidth));
}

TEST(SeqWindow, MatchesASetOnRandomRepeatsWithinTheWindow) {
  std::mt19937_64 rng(7);
  SeqWindow w;
  std::set<std::uint64_t> seen;
  std::uint64_t top = 0;
  for (int i = 0; i < 200000; ++i) {
    top += rng() % 3;
    const std::uint64_t back = rng() % (SeqWindow::kWidth - 1);
    const std::uint64_t s = back > top ? top : top - back;
    const std::uint64_t hi = seen.empty() ? s : std::max(s, *seen.rbegin());
    // Only seqs within the window of the highest so far are exact.
    if (hi - s >= SeqWindow::kWidth) continue;
    ASSERT_EQ(w.insert(s), seen.insert(s).second) << "seq " << s << " at step " << i;
  }
}

TEST(SeqWindow, ResetStartsANewStream) {
  SeqWindow w;
  EXPECT_TRUE(w.insert(0));
  w.reset();
  EXPECT_TRUE(w.insert(0));
}

}  // namespace
}  // namespace terraloc
