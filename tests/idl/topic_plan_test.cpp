// The topic/QoS plan both vendors build from: each role creates only its
// topics, and every reader has a writer it can match (same topic, durability
// no stronger than the writer's).
#include "wire/topic_plan.hpp"

#include "wire/endpoints.hpp"

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace terraloc::wire {
namespace {

TransportOptions options(TransportRole role) {
  TransportOptions o;
  o.role = role;
  return o;
}

std::set<TopicId> topic_set(const TransportOptions& o) {
  const auto v = topics_for(o);
  return {v.begin(), v.end()};
}

TEST(TopicPlan, TopicNamesAreDistinctAndIndexedById) {
  std::set<std::string> names;
  for (std::size_t i = 0; i < kTopics.size(); ++i) {
    EXPECT_EQ(static_cast<std::size_t>(kTopics[i].id), i);
    EXPECT_TRUE(names.insert(kTopics[i].name).second) << kTopics[i].name;
  }
  EXPECT_STREQ(kAttitudeTopic, "terraloc_attitude");
  EXPECT_STREQ(kShardHeartbeatTopic, "terraloc_server");
}

TEST(TopicPlan, EachRoleCreatesOnlyItsTopics) {
  using T = TopicId;
  EXPECT_EQ(topic_set(options(TransportRole::kServer)),
            (std::set<T>{T::kAttitude, T::kEstimate, T::kSession, T::kStatus, T::kCommand, T::kAck}));
  EXPECT_EQ(topic_set(options(TransportRole::kClient)),
            (std::set<T>{T::kAttitude, T::kEstimate, T::kSession}));
  EXPECT_EQ(topic_set(options(TransportRole::kOperator)), (std::set<T>{T::kStatus, T::kCommand, T::kAck}));

  TransportOptions server = options(TransportRole::kServer);
  server.batch = true;
  server.hot_standby = true;
  server.regions = 2;
  EXPECT_EQ(topic_set(server).size(), kTopicCount);  // every option on: every topic
  TransportOptions client = options(TransportRole::kClient);
  client.batch = true;
  EXPECT_EQ(topic_set(client),
            (std::set<T>{T::kAttitude, T::kEstimate, T::kSession, T::kAttitudeBatch, T::kEstimateBatch}));
}

TEST(TopicPlan, EveryReaderHasACompatibleWriter) {
  for (const PlanRow& r : plan()) {
    if (r.dir != Direction::kRead) continue;
    bool found = false;
    for (const PlanRow& w : plan())
      if (w.dir == Direction::kWrite && w.topic == r.topic &&
          (w.qos.transient_local || !r.qos.transient_local))
        found = true;
    EXPECT_TRUE(found) << topic_info(r.topic).name << " read by role " << static_cast<int>(r.role);
  }
}

TEST(TopicPlan, EveryRoleWaitsForAMatch) {
  for (TransportRole role : {TransportRole::kServer, TransportRole::kClient, TransportRole::kOperator}) {
    bool any = false;
    for (const PlanRow& row : plan_for(options(role))) any = any || row.must_match;
    EXPECT_TRUE(any) << static_cast<int>(role);
  }
}

TEST(TopicPlan, DepthsComeFromTheOptions) {
  TransportOptions o;
  o.history_depth = 700;
  o.control_depth = 9;
  o.batch_depth = 33;
  EXPECT_EQ(depth_of(Depth::kHistory, o), 700);
  EXPECT_EQ(depth_of(Depth::kEstimateWriter, o), 700);  // estimate_depth 0: the history depth
  o.estimate_depth = 50;
  EXPECT_EQ(depth_of(Depth::kEstimateWriter, o), 50);
  EXPECT_EQ(depth_of(Depth::kControl, o), 9);
  EXPECT_EQ(depth_of(Depth::kBatch, o), 33);
  EXPECT_EQ(depth_of(Depth::kOne, o), 1);
}

TEST(EndpointFactory, ByVendorNameOrNullForAnUnknownOne) {
  TransportOptions o;
  EXPECT_NE(make_server_endpoint("fastdds", o), nullptr);  // made, not started: no DDS entity yet
  EXPECT_NE(make_vehicle_endpoint("cyclone", o), nullptr);
  EXPECT_NE(make_operator_endpoint("cyclonedds", o), nullptr);
  EXPECT_EQ(make_server_endpoint("opendds", o), nullptr);
  EXPECT_EQ(make_vehicle_endpoint("", o), nullptr);
}

}  // namespace
}  // namespace terraloc::wire
