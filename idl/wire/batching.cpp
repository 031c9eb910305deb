// Fleet-batch bookkeeping shared by the vendor transports (batching.hpp).
#include "wire/batching.hpp"

namespace terraloc::wire {

std::uint32_t SourceTable::intern(const std::string& id) {
  std::lock_guard l(mu_);
  auto [it, added] = index_.try_emplace(id, static_cast<std::uint32_t>(names_.size()));
  if (added) names_.push_back(id);
  return it->second;
}

std::string SourceTable::name(std::uint32_t index) const {
  std::lock_guard l(mu_);
  return index < names_.size() ? names_[index] : std::string();
}

std::uint64_t EstimateBatcher::next_uid() {
  static std::atomic<std::uint64_t> n{0};
  return ++n;
}

EstimateBatcher::Pending& EstimateBatcher::mine() {
  // One lookup per thread and batcher, then the thread-local cache: the
  // workers append without sharing a lock.
  thread_local std::uint64_t cached_uid = 0;
  thread_local Pending* cached = nullptr;
  if (cached_uid == uid_ && cached != nullptr) return *cached;
  std::lock_guard l(mu_);
  auto& p = pending_[std::this_thread::get_id()];
  if (!p) p = std::make_unique<Pending>();
  cached_uid = uid_;
  cached = p.get();
  return *p;
}

bool EstimateBatcher::append(const EstimateMsg& e) {
  auto& v = mine().by_source[e.source];
  v.push_back(e);
  if (v.size() < kBatchWriteSamples) return true;
  const bool ok = write_(e.source, v);
  v.clear();
  return ok;
}

bool EstimateBatcher::flush() {
  bool ok = true;
  for (auto& [source, v] : mine().by_source) {
    if (v.empty()) continue;
    ok = write_(source, v) && ok;
    v.clear();
  }
  return ok;
}

bool AttitudeBatcher::write_out(std::uint32_t region, Region& r, std::unique_lock<std::mutex>&) {
  if (r.samples.empty()) return true;
  const bool ok = write_(region, r.samples);
  r.samples.clear();
  return ok;
}

bool AttitudeBatcher::append(std::uint32_t region, const SampleMsg& m) {
  if (region >= regions_.size()) return false;
  Region& r = regions_[region];
  std::unique_lock l(r.mu);
  r.samples.push_back(m);
  // Written under the region's lock: batches leave in the order their samples were published.
  if (r.samples.size() >= kBatchWriteSamples) return write_out(region, r, l);
  return true;
}

bool AttitudeBatcher::flush() {
  bool ok = true;
  for (std::uint32_t i = 0; i < regions_.size(); ++i) {
    std::unique_lock l(regions_[i].mu);
    ok = write_out(i, regions_[i], l) && ok;
  }
  return ok;
}

}  // namespace terraloc::wire
