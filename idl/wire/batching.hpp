// Fleet batches without DDS types: the server's table of batch sources, the
// answers each writing thread holds for its EstimateBatches, and a client's
// pending AttitudeBatch per region. Shared by both vendor transports, which
// only convert and write what these hand them.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "wire/messages.hpp"

namespace terraloc::wire {

/// What a batch says about itself (source, sequence number, samples), read
/// by the vendor-neutral drain before it splits the batch.
struct BatchHeader {
  std::string source_id;
  std::uint64_t batch_seq = 0;
  std::size_t count = 0;
};

/// Sources (instances) a server's EstimateBatch writer holds.
inline constexpr std::int32_t kMaxBatchSources = 256;

/// Interned AttitudeBatch.source_id values: index kNoBatchSource (0) is the
/// per-vehicle topic, sources get 1, 2, ... in order of first arrival.
class SourceTable {
 public:
  SourceTable() : names_{std::string()} {}
  /// The index of `id` (added if new).
  std::uint32_t intern(const std::string& id);
  /// The id of `index`; empty for kNoBatchSource or an unknown index.
  std::string name(std::uint32_t index) const;

 private:
  mutable std::mutex mu_;
  std::unordered_map<std::string, std::uint32_t> index_;
  std::vector<std::string> names_;
};

/// Answers waiting for their EstimateBatch, per writing thread and source:
/// each worker writes one EstimateBatch per source for the samples it
/// answered between two of its flushes (and at kMaxBatchSamples answers).
class EstimateBatcher {
 public:
  /// Writes one batch for source `index`; false if the write failed.
  using Write = std::function<bool(std::uint32_t source, const std::vector<EstimateMsg>&)>;
  explicit EstimateBatcher(Write write) : write_(std::move(write)), uid_(next_uid()) {}
  /// Appends `e` (e.source != kNoBatchSource) to the calling thread's batch
  /// for its source; writes that batch once it is full. False if a write failed.
  bool append(const EstimateMsg& e);
  /// Writes the calling thread's pending batches. False if a write failed.
  bool flush();

 private:
  struct Pending {
    std::unordered_map<std::uint32_t, std::vector<EstimateMsg>> by_source;
  };
  Pending& mine();
  static std::uint64_t next_uid();

  Write write_;
  std::uint64_t uid_;  ///< tells this batcher's thread-local cache entry from another's
  std::mutex mu_;
  std::unordered_map<std::thread::id, std::unique_ptr<Pending>> pending_;  // protected by mu_
};

/// A client's pending samples, one AttitudeBatch per region (unsharded: one).
class AttitudeBatcher {
 public:
  /// Writes one batch of region r; false if the write failed.
  using Write = std::function<bool(std::uint32_t region, const std::vector<SampleMsg>&)>;
  AttitudeBatcher(std::size_t regions, Write write) : write_(std::move(write)), regions_(regions) {}
  /// Appends `m` (bounds checked by the caller); writes region's batch when full.
  bool append(std::uint32_t region, const SampleMsg& m);
  /// Writes every region's pending batch. False if a write failed.
  bool flush();

 private:
  struct Region {
    std::mutex mu;
    std::vector<SampleMsg> samples;
  };
  bool write_out(std::uint32_t region, Region& r, std::unique_lock<std::mutex>& lock);
  Write write_;
  std::vector<Region> regions_;
};

}  // namespace terraloc::wire
