// The wire as the service, the client library and operator tools see it: one
// endpoint per role (server, vehicle, operator), each an interface with one
// implementation per DDS vendor, made by the factories below. Handlers get
// plain messages (wire/messages.hpp); IDL types stay inside the wire layer.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"
#include "wire/messages.hpp"
#include "wire/options.hpp"
#include "wire/security.hpp"
#include "wire/topic_plan.hpp"

namespace terraloc::wire {

/// Handlers of every message that can arrive. A role's interface exposes
/// setters for its own; the rest stay empty.
struct Handlers {
  std::function<void(std::vector<SampleMsg>&)> samples;
  std::function<void(std::vector<ControlMsg>&)> controls;
  std::function<void(std::vector<EstimateMsg>&)> estimates;
  std::function<void(std::vector<CommandMsg>&)> commands;
  std::function<void(std::vector<SessionStatusMsg>&)> statuses;
  std::function<void(std::vector<CommandAck>&)> acks;
  std::function<void(std::vector<HeartbeatMsg>&)> heartbeats;
  std::function<void(std::vector<HandOverMsg>&)> handovers;
  std::function<void(std::vector<ShardHeartbeatMsg>&)> shard_heartbeats;
  /// One line about a malformed fleet batch (already counted in batch_stats()).
  std::function<void(const std::string&)> batch_error;
};

/// Fleet-batch counters since start (all zero without TransportOptions::batch).
struct BatchStats {
  std::uint64_t batches_in = 0,
                batch_samples_in = 0;  ///< AttitudeBatch read (server) / EstimateBatch for us (client)
  std::uint64_t batches_out = 0, batch_samples_out = 0;  ///< batches written
  std::uint64_t batches_malformed = 0;                   ///< empty source or no samples: ignored
  std::uint64_t batch_write_failures = 0;
};

/// Answer routing (server, TransportOptions::route_answers): participants
/// sending vehicles' samples, those answered through their own partition's
/// writer (the others still in the default partition), vehicles routed.
struct AnswerRouteStats {
  std::size_t participants = 0, routed = 0, vehicles = 0;
  std::uint64_t swept = 0;  ///< routes deleted since start (no vehicle used them any more)
};

/// What every role's endpoint does: start, match, stop.
class Endpoint {
 public:
  virtual ~Endpoint() = default;

  /// Creates the participant, the role's topics, readers and writers
  /// (wire/topic_plan.hpp), and the receive thread. Handlers are set before.
  /// The reason on failure.
  virtual Status start() = 0;
  /// True once every writer of the role that must match has a matched
  /// reader, and every such reader a matched writer.
  virtual bool all_matched() const = 0;
  /// Polls all_matched() until `timeout`.
  bool wait_matched(std::chrono::milliseconds timeout);
  /// Stops the receive thread and deletes every DDS entity. Idempotent.
  virtual void stop() = 0;

 protected:
  Handlers handlers_;  ///< run on the receive thread with a batch; set before start()
};

/// The service: reads samples, session control and operator commands; writes
/// estimates, session status and command acknowledgements; with hot standby
/// and sharding also the servers' own topics.
class ServerEndpoint : public Endpoint {
 public:
  using SampleHandler = std::function<void(std::vector<SampleMsg>&)>;
  using ControlHandler = std::function<void(std::vector<ControlMsg>&)>;
  using EstimateHandler = std::function<void(std::vector<EstimateMsg>&)>;
  using CommandHandler = std::function<void(std::vector<CommandMsg>&)>;
  using StatusHandler = std::function<void(std::vector<SessionStatusMsg>&)>;
  using HeartbeatHandler = std::function<void(std::vector<HeartbeatMsg>&)>;
  using HandOverHandler = std::function<void(std::vector<HandOverMsg>&)>;
  using ShardHeartbeatHandler = std::function<void(std::vector<ShardHeartbeatMsg>&)>;
  using BatchErrorHandler = std::function<void(const std::string&)>;
  using BatchStats = wire::BatchStats;

  void set_sample_handler(SampleHandler h) { handlers_.samples = std::move(h); }
  void set_control_handler(ControlHandler h) { handlers_.controls = std::move(h); }
  void set_command_handler(CommandHandler h) { handlers_.commands = std::move(h); }
  /// Hot standby: estimates other servers wrote (what the active one delivered).
  void set_estimate_handler(EstimateHandler h) { handlers_.estimates = std::move(h); }
  /// Hot standby: the other servers' heartbeats.
  void set_heartbeat_handler(HeartbeatHandler h) { handlers_.heartbeats = std::move(h); }
  /// Sharded: sessions handed over, the servers' ownership records, and the
  /// last status of every session (for takeovers).
  void set_handover_handler(HandOverHandler h) { handlers_.handovers = std::move(h); }
  void set_shard_heartbeat_handler(ShardHeartbeatHandler h) { handlers_.shard_heartbeats = std::move(h); }
  void set_status_handler(StatusHandler h) { handlers_.statuses = std::move(h); }
  void set_batch_error_handler(BatchErrorHandler h) { handlers_.batch_error = std::move(h); }

