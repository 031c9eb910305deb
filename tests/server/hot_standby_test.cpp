// FailoverController (who publishes, driven by a fake clock) and EstimateGate
// (mute, keep, forget what the active server delivered, replay in order).
#include "ha/hot_standby.hpp"

#include <gtest/gtest.h>

#include <random>
#include <thread>

namespace terraloc::service {
namespace {

using Clock = FailoverController::Clock;
using std::chrono::milliseconds;

HotStandbyOptions opts(HaRole role) {
  HotStandbyOptions o;
  o.enabled = true;
  o.role = role;
  o.heartbeat_interval_s = 0.1;
  o.takeover_after_s = 0.5;
  o.startup_grace_s = 0.5;
  return o;
}

HeartbeatMsg hb(const std::string& id, int priority, bool active, std::uint64_t seq = 1) {
  return HeartbeatMsg{id, priority, active, seq, 0, false};
}

TEST(FailoverController, AloneTakesOverOnlyAfterListeningForTheWindow) {
  const auto t0 = Clock::now();
  FailoverController c(opts(HaRole::kStandby), "b", t0);
  EXPECT_EQ(c.tick(t0 + milliseconds(400)), HaTransition::kNone);
  EXPECT_FALSE(c.active());
  EXPECT_EQ(c.tick(t0 + milliseconds(600)), HaTransition::kTakeOver);
  EXPECT_TRUE(c.active());
  EXPECT_EQ(c.takeovers(), 1u);
  EXPECT_TRUE(c.next_heartbeat(3).active);
}

TEST(FailoverController, StartupGraceCoversSlowDiscovery) {
  const auto t0 = Clock::now();
  HotStandbyOptions o = opts(HaRole::kStandby);
  o.startup_grace_s = 2.0;
  FailoverController c(o, "b", t0);
  EXPECT_EQ(c.tick(t0 + milliseconds(1500)), HaTransition::kNone);  // nobody heard yet
  c.on_heartbeat(hb("a", 0, false), t0 + milliseconds(1600));       // the primary, discovered late
  EXPECT_EQ(c.tick(t0 + milliseconds(2100)), HaTransition::kNone);  // it ranks better
  EXPECT_FALSE(c.active());
}

TEST(FailoverController, StandbyTakesOverWhenTheActiveServerFallsSilent) {
  const auto t0 = Clock::now();
  FailoverController c(opts(HaRole::kStandby), "b", t0);
  for (int i = 0; i <= 20; ++i) {  // 2 s of heartbeats from the active primary
    const auto t = t0 + milliseconds(100 * i);
    c.on_heartbeat(hb("a", 0, true, static_cast<std::uint64_t>(i + 1)), t);
    EXPECT_EQ(c.tick(t), HaTransition::kNone);
  }
  // Killed after 2 s: nothing for 0.4 s, then the window has passed.
  EXPECT_EQ(c.tick(t0 + milliseconds(2400)), HaTransition::kNone);
  EXPECT_EQ(c.tick(t0 + milliseconds(2600)), HaTransition::kTakeOver);
  EXPECT_TRUE(c.active());
}

TEST(FailoverController, GracefulStopHandsOverAtTheNextTick) {
  const auto t0 = Clock::now();
  FailoverController c(opts(HaRole::kStandby), "b", t0);
  c.on_heartbeat(hb("a", 0, true), t0 + milliseconds(900));
  EXPECT_EQ(c.tick(t0 + milliseconds(1000)), HaTransition::kNone);
  HeartbeatMsg last = hb("a", 0, false, 2);
  last.stopping = true;
  c.on_heartbeat(last, t0 + milliseconds(1010));
  EXPECT_EQ(c.tick(t0 + milliseconds(1100)), HaTransition::kTakeOver);
}

TEST(FailoverController, ReturningPrimaryDoesNotPreemptTheActiveStandby) {
  const auto t0 = Clock::now();
  FailoverController primary(opts(HaRole::kPrimary), "a2", t0);
  for (int i = 0; i < 50; ++i) {
    const auto t = t0 + milliseconds(100 * i);
    primary.on_heartbeat(hb("b", 1, true, static_cast<std::uint64_t>(i + 1)), t);
    EXPECT_EQ(primary.tick(t), HaTransition::kNone) << i;
  }
  EXPECT_FALSE(primary.active());
}

TEST(FailoverController, OnlyTheBestRankedStandbyTakesOver) {
  const auto t0 = Clock::now();
  FailoverController worse(opts(HaRole::kStandby), "c", t0);   // priority 1, id "c"
  FailoverController better(opts(HaRole::kStandby), "b", t0);  // priority 1, id "b" (tie: lower id)
  for (int i = 0; i <= 10; ++i) {
    const auto t = t0 + milliseconds(100 * i);
    worse.on_heartbeat(hb("b", 1, false), t);
    better.on_heartbeat(hb("c", 1, false), t);
    worse.tick(t);
    better.tick(t);
  }
  EXPECT_TRUE(better.active());
  EXPECT_FALSE(worse.active());
}

TEST(FailoverController, TwoActiveServersResolveToTheBetterRankedOne) {
  const auto t0 = Clock::now();
  FailoverController a(opts(HaRole::kPrimary), "a", t0), b(opts(HaRole::kStandby), "b", t0);
  ASSERT_EQ(a.tick(t0 + milliseconds(600)), HaTransition::kTakeOver);
  ASSERT_EQ(b.tick(t0 + milliseconds(600)), HaTransition::kTakeOver);  // e.g. after a partition
  const auto t = t0 + milliseconds(700);
  a.on_heartbeat(b.next_heartbeat(0), t);
  b.on_heartbeat(a.next_heartbeat(0), t);
  EXPECT_EQ(a.tick(t), HaTransition::kNone);
  EXPECT_EQ(b.tick(t), HaTransition::kStandDown);
  EXPECT_TRUE(a.active());
  EXPECT_FALSE(b.active());
  EXPECT_EQ(b.stand_downs(), 1u);
}

TEST(FailoverController, IgnoresItsOwnHeartbeat) {
  const auto t0 = Clock::now();
  FailoverController c(opts(HaRole::kStandby), "b", t0);
  c.on_heartbeat(hb("b", 0, true), t0 + milliseconds(550));
  EXPECT_EQ(c.tick(t0 + milliseconds(600)), HaTransition::kTakeOver);
  EXPECT_TRUE(c.peers(t0).empty());
}

EstimateMsg answer(const std::string& id, std::uint64_t seq) {
  EstimateMsg e;
  e.vehicle_id = id;
  e.seq = seq;
  return e;
}

TEST(EstimateGate, MutedGateWritesNothingAndReplaysOnlyWhatWasNotDelivered) {
  std::vector<EstimateMsg> written;
  EstimateGate g(100, [&](const EstimateMsg& e) {
    written.push_back(e);
    return true;
  });
  for (std::uint64_t k = 0; k < 10; ++k) g.submit(answer("v", k));
  EXPECT_TRUE(written.empty());
  g.delivered({answer("v", 6)});  // the active server got to seq 6, then died
  EXPECT_EQ(g.kept(), 3u);
  EXPECT_EQ(g.activate(), 3u);
  g.submit(answer("v", 10));
  ASSERT_EQ(written.size(), 4u);
  for (std::size_t i = 0; i < written.size(); ++i) EXPECT_EQ(written[i].seq, 7 + i);
  EXPECT_EQ(g.replayed(), 3u);
}

TEST(EstimateGate, MarginReplaysThatManyAlreadyDeliveredAnswers) {
  std::vector<std::uint64_t> written;
  EstimateGate g(
      100,
      [&](const EstimateMsg& e) {
        written.push_back(e.seq);
        return true;
      },
      3);
  for (std::uint64_t k = 0; k < 10; ++k) g.submit(answer("v", k));
  g.delivered({answer("v", 6)});
  EXPECT_EQ(g.activate(), 6u);  // 4, 5, 6 (margin) and 7, 8, 9
  EXPECT_EQ(written, (std::vector<std::uint64_t>{4, 5, 6, 7, 8, 9}));
}

/// A gate with a 1 s replay window on a clock the test moves, recording the seqs it writes.
struct WindowGate {
  std::chrono::steady_clock::time_point now = std::chrono::steady_clock::time_point{} + std::chrono::hours(1);
  std::vector<std::uint64_t> written;
  EstimateGate g{100,
                 [this](const EstimateMsg& e) {
                   written.push_back(e.seq);
                   return true;
                 },
                 0, std::chrono::seconds(1), [this] { return now; }};
};

TEST(EstimateGate, AnswersSeenDeliveredWithinTheWindowAreReplayedToo) {
  // The active server's answers 0..6 were seen; 0..3 more than the window
  // (1 s) before the takeover, 4..6 within it: a client may still miss those.
  WindowGate w;
  auto& [now, written, g] = w;
  for (std::uint64_t k = 0; k < 10; ++k) g.submit(answer("v", k));
  g.delivered({answer("v", 0), answer("v", 1), answer("v", 2), answer("v", 3)});
  now += std::chrono::milliseconds(1200);
  g.delivered({answer("v", 4), answer("v", 5), answer("v", 6)});
  EXPECT_EQ(g.kept(), 6u);  // 0..3 forgotten; 4..9 kept
  now += std::chrono::milliseconds(500);
  EXPECT_EQ(g.activate(), 6u);
  EXPECT_EQ(written, (std::vector<std::uint64_t>{4, 5, 6, 7, 8, 9}));
}

TEST(EstimateGate, AnAnswerSeenDeliveredLongerThanTheWindowAgoIsForgottenAtTakeover) {
  WindowGate w;
  auto& [now, written, g] = w;
  for (std::uint64_t k = 0; k < 5; ++k) g.submit(answer("v", k));
  g.delivered({answer("v", 4)});
  now += std::chrono::seconds(2);  // the active server fell silent, 2 s ago it had delivered all
  EXPECT_EQ(g.activate(), 0u);
  EXPECT_TRUE(written.empty());
  // A late answer of the muted side older than what was seen is not kept either.
  g.deactivate();
  g.submit(answer("v", 3));
  EXPECT_EQ(g.kept(), 0u);
}

TEST(EstimateGate, KeepsAtMostTheReplayDepthPerVehicle) {
  EstimateGate g(5, [](const EstimateMsg&) { return true; });
  for (std::uint64_t k = 0; k < 20; ++k) g.submit(answer("v", k));
  g.submit(answer("w", 0));
  EXPECT_EQ(g.kept(), 6u);
}

TEST(EstimateGate, AnswersOlderThanTheDeliveredOneAreNotKept) {
  EstimateGate g(100, [](const EstimateMsg&) { return true; });
  g.delivered({answer("v", 50)});
  for (std::uint64_t k = 40; k <= 50; ++k) g.submit(answer("v", k));
  EXPECT_EQ(g.kept(), 0u);
  EstimateMsg closed = answer("v", 0);
  closed.kind = EstimateKind::kOpened;  // a new session restarts at seq 0
  g.delivered({closed});
  g.submit(answer("v", 0));
  EXPECT_EQ(g.kept(), 1u);
}

TEST(EstimateGate, EveryAnswerOnceInOrderWhenActivatedWhileWorkersWrite) {
  // Property: whenever activate() runs, the written sequence per vehicle is
  // exactly the undelivered suffix, in order, without duplicates.
  for (int trial = 0; trial < 20; ++trial) {
    std::mutex mu;
    std::map<std::string, std::vector<std::uint64_t>> out;
    EstimateGate g(100000, [&](const EstimateMsg& e) {
      std::lock_guard l(mu);
      out[e.vehicle_id].push_back(e.seq);
      return true;
    });
    constexpr std::uint64_t kN = 3000;
    std::vector<std::thread> workers;
    for (int w = 0; w < 3; ++w)
      workers.emplace_back([&g, w] {
        for (std::uint64_t k = 0; k < kN; ++k) g.submit(answer("v" + std::to_string(w), k));
      });
    std::this_thread::sleep_for(std::chrono::microseconds(200 * trial));
    g.activate();
    for (auto& t : workers) t.join();
    for (auto& [id, seqs] : out) {
      ASSERT_FALSE(seqs.empty());
      for (std::size_t i = 1; i < seqs.size(); ++i) ASSERT_EQ(seqs[i], seqs[i - 1] + 1) << id;
      EXPECT_EQ(seqs.back(), kN - 1);
      EXPECT_EQ(seqs.front(), 0u);  // nothing delivered by anyone else: all of it
    }
  }
}

TEST(HotStandbyOptions, RejectsTakeoverShorterThanTwoHeartbeats) {
  HotStandbyOptions o;
  std::string why;
  EXPECT_EQ(o.IsValid().error(), "");
  o.takeover_after_s = 0.15;
  why = o.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("takeover_after_s"), std::string::npos);
  o = HotStandbyOptions{};
  o.heartbeat_interval_s = 0;
  why = o.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("heartbeat_interval_s"), std::string::npos);
}

TEST(HotStandbyMetrics, ExposesActiveAndTakeovers) {
  const std::string t = format_ha_prometheus(true, 2, 1, 840, 1);
  EXPECT_NE(t.find("\nterraloc_ha_active 1\n"), std::string::npos);
  EXPECT_NE(t.find("\nterraloc_ha_takeovers_total 2\n"), std::string::npos);
  EXPECT_NE(t.find("\nterraloc_ha_replayed_estimates_total 840\n"), std::string::npos);
}

}  // namespace
}  // namespace terraloc::service
