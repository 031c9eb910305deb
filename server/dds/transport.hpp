// The one interface the service and the client library see of DDS: start,
// handlers for what arrives, publish what leaves, stop. One implementation
// per vendor (cyclone_transport, fastdds_transport) converts IDL types to the
// plain messages of session/messages.hpp at the edge.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dds/security.hpp"
#include "session/messages.hpp"

namespace terraloc::service {

enum class DdsVendor { kCyclone, kFastDds };
std::optional<DdsVendor> parse_vendor(std::string_view s);  ///< "cyclone" | "fastdds"
std::string_view to_string(DdsVendor v);

/// Server: reads samples + session control, writes estimates.
/// Client: writes samples + session control, reads estimates.
/// Operator: writes commands, reads session status + command acks (the
/// server additionally reads commands and writes status + acks).
enum class TransportRole { kServer, kClient, kOperator };

/// Topic names (identical for both vendors).
inline constexpr const char* kAttitudeTopic = "terraloc_attitude";
inline constexpr const char* kEstimateTopic = "terraloc_estimate";
inline constexpr const char* kSessionTopic = "terraloc_session";
inline constexpr const char* kStatusTopic = "terraloc_session_status";
inline constexpr const char* kCommandTopic = "terraloc_command";
inline constexpr const char* kAckTopic = "terraloc_command_ack";
inline constexpr const char* kHeartbeatTopic = "terraloc_server_heartbeat";
inline constexpr const char* kHandOverTopic = "terraloc_handover";   ///< sharded servers only
inline constexpr const char* kShardHeartbeatTopic = "terraloc_server";    ///< sharded servers only
/// Fleet batches (TransportOptions::batch): many vehicles' samples / answers per DDS sample.
inline constexpr const char* kAttitudeBatchTopic = "terraloc_attitude_batch";
inline constexpr const char* kEstimateBatchTopic = "terraloc_estimate_batch";

/// DDS partition of region r's attitude and session-control traffic.
std::string region_partition(std::uint32_t region);

struct TransportOptions {
  DdsVendor vendor = DdsVendor::kCyclone;
  TransportRole role = TransportRole::kServer;
  std::uint32_t domain = 0;
  /// Keep-last depth per vehicle for attitude samples (writers and readers)
  /// and for estimate readers: 10 s at 100 Hz.
  std::int32_t history_depth = 1000;
  /// Keep-last depth per vehicle of the server's estimate writer: the answers
  /// it keeps for retransmission. 0: the vendor default (estimate_writer_depth).
  std::int32_t estimate_depth = 0;
  std::int32_t control_depth = 16;               ///< keep-last depth per vehicle, session topic
  std::int32_t writer_max_instances = 500;       ///< finite on writers (Fast DDS fails writes at -1)
  std::size_t take_batch = 512;                  ///< samples per take
  /// After a wake-up for new data, wait this long before taking, so that one
  /// take (and one hand-off to the workers) carries more samples at high
  /// rates. Adds up to this much latency. 0: take at once.
  std::chrono::microseconds receive_coalesce{0};
  std::chrono::milliseconds max_blocking{1000};  ///< reliable write blocking limit
  SecurityFiles security;                        ///< DDS Security documents; all empty: unsecured
  /// Server role in a hot-standby group: also reads and writes heartbeats and
  /// reads the estimate topic (what the active server already delivered).
  bool hot_standby = false;
  /// Participant lease announced to the others [s] (0: vendor default, 10 s
  /// Cyclone / 20 s Fast DDS). Until a killed process's lease expires, the
  /// peers' reliable writers keep its readers matched and hold unacknowledged
  /// samples for them.
  double lease_duration_s = 0.0;
  /// Sharding: 0 = unsharded (default partition). K > 0: attitude and
  /// session control travel in partition region_partition(r), r < K; every
  /// other topic stays in the default partition. Clients and servers get one
  /// attitude (clients: and control) writer per region.
  std::uint32_t regions = 0;
  /// Server, sharded: the regions its attitude/session readers listen to at start.
  std::vector<std::uint32_t> subscribe_regions;
  /// Fleet batches (docs/SERVICE.md, "Fleet batches"). Client: publish()
  /// appends the sample to the pending AttitudeBatch, flush() (or
  /// kBatchWriteSamples pending) writes it; answers arrive as EstimateBatch
  /// samples addressed to batch_source. Server: also reads AttitudeBatch and
  /// writes the answers to batched samples as EstimateBatch, one per source
  /// per flush() of the writing thread; a hot-standby server also reads the
  /// other servers' EstimateBatches. Not with DDS Security (permissions
  /// grant topics per vehicle identity) or sharding.
  bool batch = false;
  /// Client with batch: this connection's AttitudeBatch.source_id (1..64
  /// characters, unique among the clients of a domain).
  std::string batch_source;
  /// Keep-last depth per source of the batch writers and readers.
  std::int32_t batch_depth = 2000;

