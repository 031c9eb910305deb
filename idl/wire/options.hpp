// What every wire endpoint is configured with: the vendor, the domain, the
// role, depths and limits, security, sharding and fleet batches. Validated
// once (IsValid) before any DDS entity exists.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"
#include "wire/security.hpp"
#include "wire/messages.hpp"

namespace terraloc::wire {

enum class DdsVendor { kCyclone, kFastDds };
std::optional<DdsVendor> parse_vendor(std::string_view s);  ///< "cyclone" | "fastdds"
std::string_view to_string(DdsVendor v);

/// Server: reads samples + session control, writes estimates.
/// Client (a vehicle or fleet gateway, VehicleEndpoint): writes samples +
/// session control, reads estimates.
/// Operator: writes commands, reads session status + command acks (the
/// server additionally reads commands and writes status + acks).
enum class TransportRole { kServer, kClient, kOperator };

/// DDS partition of region r's attitude and session-control traffic.
std::string region_partition(std::uint32_t region);

/// A DDS participant's GUID prefix (RTPS: the same on both vendors).
using GuidPrefix = std::array<std::uint8_t, 12>;
/// DDS partition of the answers to one participant's vehicles:
/// "terraloc.answers." + the prefix in hex (docs/SERVICE.md, "Answer routing").
std::string answer_partition(const GuidPrefix& participant);

struct TransportOptions {
  DdsVendor vendor = DdsVendor::kCyclone;
  TransportRole role = TransportRole::kServer;  ///< set by make_server/vehicle/operator_endpoint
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
  /// Answer routing (docs/SERVICE.md): the server writes the estimates of a
  /// vehicle into answer_partition() of the participant that sends its
  /// samples, through one estimate writer per participant, once that
  /// participant's reader has matched it (until then, and for peers that do
  /// not route, in the default partition); a client reads the default
  /// partition and its own. So a participant receives its own vehicles'
  /// answers only. Off with DDS Security (the permissions grant no partitions).
  bool route_answers = true;

  /// The estimate writer's depth: estimate_depth, or for 0 history_depth
  /// (1000). A keep-last writer drops a vehicle's oldest unacknowledged answer
  /// once `depth` are outstanding: a burst of more answers than the depth
  /// before the reader acknowledges loses answers (seen at 100 with a burst of
  /// 400 samples from a Fast DDS client, reliability.bad_input). Cyclone gives
  /// every registered instance of a keep-last writer an index of `depth`
  /// 8-byte slots (8 kB at 1000): release() frees it for idle and ended
  /// sessions. Measured: docs/PERFORMANCE.md, "Memory per idle session".
  std::int32_t estimate_writer_depth() const { return estimate_depth > 0 ? estimate_depth : history_depth; }

  Status IsValid() const;
};

}  // namespace terraloc::wire
