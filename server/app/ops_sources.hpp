// What the operator HTTP endpoint serves, assembled from narrow views of the
// running server: the Prometheus text, the sessions and server documents.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/proc_stats.hpp"
#include "ops/ops_http.hpp"
#include "ops/ops_json.hpp"
#include "session/metrics.hpp"
#include "session/session_manager.hpp"
#include "state/checkpointer.hpp"

namespace terraloc::service {

/// Fleet-batch counters of the transport (ServerEndpoint::BatchStats' figures).
struct FleetBatchCounters {
  std::uint64_t batches_in = 0, batch_samples_in = 0, batches_out = 0, batch_samples_out = 0;
  std::uint64_t batches_malformed = 0, batch_write_failures = 0;
};

/// Answer routing figures of the transport (wire::AnswerRouteStats).
struct AnswerRouteCounters {
  std::size_t participants = 0, routed = 0, vehicles = 0;
  std::uint64_t swept = 0;
};

/// Hot-standby figures (failover controller and estimate gate).
struct HaCounters {
  bool active = true;
  std::uint64_t takeovers = 0, stand_downs = 0, replayed = 0;
  std::size_t live_peers = 0;  ///< peers heard within ha.takeover_after_s
};

/// Fixed facts of this server for /api/server.
struct OpsIdentity {
  std::string server_id, version = "0.1.0", vendor, map;
  std::uint32_t domain = 0;
  std::size_t map_segments = 0;
  double map_length_m = 0.0;
  bool ha_enabled = false;
  std::string ha_role;
  std::int32_t ha_priority = 0;
  std::string state_db;
};

/// The views the documents are made of. Optional parts are left empty when
/// the feature is off (they then add nothing); the others must be set.
struct OpsInputs {
  std::function<bool()> ready;
  std::function<MetricsSnapshot()> counters;  ///< ServerMetrics::snapshot
  std::function<SessionManagerSummary()> summary;
  std::function<std::vector<SessionInfo>()> sessions;
  std::function<std::optional<SessionInfo>(const std::string&)> session;
  std::function<double()> uptime_s;
  std::function<std::vector<std::uint32_t>()> regions_served;  ///< sharded only
  std::function<FleetBatchCounters()> batches;                 ///< dds.batch only
  std::function<CheckpointStats()> checkpoints;                ///< with a state database only
  std::function<HaCounters()> ha;                              ///< hot standby only
  std::function<AnswerRouteCounters()> routes;                 ///< dds.route_answers only
  std::function<std::optional<ProcSample>()> process = [] { return read_proc(); };
};

/// One metrics snapshot: the counters, the manager's drops and (when on)
/// shard, batch and checkpoint figures, sessions per status, process and uptime.
MetricsSnapshot assemble_metrics(const OpsInputs& in);

/// The Prometheus text: assemble_metrics() formatted, plus the hot-standby lines.
std::string metrics_text(const OpsInputs& in);

/// The /api/server document's content now.
ServerInfo server_info(const OpsInputs& in, const OpsIdentity& id);

/// The endpoint's sources over `in` (`map_doc`: the map document, made once).
OpsSources make_ops_sources(OpsInputs in, OpsIdentity id, std::string map_doc);

}  // namespace terraloc::service
