// Vendor selection, option validation and the matched-wait helper.
#include "dds/transport.hpp"

#include <algorithm>
#include <climits>
#include <thread>

#include "dds/cyclone_transport.hpp"
#include "dds/fastdds_transport.hpp"

namespace terraloc::service {

std::optional<DdsVendor> parse_vendor(std::string_view s) {
  if (s == "cyclone" || s == "cyclonedds") return DdsVendor::kCyclone;
  if (s == "fastdds" || s == "fast" || s == "fastrtps") return DdsVendor::kFastDds;
  return std::nullopt;
}

std::string region_partition(std::uint32_t region) { return "terraloc.region." + std::to_string(region); }

std::string_view to_string(DdsVendor v) { return v == DdsVendor::kCyclone ? "cyclone" : "fastdds"; }

bool TransportOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (domain > 232) return fail("DDS domain id must be in [0, 232]");
  if (history_depth < 1 || control_depth < 1) return fail("history_depth and control_depth must be >= 1");
  if (estimate_depth < 0) return fail("estimate_depth must be >= 1, or 0 for the vendor default");
  if (static_cast<std::int64_t>(writer_max_instances) * std::max(history_depth, estimate_writer_depth()) > INT32_MAX)
    return fail("writer_max_instances x history depth must fit a 32-bit sample count");
  if (writer_max_instances < 1) return fail("writer_max_instances must be >= 1");
  if (take_batch < 1 || take_batch > 65536) return fail("take_batch must be in [1, 65536]");
  if (receive_coalesce.count() < 0 || receive_coalesce > std::chrono::milliseconds(50))
    return fail("receive_coalesce_us must be in [0, 50000]");
  if (!security.IsValid(why)) return false;
  if (!(lease_duration_s == 0.0 || (lease_duration_s >= 1.0 && lease_duration_s <= 3600.0)))
    return fail("lease_duration_s must be 0 (vendor default) or in [1, 3600]");
  if (regions > kMaxOwnedRegions) return fail("regions must be in [0, 64]");
  for (std::uint32_t r : subscribe_regions)
    if (r >= regions) return fail("a subscribed region is not below the region count");
  if (batch_depth < 1 || batch_depth > 100000) return fail("batch_depth must be in [1, 100000]");
  if (batch) {
    if (security.enabled())
      return fail("dds.batch is not available with DDS Security: a batch carries many vehicles' samples under "
                  "one identity, the permissions grant attitude per vehicle");
    if (role == TransportRole::kClient && (batch_source.empty() || batch_source.size() > kMaxSourceIdLength))
      return fail("batch_source must have 1..64 characters");
  }
  return true;
}

Transport::BatchStats Transport::batch_stats() const {
  const auto& c = batch_counters_;
  BatchStats s;
  s.batches_in = c.batches_in.load(std::memory_order_relaxed);
  s.batch_samples_in = c.batch_samples_in.load(std::memory_order_relaxed);
  s.batches_out = c.batches_out.load(std::memory_order_relaxed);
  s.batch_samples_out = c.batch_samples_out.load(std::memory_order_relaxed);
  s.batches_malformed = c.batches_malformed.load(std::memory_order_relaxed);
  s.batch_write_failures = c.batch_write_failures.load(std::memory_order_relaxed);
  return s;
}

void Transport::malformed_batch(const std::string& what) {
  batch_counters_.batches_malformed.fetch_add(1, std::memory_order_relaxed);
  if (on_batch_error_) on_batch_error_(what);
}

bool Transport::count_batch_write(bool ok, std::size_t samples) {
  if (!ok) {
    batch_counters_.batch_write_failures.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  batch_counters_.batches_out.fetch_add(1, std::memory_order_relaxed);
  batch_counters_.batch_samples_out.fetch_add(samples, std::memory_order_relaxed);
  return true;
}

void Transport::count_batch_in(std::size_t samples) {
  batch_counters_.batches_in.fetch_add(1, std::memory_order_relaxed);
  batch_counters_.batch_samples_in.fetch_add(samples, std::memory_order_relaxed);
}

bool Transport::accept_batch(std::string_view source, std::size_t samples, std::uint64_t seq) {
  if (source.empty() || samples == 0 || samples > kMaxBatchSamples) {
    malformed_batch("AttitudeBatch seq " + std::to_string(seq) + " from source '" + std::string(source) +
                    "' ignored: " +
                    (source.empty() ? "empty source_id" : samples == 0 ? "no samples" : "too many samples"));
    return false;
  }
  count_batch_in(samples);
  return true;
}

bool Transport::wait_matched(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!all_matched()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

std::unique_ptr<Transport> make_transport(const TransportOptions& opts) {
  if (opts.vendor == DdsVendor::kCyclone) return make_cyclone_transport(opts);
  return make_fastdds_transport(opts);
}

}  // namespace terraloc::service
