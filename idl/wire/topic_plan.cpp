// The plan table: who reads and writes what (topic_plan.hpp).
#include "wire/topic_plan.hpp"

#include <algorithm>

#include "wire/batching.hpp"

namespace terraloc::wire {
namespace {

constexpr TransportRole kServer = TransportRole::kServer;
constexpr TransportRole kClient = TransportRole::kClient;
constexpr TransportRole kOperator = TransportRole::kOperator;
constexpr Direction kR = Direction::kRead;
constexpr Direction kW = Direction::kWrite;

QosProfile q(Depth d) { return QosProfile{d, false, 0, true, false}; }
QosProfile durable(Depth d) { return QosProfile{d, true, 0, true, false}; }
QosProfile others(Depth d) { return QosProfile{d, false, 0, true, true}; }
QosProfile instances(Depth d, std::int32_t n) { return QosProfile{d, false, n, true, false}; }
/// Unregistering an instance leaves it alive (release()).
QosProfile kept(Depth d) { return QosProfile{d, false, 0, false, false}; }

std::vector<PlanRow> make_plan() {
  // clang-format off
  return {
      // role      topic                     dir when                    qos                                         per_region high_rate must_match
      // Server: samples and session control in (per region partition when sharded), answers out.
      {kServer,   TopicId::kSession,        kR, When::kUnsharded,       q(Depth::kControl),                         false,     false,    false},
      {kServer,   TopicId::kSession,        kR, When::kSharded,         q(Depth::kControl),                         true,      false,    false},
      {kServer,   TopicId::kAttitude,       kR, When::kUnsharded,       q(Depth::kHistory),                         false,     false,    false},
      {kServer,   TopicId::kAttitude,       kR, When::kSharded,         q(Depth::kHistory),                         true,      false,    false},
      {kServer,   TopicId::kAttitude,       kW, When::kSharded,         q(Depth::kHistory),                         true,      true,     false},  // forwarding
      {kServer,   TopicId::kAttitudeBatch,  kR, When::kUnshardedBatch,  q(Depth::kBatch),                           false,     false,    false},
      {kServer,   TopicId::kAttitudeBatch,  kR, When::kShardedBatch,    q(Depth::kBatch),                           true,      false,    false},
      {kServer,   TopicId::kEstimate,       kW, When::kAlways,          kept(Depth::kEstimateWriter),               false,     true,     true},
      {kServer,   TopicId::kEstimateBatch,  kW, When::kBatch,           instances(Depth::kBatch, kMaxBatchSources), false,     true,     false},
      // Server: sharding.
      {kServer,   TopicId::kHandOver,       kW, When::kSharded,         q(Depth::kControl),                         false,     false,    false},
      {kServer,   TopicId::kHandOver,       kR, When::kSharded,         q(Depth::kControl),                         false,     false,    false},
      {kServer,   TopicId::kShardHeartbeat, kW, When::kSharded,         q(Depth::kOne),                             false,     false,    false},
      {kServer,   TopicId::kShardHeartbeat, kR, When::kSharded,         q(Depth::kOne),                             false,     false,    false},
      {kServer,   TopicId::kStatus,         kR, When::kSharded,         durable(Depth::kOne),                       false,     false,    false},  // for takeovers
      // Server: operators.
      {kServer,   TopicId::kCommand,        kR, When::kAlways,          durable(Depth::kControl),                   false,     false,    false},
      {kServer,   TopicId::kAck,            kW, When::kAlways,          durable(Depth::kControl),                   false,     false,    false},
      {kServer,   TopicId::kStatus,         kW, When::kAlways,          durable(Depth::kOne),                       false,     false,    false},
      // Server: hot standby (the other servers' heartbeats and what they delivered).
      {kServer,   TopicId::kHeartbeat,      kW, When::kHotStandby,      q(Depth::kOne),                             false,     false,    false},
      {kServer,   TopicId::kHeartbeat,      kR, When::kHotStandby,      others(Depth::kOne),                        false,     false,    false},
      {kServer,   TopicId::kEstimate,       kR, When::kHotStandby,      others(Depth::kHistory),                    false,     false,    false},
      {kServer,   TopicId::kEstimateBatch,  kR, When::kHotStandbyBatch, others(Depth::kBatch),                      false,     false,    false},

      // Vehicle client: samples and session control out (per region), answers in.
      {kClient,   TopicId::kAttitude,       kW, When::kAlways,          q(Depth::kHistory),                         true,      true,     true},
      {kClient,   TopicId::kSession,        kW, When::kAlways,          q(Depth::kControl),                         true,      false,    true},
      {kClient,   TopicId::kAttitudeBatch,  kW, When::kBatch,           instances(Depth::kBatch, 1),                true,      true,     true},
      {kClient,   TopicId::kEstimate,       kR, When::kAlways,          q(Depth::kHistory),                         false,     false,    true},
      {kClient,   TopicId::kEstimateBatch,  kR, When::kBatch,           q(Depth::kBatch),                           false,     false,    true},

      // Operator: commands out, acknowledgements and session status in.
      {kOperator, TopicId::kCommand,        kW, When::kAlways,          durable(Depth::kControl),                   false,     false,    true},
      {kOperator, TopicId::kAck,            kR, When::kAlways,          durable(Depth::kControl),                   false,     false,    true},
      {kOperator, TopicId::kStatus,         kR, When::kAlways,          durable(Depth::kOne),                       false,     false,    false},
  };
  // clang-format on
}

}  // namespace

const std::vector<PlanRow>& plan() {
  static const std::vector<PlanRow> rows = make_plan();
  return rows;
}

bool applies(When w, const TransportOptions& o) {
  const bool sharded = o.regions > 0;
  switch (w) {
    case When::kAlways:
      return true;
    case When::kUnsharded:
      return !sharded;
    case When::kSharded:
      return sharded;
    case When::kBatch:
      return o.batch;
    case When::kUnshardedBatch:
      return o.batch && !sharded;
    case When::kShardedBatch:
      return o.batch && sharded;
    case When::kHotStandby:
      return o.hot_standby;
    case When::kHotStandbyBatch:
      return o.hot_standby && o.batch;
  }
  return false;
}

std::vector<PlanRow> plan_for(const TransportOptions& o) {
  std::vector<PlanRow> rows;
  for (const PlanRow& r : plan())
    if (r.role == o.role && applies(r.when, o)) rows.push_back(r);
  return rows;
}

std::vector<TopicId> topics_for(const TransportOptions& o) {
  std::vector<TopicId> topics;
  for (const PlanRow& r : plan_for(o))
    if (std::find(topics.begin(), topics.end(), r.topic) == topics.end()) topics.push_back(r.topic);
  std::sort(topics.begin(), topics.end());
  return topics;
}

std::int32_t depth_of(Depth d, const TransportOptions& o) {
  switch (d) {
    case Depth::kHistory:
      return o.history_depth;
    case Depth::kEstimateWriter:
      return o.estimate_writer_depth();
    case Depth::kControl:
      return o.control_depth;
    case Depth::kBatch:
      return o.batch_depth;
    case Depth::kOne:
      return 1;
  }
  return 1;
}

}  // namespace terraloc::wire
