// The topic and QoS plan of the wire, written once for both vendors: every
// topic (name, IDL type), and per role which topics it reads and writes with
// which QoS profile, under which options. The Cyclone and Fast DDS endpoints
// create exactly these entities (vendor QoS mapping in their own files), so
// the two vendors interoperate by construction.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "wire/options.hpp"

namespace terraloc::wire {

/// The topics (identical names and types for both vendors).
enum class TopicId : std::uint8_t {
  kAttitude,
  kEstimate,
  kSession,
  kStatus,
  kCommand,
  kAck,
  kHeartbeat,       ///< hot-standby servers only
  kHandOver,        ///< sharded servers only
  kShardHeartbeat,  ///< sharded servers only
  kAttitudeBatch,   ///< fleet batches (TransportOptions::batch)
  kEstimateBatch,   ///< fleet batches
  kCount
};
inline constexpr std::size_t kTopicCount = static_cast<std::size_t>(TopicId::kCount);

struct TopicInfo {
  TopicId id;
  const char* name;       ///< DDS topic name
  const char* type_name;  ///< IDL type (idl/terraloc.idl), the same in both vendors' discovery data
  bool large;             ///< batch types (~150 kB maximum): payloads sized per sample, not preallocated
};

inline constexpr std::array<TopicInfo, kTopicCount> kTopics = {{
    {TopicId::kAttitude, "terraloc_attitude", "terraloc::AttitudeSample", false},
    {TopicId::kEstimate, "terraloc_estimate", "terraloc::PositionEstimate", false},
    {TopicId::kSession, "terraloc_session", "terraloc::SessionControl", false},
    {TopicId::kStatus, "terraloc_session_status", "terraloc::SessionStatus", false},
    {TopicId::kCommand, "terraloc_command", "terraloc::SessionCommand", false},
    {TopicId::kAck, "terraloc_command_ack", "terraloc::CommandAck", false},
    {TopicId::kHeartbeat, "terraloc_server_heartbeat", "terraloc::ServerHeartbeat", false},
    {TopicId::kHandOver, "terraloc_handover", "terraloc::SessionHandOver", false},
    {TopicId::kShardHeartbeat, "terraloc_server", "terraloc::ShardHeartbeat", false},
    {TopicId::kAttitudeBatch, "terraloc_attitude_batch", "terraloc::AttitudeBatch", true},
    {TopicId::kEstimateBatch, "terraloc_estimate_batch", "terraloc::EstimateBatch", true},
}};
inline constexpr const TopicInfo& topic_info(TopicId t) { return kTopics[static_cast<std::size_t>(t)]; }

/// Topic names (kTopics), for code and tests that name one.
inline constexpr const char* kAttitudeTopic = topic_info(TopicId::kAttitude).name;
inline constexpr const char* kEstimateTopic = topic_info(TopicId::kEstimate).name;
inline constexpr const char* kSessionTopic = topic_info(TopicId::kSession).name;
inline constexpr const char* kStatusTopic = topic_info(TopicId::kStatus).name;
inline constexpr const char* kCommandTopic = topic_info(TopicId::kCommand).name;
inline constexpr const char* kAckTopic = topic_info(TopicId::kAck).name;
inline constexpr const char* kHeartbeatTopic = topic_info(TopicId::kHeartbeat).name;
inline constexpr const char* kHandOverTopic = topic_info(TopicId::kHandOver).name;
inline constexpr const char* kShardHeartbeatTopic = topic_info(TopicId::kShardHeartbeat).name;
inline constexpr const char* kAttitudeBatchTopic = topic_info(TopicId::kAttitudeBatch).name;
inline constexpr const char* kEstimateBatchTopic = topic_info(TopicId::kEstimateBatch).name;

enum class Direction : std::uint8_t { kRead, kWrite };

/// Keep-last depth of an endpoint, from TransportOptions.
enum class Depth : std::uint8_t {
  kHistory,         ///< history_depth (attitude; estimate readers)
  kEstimateWriter,  ///< estimate_writer_depth()
  kControl,         ///< control_depth (session control, commands, acks, hand-overs)
  kBatch,           ///< batch_depth
  kOne              ///< 1 (status, heartbeats)
};

/// When a plan row applies, given the options.
enum class When : std::uint8_t {
  kAlways,
  kUnsharded,        ///< regions == 0
  kSharded,          ///< regions > 0
  kBatch,            ///< batch
  kUnshardedBatch,   ///< batch, regions == 0
  kShardedBatch,     ///< batch, regions > 0
  kHotStandby,       ///< hot_standby
  kHotStandbyBatch,  ///< hot_standby and batch
};

/// The QoS profile of one reader or writer. Every endpoint is reliable
/// (max_blocking), keep-last, XCDR1, no data sharing; the vendor files map
/// the rest.
struct QosProfile {
  Depth depth = Depth::kHistory;
  /// Transient-local with a durability-service history of `depth` (operator
  /// topics: what was written before discovery finished is still delivered,
  /// cross-vendor first matches being asymmetric); otherwise volatile.
  bool transient_local = false;
  /// Writers: instances held (0: writer_max_instances).
  std::int32_t max_instances = 0;
  /// Writers: unregistering an instance disposes it (false for the estimate
  /// writer: release() unregisters idle vehicles without disposing them).
  bool autodispose = true;
  /// Readers: samples this participant wrote are not delivered (hot standby
  /// reads the other servers only).
  bool others_only = false;
};

/// One reader or writer of a role.
struct PlanRow {
  TransportRole role;
  TopicId topic;
  Direction dir;
  When when;
  QosProfile qos;
  /// Per region partition: writers one per region (a client without regions:
  /// one in the default partition), readers created per add_regions() call
  /// in the regions' partitions.
  bool per_region = false;
  /// Writers flushed by flush() (Cyclone write batching); the others send
  /// each sample at once.
  bool high_rate = false;
  /// Counts for all_matched(): the endpoint must have a match.
  bool must_match = false;
};

/// Every row of the plan (all roles, all options).
const std::vector<PlanRow>& plan();
/// The rows of `o.role` that apply with `o`.
std::vector<PlanRow> plan_for(const TransportOptions& o);
/// The topics a participant of `o.role` creates (with DDS Security only
/// those its permissions grant may be created): those of plan_for(o).
std::vector<TopicId> topics_for(const TransportOptions& o);
/// The keep-last depth `d` means under `o`.
std::int32_t depth_of(Depth d, const TransportOptions& o);
/// True when `w` holds under `o`.
bool applies(When w, const TransportOptions& o);

}  // namespace terraloc::wire
