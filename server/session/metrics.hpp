// Server-wide operational counters for /metrics: lock-free atomics bumped on
// the per-sample path (relaxed ordering, no lock), a fixed-bucket latency
// histogram, and the Prometheus text exposition formatting of a snapshot.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "session/vehicle_session.hpp"

namespace terraloc::service {

/// Upper bounds [s] of the processing-latency histogram buckets (+Inf implied).
inline constexpr std::array<double, 12> kLatencyBucketsS = {1e-5, 2.5e-5, 5e-5, 1e-4, 2.5e-4, 5e-4,
                                                            1e-3, 2.5e-3, 5e-3, 1e-2, 5e-2,   0.25};

/// Sample verdicts as counted by terraloc_samples_total{verdict=...}.
enum class MetricVerdict : std::size_t { kAccepted, kGated, kRejected, kCount };
std::string_view to_string(MetricVerdict v);

/// Why an operator command was refused (terraloc_commands_refused_total{reason=...}).
enum class CommandRefusal : std::size_t { kUnknownVehicle, kBadVehicleId, kInvalidArgument, kCount };
std::string_view to_string(CommandRefusal r);

/// Gaps in a vehicle's sample times (terraloc_sample_gaps_total{policy=...}).
enum class GapPolicy : std::size_t { kBridged, kReinitialized, kCount };
std::string_view to_string(GapPolicy g);

/// A copy of every counter at one instant (plain numbers, formatting input).
struct MetricsSnapshot {
  std::array<std::uint64_t, static_cast<std::size_t>(MetricVerdict::kCount)> samples{};
  std::array<std::uint64_t, static_cast<std::size_t>(RejectReason::kCount)> rejected{};
  std::uint64_t estimates_published = 0;
  std::uint64_t dds_write_failures = 0;
  std::uint64_t fenced_estimates = 0;  ///< sharded: not written, region not held or lease unsure
  std::uint64_t dropped_queue_full = 0;
  std::uint64_t dropped_bad_id = 0, dropped_no_session = 0;  ///< filled by the caller
  std::array<std::uint64_t, static_cast<std::size_t>(OpenRefusal::kCount)> opens_refused{};
  std::array<std::uint64_t, static_cast<std::size_t>(CommandRefusal::kCount)> commands_refused{};
  std::array<std::uint64_t, static_cast<std::size_t>(GapPolicy::kCount)> gaps{};
  std::array<std::uint64_t, kLatencyBucketsS.size() + 1> latency_buckets{};  ///< non-cumulative; last = +Inf
  double latency_sum_s = 0.0;
  std::array<std::uint64_t, 4> sessions_by_status{};  ///< TrackStatus order
  double process_cpu_seconds = 0.0;
  double process_resident_bytes = 0.0;
  double uptime_s = 0.0;
  // Sharded servers only (printed when `sharded`):
  bool sharded = false;
  std::uint64_t handovers_out = 0, handovers_in = 0, handover_failures = 0;
  std::uint64_t forwarded = 0, dropped_duplicate = 0, resumed = 0;
  std::vector<std::uint32_t> regions_served;
  /// Fleet batches (printed when `batch`; dds.batch on).
  bool batch = false;
  std::uint64_t attitude_batches = 0, attitude_batch_samples = 0, estimate_batches = 0, estimate_batch_answers = 0;
  std::uint64_t batches_malformed = 0, batch_write_failures = 0;
  /// State database (all 0 without one).
  std::uint64_t sessions_restored = 0, checkpoints = 0, checkpoint_failures = 0, checkpoint_sessions = 0;
  std::uint64_t estimates_released = 0;  ///< estimate instances released (sessions.estimate_release_s)
  double checkpoint_last_s = 0.0;
};

/// The live counters. All updates are relaxed atomic increments.
class ServerMetrics {
 public:
  void count_sample(MetricVerdict v) { samples_[static_cast<std::size_t>(v)].fetch_add(1, kRelaxed); }
  void count_rejected(RejectReason r) { rejected_[static_cast<std::size_t>(r)].fetch_add(1, kRelaxed); }
  void count_open_refused(OpenRefusal r) {
    opens_refused_[static_cast<std::size_t>(r)].fetch_add(1, kRelaxed);
  }
  void count_command_refused(CommandRefusal r) {
    commands_refused_[static_cast<std::size_t>(r)].fetch_add(1, kRelaxed);
  }
  void count_gap(GapPolicy g) { gaps_[static_cast<std::size_t>(g)].fetch_add(1, kRelaxed); }
  void count_published() { published_.fetch_add(1, kRelaxed); }
  void count_write_failure() { write_failures_.fetch_add(1, kRelaxed); }
  void count_fenced() { fenced_.fetch_add(1, kRelaxed); }
  /// Processing time of one sample [s] (validation, tracker step, answer write).
  void observe_latency(double seconds);

  /// Counter values now; sessions, process and queue figures are left for the caller.
  MetricsSnapshot snapshot() const;

 private:
  static constexpr auto kRelaxed = std::memory_order_relaxed;
  std::array<std::atomic<std::uint64_t>, static_cast<std::size_t>(MetricVerdict::kCount)> samples_{};
  std::array<std::atomic<std::uint64_t>, static_cast<std::size_t>(RejectReason::kCount)> rejected_{};
  std::array<std::atomic<std::uint64_t>, static_cast<std::size_t>(OpenRefusal::kCount)> opens_refused_{};
  std::array<std::atomic<std::uint64_t>, static_cast<std::size_t>(CommandRefusal::kCount)>
      commands_refused_{};
  std::array<std::atomic<std::uint64_t>, static_cast<std::size_t>(GapPolicy::kCount)> gaps_{};
  std::atomic<std::uint64_t> published_{0}, write_failures_{0}, fenced_{0};
  std::array<std::atomic<std::uint64_t>, kLatencyBucketsS.size() + 1> buckets_{};
  std::atomic<std::uint64_t> latency_sum_ns_{0};
};

/// The Prometheus text exposition format (version 0.0.4) of `m`.
std::string format_prometheus(const MetricsSnapshot& m);

}  // namespace terraloc::service