  /// The estimate writer's depth: estimate_depth, or for 0 history_depth
  /// (1000). A keep-last writer drops a vehicle's oldest unacknowledged answer
  /// once `depth` are outstanding: a burst of more answers than the depth
  /// before the reader acknowledges loses answers (seen at 100 with a burst of
  /// 400 samples from a Fast DDS client, reliability.bad_input). Cyclone gives
  /// every registered instance of a keep-last writer an index of `depth`
  /// 8-byte slots (8 kB at 1000): release() frees it for idle and ended
  /// sessions. Measured: docs/PERFORMANCE.md, "Memory per idle session".
  std::int32_t estimate_writer_depth() const { return estimate_depth > 0 ? estimate_depth : history_depth; }

  bool IsValid(std::string* why) const;
};

class Transport {
 public:
  using SampleHandler = std::function<void(std::vector<SampleMsg>&)>;
  using ControlHandler = std::function<void(std::vector<ControlMsg>&)>;
  using EstimateHandler = std::function<void(std::vector<EstimateMsg>&)>;
  using CommandHandler = std::function<void(std::vector<CommandMsg>&)>;
  using StatusHandler = std::function<void(std::vector<SessionStatusMsg>&)>;
  using AckHandler = std::function<void(std::vector<CommandAck>&)>;
  using HeartbeatHandler = std::function<void(std::vector<HeartbeatMsg>&)>;
  using HandOverHandler = std::function<void(std::vector<HandOverMsg>&)>;
  using ShardHeartbeatHandler = std::function<void(std::vector<ShardHeartbeatMsg>&)>;
  /// One line about a malformed fleet batch (already counted in batch_stats()).
  using BatchErrorHandler = std::function<void(const std::string&)>;

  /// Fleet-batch counters since start (all zero without TransportOptions::batch).
  struct BatchStats {
    std::uint64_t batches_in = 0, batch_samples_in = 0;        ///< AttitudeBatch read (server) / EstimateBatch for us (client)
    std::uint64_t batches_out = 0, batch_samples_out = 0;      ///< batches written
    std::uint64_t batches_malformed = 0;                       ///< empty source or no samples: ignored
    std::uint64_t batch_write_failures = 0;
  };
  BatchStats batch_stats() const;

  virtual ~Transport() = default;

  /// Handlers run on the transport's receive thread with a batch; set before start().
  void set_sample_handler(SampleHandler h) { on_samples_ = std::move(h); }
  void set_control_handler(ControlHandler h) { on_controls_ = std::move(h); }
  void set_estimate_handler(EstimateHandler h) { on_estimates_ = std::move(h); }
  void set_command_handler(CommandHandler h) { on_commands_ = std::move(h); }
  void set_status_handler(StatusHandler h) { on_statuses_ = std::move(h); }
  void set_ack_handler(AckHandler h) { on_acks_ = std::move(h); }
  void set_heartbeat_handler(HeartbeatHandler h) { on_heartbeats_ = std::move(h); }
  void set_handover_handler(HandOverHandler h) { on_handovers_ = std::move(h); }
  void set_shard_heartbeat_handler(ShardHeartbeatHandler h) { on_shard_heartbeats_ = std::move(h); }
  void set_batch_error_handler(BatchErrorHandler h) { on_batch_error_ = std::move(h); }

