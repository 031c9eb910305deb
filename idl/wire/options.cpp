// Vendor names and option validation.
#include "wire/options.hpp"

#include <algorithm>
#include <climits>

namespace terraloc::wire {

std::optional<DdsVendor> parse_vendor(std::string_view s) {
  if (s == "cyclone" || s == "cyclonedds") return DdsVendor::kCyclone;
  if (s == "fastdds" || s == "fast" || s == "fastrtps") return DdsVendor::kFastDds;
  return std::nullopt;
}

std::string region_partition(std::uint32_t region) { return "terraloc.region." + std::to_string(region); }

std::string answer_partition(const GuidPrefix& p) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string s = "terraloc.answers.";
  for (std::uint8_t b : p) {
    s.push_back(kHex[b >> 4]);
    s.push_back(kHex[b & 15]);
  }
  return s;
}

std::string_view to_string(DdsVendor v) { return v == DdsVendor::kCyclone ? "cyclone" : "fastdds"; }

Status TransportOptions::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  if (domain > 232) return fail("DDS domain id must be in [0, 232]");
  if (history_depth < 1 || control_depth < 1) return fail("history_depth and control_depth must be >= 1");
  if (estimate_depth < 0) return fail("estimate_depth must be >= 1, or 0 for the vendor default");
  if (static_cast<std::int64_t>(writer_max_instances) * std::max(history_depth, estimate_writer_depth()) > INT32_MAX)
    return fail("writer_max_instances x history depth must fit a 32-bit sample count");
  if (writer_max_instances < 1) return fail("writer_max_instances must be >= 1");
  if (take_batch < 1 || take_batch > 65536) return fail("take_batch must be in [1, 65536]");
  if (receive_coalesce.count() < 0 || receive_coalesce > std::chrono::milliseconds(50))
    return fail("receive_coalesce_us must be in [0, 50000]");
  if (Status st = security.IsValid(); !st) return st;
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
  return Status::Ok();
}

}  // namespace terraloc::wire
