// Metrics and documents of the operator endpoint from the server's views.
#include "app/ops_sources.hpp"

#include <memory>
#include <utility>

#include "ha/hot_standby.hpp"
#include "ops/ops_json.hpp"

namespace terraloc::service {

MetricsSnapshot assemble_metrics(const OpsInputs& in) {
  MetricsSnapshot m = in.counters();
  const SessionManagerSummary sum = in.summary();
  m.dropped_queue_full = sum.dropped_queue_full;
  m.dropped_bad_id = sum.dropped_bad_id;
  m.dropped_no_session = sum.dropped_no_session;
  if (in.regions_served) {
    m.sharded = true;
    m.handovers_out = sum.handovers_out;
    m.handovers_in = sum.handovers_in;
    m.handover_failures = sum.handover_failures;
    m.forwarded = sum.forwarded;
    m.dropped_duplicate = sum.dropped_duplicate;
    m.resumed = sum.resumed;
    m.regions_served = in.regions_served();
  }
  if (in.batches) {
    const FleetBatchCounters b = in.batches();
    m.batch = true;
    m.attitude_batches = b.batches_in;
    m.attitude_batch_samples = b.batch_samples_in;
    m.estimate_batches = b.batches_out;
    m.estimate_batch_answers = b.batch_samples_out;
    m.batches_malformed = b.batches_malformed;
    m.batch_write_failures = b.batch_write_failures;
  }
  m.sessions_restored = sum.sessions_restored;
  m.estimates_released = sum.estimates_released;
  if (in.checkpoints) {
    const CheckpointStats cs = in.checkpoints();
    m.checkpoints = cs.transactions;
    m.checkpoint_failures = cs.failures;
    m.checkpoint_sessions = cs.sessions_written;
    m.checkpoint_last_s = cs.last_write_s;
  }
  for (const SessionInfo& i : in.sessions())
    if (i.status < m.sessions_by_status.size()) m.sessions_by_status[i.status]++;
  if (in.process)
    if (const auto p = in.process()) {
      m.process_cpu_seconds = p->cpu_s;
      m.process_resident_bytes = p->rss_kb * 1024.0;
    }
  m.uptime_s = in.uptime_s();
  return m;
}

std::string metrics_text(const OpsInputs& in) {
  std::string text = format_prometheus(assemble_metrics(in));
  if (in.ha) {
    const HaCounters h = in.ha();
    text += format_ha_prometheus(h.active, h.takeovers, h.stand_downs, h.replayed, h.live_peers);
  }
  if (in.routes) {
    const AnswerRouteCounters r = in.routes();
    text += "# HELP terraloc_answer_routes Participants sending vehicles' samples to this server (answer routing).\n"
            "# TYPE terraloc_answer_routes gauge\nterraloc_answer_routes " +
            std::to_string(r.participants) +
            "\n# HELP terraloc_answer_routes_matched Of those, answered in their own answer partition (the others "
            "in the default partition, read by every participant).\n"
            "# TYPE terraloc_answer_routes_matched gauge\nterraloc_answer_routes_matched " +
            std::to_string(r.routed) +
            "\n# HELP terraloc_answer_routes_swept_total Routes deleted with their writers after their vehicles' "
            "sessions ended or went idle.\n"
            "# TYPE terraloc_answer_routes_swept_total counter\nterraloc_answer_routes_swept_total " +
            std::to_string(r.swept) + "\n";
  }
  return text;
}

ServerInfo server_info(const OpsInputs& in, const OpsIdentity& id) {
  ServerInfo i;
  i.server_id = id.server_id;
  i.version = id.version;
  i.vendor = id.vendor;
  i.domain = id.domain;
  i.map = id.map;
  i.map_segments = id.map_segments;
  i.map_length_m = id.map_length_m;
  i.uptime_s = in.uptime_s();
  i.sessions = in.sessions().size();
  i.ha_enabled = id.ha_enabled;
  i.ha_active = true;
  if (in.ha) {
    const HaCounters h = in.ha();
    i.ha_active = h.active;
    i.ha_role = id.ha_role;
    i.ha_priority = id.ha_priority;
    i.ha_takeovers = h.takeovers;
  }
  i.state_db = id.state_db;
  const SessionManagerSummary sum = in.summary();
  i.sessions_restored = sum.sessions_restored;
  i.sessions_opened = sum.sessions_opened;
  return i;
}

OpsSources make_ops_sources(OpsInputs inputs, OpsIdentity identity, std::string map_doc) {
  // Shared by every source (the endpoint copies them onto its threads).
  auto in = std::make_shared<const OpsInputs>(std::move(inputs));
  auto id = std::make_shared<const OpsIdentity>(std::move(identity));
  auto map = std::make_shared<const std::string>(std::move(map_doc));
  OpsSources src;
  src.ready = [in] { return in->ready(); };
  src.metrics_text = [in] { return metrics_text(*in); };
  src.sessions_json = [in, id] { return sessions_json(in->sessions(), id->server_id); };
  src.session_json = [in, id](const std::string& vehicle) -> std::optional<std::string> {
    auto s = in->session(vehicle);
    if (!s) return std::nullopt;
    return session_json(*s, id->server_id, true);
  };
  src.map_json = [map] { return *map; };
  src.server_json = [in, id] { return server_info_json(server_info(*in, *id)); };
  return src;
}

}  // namespace terraloc::service
