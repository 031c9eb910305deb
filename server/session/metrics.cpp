// Implementation of the server counters and their Prometheus text format.
#include "session/metrics.hpp"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "track/terrain_tracker.hpp"

namespace terraloc::service {
namespace {

void header(std::ostringstream& os, const char* name, const char* type, const char* help) {
  os << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n';
}

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace

std::string_view to_string(MetricVerdict v) {
  switch (v) {
    case MetricVerdict::kAccepted:
      return "accepted";
    case MetricVerdict::kGated:
      return "gated";
    case MetricVerdict::kRejected:
      return "rejected";
    case MetricVerdict::kCount:
      break;
  }
  return "?";
}

std::string_view to_string(CommandRefusal r) {
  switch (r) {
    case CommandRefusal::kUnknownVehicle:
      return "unknown_vehicle";
    case CommandRefusal::kBadVehicleId:
      return "bad_vehicle_id";
    case CommandRefusal::kInvalidArgument:
      return "invalid_argument";
    case CommandRefusal::kCount:
      break;
  }
  return "?";
}

std::string_view to_string(GapPolicy g) {
  switch (g) {
    case GapPolicy::kBridged:
      return "bridged";
    case GapPolicy::kReinitialized:
      return "reinitialized";
    case GapPolicy::kCount:
      break;
  }
  return "?";
}

void ServerMetrics::observe_latency(double seconds) {
  std::size_t i = 0;
  while (i < kLatencyBucketsS.size() && seconds > kLatencyBucketsS[i]) ++i;
  buckets_[i].fetch_add(1, kRelaxed);
  const double ns = seconds > 0 ? seconds * 1e9 : 0.0;
  latency_sum_ns_.fetch_add(static_cast<std::uint64_t>(ns), kRelaxed);
}

MetricsSnapshot ServerMetrics::snapshot() const {
  MetricsSnapshot m;
  for (std::size_t i = 0; i < samples_.size(); ++i) m.samples[i] = samples_[i].load(kRelaxed);
  for (std::size_t i = 0; i < rejected_.size(); ++i) m.rejected[i] = rejected_[i].load(kRelaxed);
  for (std::size_t i = 0; i < opens_refused_.size(); ++i)
    m.opens_refused[i] = opens_refused_[i].load(kRelaxed);
  for (std::size_t i = 0; i < commands_refused_.size(); ++i)
    m.commands_refused[i] = commands_refused_[i].load(kRelaxed);
  for (std::size_t i = 0; i < gaps_.size(); ++i) m.gaps[i] = gaps_[i].load(kRelaxed);
  m.estimates_published = published_.load(kRelaxed);
  m.dds_write_failures = write_failures_.load(kRelaxed);
  m.fenced_estimates = fenced_.load(kRelaxed);
  for (std::size_t i = 0; i < buckets_.size(); ++i) m.latency_buckets[i] = buckets_[i].load(kRelaxed);
  m.latency_sum_s = static_cast<double>(latency_sum_ns_.load(kRelaxed)) * 1e-9;
  return m;
}

std::string format_prometheus(const MetricsSnapshot& m) {
  std::ostringstream os;
  header(os, "terraloc_samples_total", "counter", "Attitude samples processed, by verdict.");
  for (std::size_t i = 0; i < m.samples.size(); ++i)
    os << "terraloc_samples_total{verdict=\"" << to_string(static_cast<MetricVerdict>(i)) << "\"} "
       << m.samples[i] << '\n';
  header(os, "terraloc_samples_rejected_total", "counter", "Rejected attitude samples, by reason.");
  for (std::size_t i = 0; i < m.rejected.size(); ++i)
    os << "terraloc_samples_rejected_total{reason=\"" << to_string(static_cast<RejectReason>(i)) << "\"} "
       << m.rejected[i] << '\n';
  header(os, "terraloc_sample_gaps_total", "counter",
         "Gaps in sample time: bridged (predicted across) or reinitialized (longer than input.max_gap_s).");
  for (std::size_t i = 0; i < m.gaps.size(); ++i)
    os << "terraloc_sample_gaps_total{policy=\"" << to_string(static_cast<GapPolicy>(i)) << "\"} "
       << m.gaps[i] << '\n';
  header(os, "terraloc_opens_refused_total", "counter", "Session open messages refused, by reason.");
  for (std::size_t i = 0; i < m.opens_refused.size(); ++i)
    os << "terraloc_opens_refused_total{reason=\"" << to_string(static_cast<OpenRefusal>(i)) << "\"} "
       << m.opens_refused[i] << '\n';
  header(os, "terraloc_commands_refused_total", "counter", "Operator commands answered ok=false, by reason.");
  for (std::size_t i = 0; i < m.commands_refused.size(); ++i)
    os << "terraloc_commands_refused_total{reason=\"" << to_string(static_cast<CommandRefusal>(i)) << "\"} "
       << m.commands_refused[i] << '\n';
  header(os, "terraloc_messages_dropped_total", "counter",
         "Messages dropped without an answer: bad vehicle id, no session (open_on_first_sample off), queue "
         "full.");
  os << "terraloc_messages_dropped_total{reason=\"bad_vehicle_id\"} " << m.dropped_bad_id << '\n';
  os << "terraloc_messages_dropped_total{reason=\"no_session\"} " << m.dropped_no_session << '\n';
  os << "terraloc_messages_dropped_total{reason=\"queue_full\"} " << m.dropped_queue_full << '\n';
  header(os, "terraloc_estimates_published_total", "counter",
         "Position estimates and session events written.");
  os << "terraloc_estimates_published_total " << m.estimates_published << '\n';
  header(os, "terraloc_dds_write_failures_total", "counter", "DDS writes that failed.");
  os << "terraloc_dds_write_failures_total " << m.dds_write_failures << '\n';
  header(os, "terraloc_estimates_fenced_total", "counter",
         "Sharded: estimates not written because their region was not held or the lease was unsure.");
  os << "terraloc_estimates_fenced_total " << m.fenced_estimates << '\n';
  header(os, "terraloc_samples_dropped_queue_full_total", "counter",
         "Samples dropped because a worker queue stayed full.");
  os << "terraloc_samples_dropped_queue_full_total " << m.dropped_queue_full << '\n';
  header(os, "terraloc_sessions_active", "gauge", "Open vehicle sessions, by track status.");
  for (std::size_t i = 0; i < m.sessions_by_status.size(); ++i)
    os << "terraloc_sessions_active{status=\"" << to_string(static_cast<TrackStatus>(i)) << "\"} "
       << m.sessions_by_status[i] << '\n';
  header(os, "terraloc_sample_processing_seconds", "histogram",
         "Time from dequeue to answer written, per sample.");
  std::uint64_t cum = 0;
  for (std::size_t i = 0; i < kLatencyBucketsS.size(); ++i) {
    cum += m.latency_buckets[i];
    char le[32];
    std::snprintf(le, sizeof le, "%g", kLatencyBucketsS[i]);
    os << "terraloc_sample_processing_seconds_bucket{le=\"" << le << "\"} " << cum << '\n';
  }
  cum += m.latency_buckets.back();
  os << "terraloc_sample_processing_seconds_bucket{le=\"+Inf\"} " << cum << '\n';
  os << "terraloc_sample_processing_seconds_sum " << num(m.latency_sum_s) << '\n';
  os << "terraloc_sample_processing_seconds_count " << cum << '\n';
  if (m.sharded) {
    header(os, "terraloc_handovers_total", "counter", "Sessions handed to (out) or taken from (in) another server.");
    os << "terraloc_handovers_total{direction=\"out\"} " << m.handovers_out << '\n';
    os << "terraloc_handovers_total{direction=\"in\"} " << m.handovers_in << '\n';
    header(os, "terraloc_handover_failures_total", "counter", "Hand-overs not written or not importable.");
    os << "terraloc_handover_failures_total " << m.handover_failures << '\n';
    header(os, "terraloc_samples_forwarded_total", "counter", "Late samples of handed-over vehicles sent on.");
    os << "terraloc_samples_forwarded_total " << m.forwarded << '\n';
    header(os, "terraloc_samples_dropped_duplicate_total", "counter", "Samples already answered before a hand-over.");
    os << "terraloc_samples_dropped_duplicate_total " << m.dropped_duplicate << '\n';
    header(os, "terraloc_sessions_resumed_total", "counter", "Sessions opened from held samples (takeover).");
    os << "terraloc_sessions_resumed_total " << m.resumed << '\n';
    header(os, "terraloc_region_served", "gauge", "Map regions this server serves (1 per region).");
    for (std::uint32_t r : m.regions_served) os << "terraloc_region_served{region=\"" << r << "\"} 1\n";
  }
  header(os, "terraloc_estimate_instances_released_total", "counter",
         "Estimate writer instances released for idle or ended sessions (sessions.estimate_release_s).");
  os << "terraloc_estimate_instances_released_total " << m.estimates_released << '\n';
  if (m.batch) {
    header(os, "terraloc_attitude_batches_total", "counter", "Fleet AttitudeBatch samples read and split.");
    os << "terraloc_attitude_batches_total " << m.attitude_batches << '\n';
    header(os, "terraloc_attitude_batch_samples_total", "counter", "Vehicle samples that arrived in fleet batches.");
    os << "terraloc_attitude_batch_samples_total " << m.attitude_batch_samples << '\n';
    header(os, "terraloc_estimate_batches_total", "counter", "EstimateBatch samples written.");
    os << "terraloc_estimate_batches_total " << m.estimate_batches << '\n';
    header(os, "terraloc_estimate_batch_answers_total", "counter", "Answers written inside EstimateBatch samples.");
    os << "terraloc_estimate_batch_answers_total " << m.estimate_batch_answers << '\n';
    header(os, "terraloc_batches_malformed_total", "counter",
           "AttitudeBatch samples ignored: empty source_id, no samples or more than 1024.");
    os << "terraloc_batches_malformed_total " << m.batches_malformed << '\n';
    header(os, "terraloc_batch_write_failures_total", "counter", "EstimateBatch writes that failed.");
    os << "terraloc_batch_write_failures_total " << m.batch_write_failures << '\n';
  }
  header(os, "terraloc_sessions_restored_total", "counter", "Sessions resumed from the state database at start.");
  os << "terraloc_sessions_restored_total " << m.sessions_restored << '\n';
  header(os, "terraloc_checkpoints_total", "counter", "State database transactions committed.");
  os << "terraloc_checkpoints_total " << m.checkpoints << '\n';
  header(os, "terraloc_checkpoint_failures_total", "counter", "State database transactions that failed.");
  os << "terraloc_checkpoint_failures_total " << m.checkpoint_failures << '\n';
  header(os, "terraloc_checkpoint_sessions_total", "counter", "Session rows written to the state database.");
  os << "terraloc_checkpoint_sessions_total " << m.checkpoint_sessions << '\n';
  header(os, "terraloc_checkpoint_last_seconds", "gauge", "Duration of the last checkpoint transaction.");
  os << "terraloc_checkpoint_last_seconds " << num(m.checkpoint_last_s) << '\n';
  header(os, "terraloc_uptime_seconds", "gauge", "Seconds since the server started.");
  os << "terraloc_uptime_seconds " << num(m.uptime_s) << '\n';
  header(os, "process_cpu_seconds_total", "counter", "Total user and system CPU time spent in seconds.");
  os << "process_cpu_seconds_total " << num(m.process_cpu_seconds) << '\n';
  header(os, "process_resident_memory_bytes", "gauge", "Resident memory size in bytes.");
  os << "process_resident_memory_bytes " << num(m.process_resident_bytes) << '\n';
  return os.str();
}

}  // namespace terraloc::service