  /// Thread-safe writes; false if the message exceeds an IDL bound, the
  /// options give no such writer (heartbeats without hot standby, hand-overs
  /// unsharded), or the write failed. An answer to a batched sample
  /// (source != kNoBatchSource) joins the calling thread's EstimateBatch.
  virtual bool publish(const EstimateMsg& m) = 0;
  virtual bool publish(const SessionStatusMsg& m) = 0;
  virtual bool publish(const CommandAck& m) = 0;
  virtual bool publish(const HeartbeatMsg& m) = 0;
  virtual bool publish(const HandOverMsg& m) = 0;
  virtual bool publish(const ShardHeartbeatMsg& m) = 0;
  /// Sharded: forwards a sample into region r's partition.
  virtual bool publish_to(std::uint32_t region, const SampleMsg& m) = 0;

  /// The estimate writer will write nothing for this vehicle for a while (an
  /// idle or ended session). Cyclone unregisters its instance and so frees
  /// the writer's keep-last index of `depth` slots and the key map entry
  /// (dds_whc.c); answers not yet acknowledged stay queued and are still
  /// delivered; readers see the instance "no writers" (not a data sample)
  /// until the next estimate registers it again; no dispose. Fast DDS 2.9:
  /// false, not released (measured: an unregister freed nothing there and
  /// cost memory). Thread-safe; false if not released.
  virtual bool release(const std::string& vehicle_id) = 0;

  /// Sends what the vendor's write batching holds back (Cyclone
  /// `<Internal><WriteBatch>true</WriteBatch></Internal>`: many samples per
  /// datagram until flushed) and the calling thread's pending
  /// EstimateBatches. Thread-safe; cheap when nothing is pending.
  virtual void flush() = 0;

  /// Sharded: also listen to these regions' partitions from now on (new
  /// readers; call from one thread, not from a handler). The reason on failure.
  virtual Status add_regions(const std::vector<std::uint32_t>& regions) = 0;

  virtual BatchStats batch_stats() const = 0;
  virtual AnswerRouteStats route_stats() const = 0;
};

/// A vehicle, or a fleet gateway for many: writes samples and session
/// control (one writer per region partition when sharded), reads the answers.
class VehicleEndpoint : public Endpoint {
 public:
  using EstimateHandler = std::function<void(std::vector<EstimateMsg>&)>;

  /// Answers and session events (all vehicles; filter by id).
  void set_estimate_handler(EstimateHandler h) { handlers_.estimates = std::move(h); }

  /// Sharded: into region r's partition (r < regions); unsharded: r is
  /// ignored. With fleet batches a sample joins the pending AttitudeBatch of
  /// its region (written at kBatchWriteSamples or by flush()). Thread-safe;
  /// false if out of bounds or the write failed.
  virtual bool publish_to(std::uint32_t region, const SampleMsg& m) = 0;
  virtual bool publish_to(std::uint32_t region, const ControlMsg& m) = 0;
  bool publish(const SampleMsg& m) { return publish_to(0, m); }
  bool publish(const ControlMsg& m) { return publish_to(0, m); }

  /// Sends what the vendor's write batching holds back and every region's
  /// pending AttitudeBatch.
  virtual void flush() = 0;

  virtual BatchStats batch_stats() const = 0;
};

/// An operator tool: writes commands, reads acknowledgements and session status.
class OperatorEndpoint : public Endpoint {
 public:
  using StatusHandler = std::function<void(std::vector<SessionStatusMsg>&)>;
  using AckHandler = std::function<void(std::vector<CommandAck>&)>;

  void set_status_handler(StatusHandler h) { handlers_.statuses = std::move(h); }
  void set_ack_handler(AckHandler h) { handlers_.acks = std::move(h); }

  /// Thread-safe; false if out of bounds or the write failed.
  virtual bool publish(const CommandMsg& m) = 0;
};

/// The endpoint of `opts.vendor` for the role (opts.role is set to it), not
/// started. The vendor comes from its name with parse_vendor().
std::unique_ptr<ServerEndpoint> make_server_endpoint(TransportOptions opts);
std::unique_ptr<VehicleEndpoint> make_vehicle_endpoint(TransportOptions opts);
std::unique_ptr<OperatorEndpoint> make_operator_endpoint(TransportOptions opts);
/// The same by vendor name ("cyclone" | "fastdds", see parse_vendor), which
/// overrides opts.vendor; null for an unknown name.
std::unique_ptr<ServerEndpoint> make_server_endpoint(std::string_view vendor, TransportOptions opts);
std::unique_ptr<VehicleEndpoint> make_vehicle_endpoint(std::string_view vendor, TransportOptions opts);
std::unique_ptr<OperatorEndpoint> make_operator_endpoint(std::string_view vendor, TransportOptions opts);

}  // namespace terraloc::wire
