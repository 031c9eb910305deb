// Implementation of the checkpoint writer thread.
#include "state/checkpointer.hpp"

#include <chrono>
#include <map>
#include <optional>

namespace terraloc::service {

Checkpointer::Checkpointer(StateStore& store) : store_(&store) {
  thread_ = std::thread([this] { run(); });
}

Checkpointer::~Checkpointer() { stop(); }

void Checkpointer::submit(CheckpointBatch&& batch) {
  {
    std::lock_guard lock(mu_);
    pending_.push_back(std::move(batch));
  }
  cv_.notify_one();
}

void Checkpointer::stop() {
  {
    std::lock_guard lock(mu_);
    if (stopping_ && !thread_.joinable()) return;
    stopping_ = true;
  }
  cv_.notify_one();
  if (thread_.joinable()) thread_.join();
}

CheckpointStats Checkpointer::stats() const {
  std::lock_guard lock(mu_);
  return stats_;
}

void Checkpointer::run() {
  std::unique_lock lock(mu_);
  for (;;) {
    cv_.wait(lock, [&] { return stopping_ || !pending_.empty(); });
    if (!pending_.empty()) {
      if (write_pending(lock)) continue;
      // A failed write keeps its sessions pending: retry after a pause, once more when stopping.
      if (stopping_) {
        write_pending(lock);
        return;
      }
      cv_.wait_for(lock, std::chrono::milliseconds(500), [&] { return stopping_; });
      continue;
    }
    if (stopping_) return;
  }
}

bool Checkpointer::write_pending(std::unique_lock<std::mutex>& lock) {
  std::vector<CheckpointBatch> batches;
  batches.swap(pending_);
  lock.unlock();
  const auto t0 = std::chrono::steady_clock::now();
  // Merge in arrival order (a shard's batches arrive in its order): the last
  // word on each vehicle wins, a snapshot or an end.
  std::map<std::string, std::optional<SessionSnapshot>> last;
  for (CheckpointBatch& b : batches) {
    for (SessionSnapshot& s : b.changed) {
      std::string id = s.open.vehicle_id;
      last[std::move(id)] = std::move(s);
    }
    for (std::string& id : b.ended) last[std::move(id)] = std::nullopt;
  }
  std::vector<SessionSnapshot> changed;
  std::vector<std::vector<std::uint8_t>> blobs;
  std::vector<std::string> ended;
  for (auto& [id, s] : last) {
    if (s) {
      blobs.push_back(encode_session_snapshot(*s));
      changed.push_back(std::move(*s));
    } else {
      ended.push_back(id);
    }
  }
  auto r = store_->write(changed, blobs, ended);
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  lock.lock();
  if (!r) {
    stats_.failures++;
    stats_.last_error = r.error();
    // Keep the merged state pending (before anything newer) for the retry.
    CheckpointBatch again;
    again.changed = std::move(changed);
    again.ended = std::move(ended);
    pending_.insert(pending_.begin(), std::move(again));
    return false;
  }
  stats_.transactions++;
  stats_.sessions_written += changed.size();
  stats_.sessions_deleted += ended.size();
  stats_.last_write_s = dt;
  stats_.last_batch_sessions = changed.size();
  return true;
}

}  // namespace terraloc::service
