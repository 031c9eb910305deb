// SessionStatusPublisher without DDS: a round writes new and changed sessions
// only (all on request), a vanished session gets open = false once, a reset
// (muted standby) forgets them all.
#include "app/status_publisher.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace terraloc::service {
namespace {

SessionInfo info(const std::string& id, std::uint8_t status = 1, std::uint32_t segment = 3) {
  SessionInfo i;
  i.vehicle_id = id;
  i.status = status;
  i.segment = segment;
  i.s_m = 12.5;
  return i;
}

struct Recorder {
  std::vector<SessionStatusMsg> sent;
  bool accept = true;
  SessionStatusPublisher::Sink sink() {
    return [this](const SessionStatusMsg& m) {
      sent.push_back(m);
      return accept;
    };
  }
  std::vector<std::string> ids() const {
    std::vector<std::string> v;
    for (const auto& m : sent) v.push_back(m.vehicle_id + (m.open ? "" : ":closed"));
    return v;
  }
};

TEST(SessionStatusPublisher, FirstRoundWritesEverySessionWithItsFields) {
  Recorder r;
  SessionStatusPublisher p("server-a", r.sink());
  SessionInfo a = info("a");
  a.counters.samples = 7;
  a.counters.rejected[1] = 2;
  p.publish({a, info("b")}, false);
  ASSERT_EQ(r.sent.size(), 2u);
  const SessionStatusMsg& m = r.sent[0].vehicle_id == "a" ? r.sent[0] : r.sent[1];
  EXPECT_TRUE(m.open);
  EXPECT_EQ(m.server_id, "server-a");
  EXPECT_EQ(m.samples, 7u);
  EXPECT_EQ(m.rejected, 2u);
  EXPECT_EQ(m.segment, 3u);
  EXPECT_DOUBLE_EQ(m.s_m, 12.5);
}

TEST(SessionStatusPublisher, UnchangedSessionsAreNotRepeated) {
  Recorder r;
  SessionStatusPublisher p("s", r.sink());
  p.publish({info("a"), info("b")}, false);
  r.sent.clear();
  SessionInfo a = info("a");
  a.s_m = 99.0;              // position alone is not a change
  a.counters.samples = 500;  // nor are more samples
  p.publish({a, info("b")}, false);
  EXPECT_TRUE(r.sent.empty());
}

TEST(SessionStatusPublisher, OnlyChangedSessionsAreWritten) {
  for (int field = 0; field < 5; ++field) {
    Recorder r;
    SessionStatusPublisher p("s", r.sink());
    p.publish({info("a"), info("b")}, false);
    r.sent.clear();
    SessionInfo b = info("b");
    if (field == 0) b.status = 2;
    if (field == 1) b.segment = 4;
    if (field == 2) b.estimate_rate_hz = 10.0;
    if (field == 3) b.counters.rejected[0] = 1;
    if (field == 4) b.counters.gaps_reinitialized = 1;
    p.publish({info("a"), b}, false);
    EXPECT_EQ(r.ids(), std::vector<std::string>{"b"}) << "field " << field;
  }
}

TEST(SessionStatusPublisher, AllWritesUnchangedSessionsToo) {
  Recorder r;
  SessionStatusPublisher p("s", r.sink());
  p.publish({info("a"), info("b")}, false);
  r.sent.clear();
  p.publish({info("a"), info("b")}, true);
  EXPECT_EQ(r.sent.size(), 2u);
}

TEST(SessionStatusPublisher, GoneSessionIsClosedOnceWithItsLastStatusAndSegment) {
  Recorder r;
  SessionStatusPublisher p("s", r.sink());
  p.publish({info("a"), info("b", 2, 9)}, false);
  r.sent.clear();
  p.publish({info("a")}, false);
  ASSERT_EQ(r.ids(), std::vector<std::string>{"b:closed"});
  EXPECT_EQ(r.sent[0].status, 2);
  EXPECT_EQ(r.sent[0].segment, 9u);
  EXPECT_EQ(r.sent[0].samples, 0u);  // counters are not repeated
  EXPECT_EQ(p.tracked(), 1u);
  r.sent.clear();
  p.publish({info("a")}, true);
  EXPECT_EQ(r.ids(), std::vector<std::string>{"a"});
}

TEST(SessionStatusPublisher, ResetForgetsEverySession) {
  Recorder r;
  SessionStatusPublisher p("s", r.sink());
  p.publish({info("a")}, false);
  p.reset();
  EXPECT_EQ(p.tracked(), 0u);
  r.sent.clear();
  p.publish({info("a")}, false);  // after a takeover: written again, nothing closed
  EXPECT_EQ(r.ids(), std::vector<std::string>{"a"});
}

TEST(SessionStatusPublisher, RefusedWritesAreCountedAndTheDiffStillAdvances) {
  Recorder r;
  r.accept = false;
  SessionStatusPublisher p("s", r.sink());
  EXPECT_EQ(p.publish({info("a"), info("b")}, false), 2u);
  r.sent.clear();
  EXPECT_EQ(p.publish({info("a"), info("b")}, false), 0u);
  EXPECT_TRUE(r.sent.empty());
}

TEST(SessionStatusPublisher, LongServerIdIsCutToTheWireBound) {
  Recorder r;
  SessionStatusPublisher p(std::string(100, 'x'), r.sink());
  p.publish({info("a")}, false);
  ASSERT_EQ(r.sent.size(), 1u);
  EXPECT_EQ(r.sent[0].server_id.size(), kMaxServerIdLength);
  EXPECT_TRUE(fits_bounds(r.sent[0]));
}

}  // namespace
}  // namespace terraloc::service