  /// Creates the participant, topics, readers/writers of the role, and the
  /// receive thread. False with a reason on failure.
  virtual bool start(std::string* why) = 0;

  /// Thread-safe writes; false if the message exceeds an IDL bound, the role
  /// has no such writer, or the write failed.
  virtual bool publish(const EstimateMsg& m) = 0;
  virtual bool publish(const SampleMsg& m) = 0;
  virtual bool publish(const ControlMsg& m) = 0;
  virtual bool publish(const SessionStatusMsg& m) = 0;
  virtual bool publish(const CommandMsg& m) = 0;
  virtual bool publish(const CommandAck& m) = 0;
  virtual bool publish(const HeartbeatMsg& m) = 0;

  /// Server: the estimate writer will write nothing for this vehicle for a
  /// while (an idle or ended session). Cyclone unregisters its instance and
  /// so frees the writer's keep-last index of `depth` slots and the key map
  /// entry (dds_whc.c); answers not yet acknowledged stay queued and are
  /// still delivered; readers see the instance "no writers" (not a data
  /// sample) until the next estimate registers it again; no dispose. Fast DDS
  /// 2.9: false, not released (measured: an unregister freed nothing there and
  /// cost memory). Thread-safe; false if not released.
  virtual bool release(const std::string& vehicle_id) = 0;

  /// Sends what the vendor's write batching holds back (Cyclone
  /// `<Internal><WriteBatch>true</WriteBatch></Internal>`: many samples per
  /// datagram until flushed), and with fleet batches the pending batches:
  /// a client's AttitudeBatch of every region, a server's EstimateBatches of
  /// the calling thread. Thread-safe; cheap when nothing is pending.
  virtual void flush() {}
  /// Sharded: write into region r's partition (r < regions); unsharded: r is ignored.
  virtual bool publish_to(std::uint32_t region, const SampleMsg& m) = 0;
  virtual bool publish_to(std::uint32_t region, const ControlMsg& m) = 0;
  /// Sharded servers only.
  virtual bool publish(const HandOverMsg& m) = 0;
  virtual bool publish(const ShardHeartbeatMsg& m) = 0;
  /// Sharded server: also listen to these regions' partitions from now on
  /// (new readers; call from one thread, not from a handler).
  virtual bool add_regions(const std::vector<std::uint32_t>& regions, std::string* why) = 0;

  /// True once every writer of the role has a matched reader and every
  /// reader a matched writer (polls until `timeout`).
  bool wait_matched(std::chrono::milliseconds timeout);
  virtual bool all_matched() const = 0;

  /// Stops the receive thread and deletes every DDS entity. Idempotent.
  virtual void stop() = 0;

 protected:
  SampleHandler on_samples_;
  ControlHandler on_controls_;
  EstimateHandler on_estimates_;
  CommandHandler on_commands_;
  StatusHandler on_statuses_;
  AckHandler on_acks_;
  HeartbeatHandler on_heartbeats_;
  HandOverHandler on_handovers_;
  ShardHeartbeatHandler on_shard_heartbeats_;
  BatchErrorHandler on_batch_error_;
  /// Counters behind batch_stats(), bumped by the vendor implementations.
  struct AtomicBatchStats {
    std::atomic<std::uint64_t> batches_in{0}, batch_samples_in{0}, batches_out{0}, batch_samples_out{0},
        batches_malformed{0}, batch_write_failures{0};
  } batch_counters_;
  /// Counts a malformed batch and reports `what` to the batch error handler.
  void malformed_batch(const std::string& what);
  /// Counts one batch of `samples` written (ok) or a failed write; returns ok.
  bool count_batch_write(bool ok, std::size_t samples);
  /// Counts one arriving batch of `samples`.
  void count_batch_in(std::size_t samples);
  /// Server: true for a well-formed AttitudeBatch (counted); otherwise reports
  /// it malformed (empty source, no or too many samples) and returns false.
  bool accept_batch(std::string_view source, std::size_t samples, std::uint64_t seq);
};

/// The vendor's implementation for `opts` (not started).
std::unique_ptr<Transport> make_transport(const TransportOptions& opts);

}  // namespace terraloc::service
