// The checkpoint writer: takes the session manager's checkpoint batches
// (cheap hand-off from the worker threads), merges what is pending and writes
// it to the state database in one transaction from its own thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

#include "session/session_manager.hpp"
#include "state/state_store.hpp"

namespace terraloc::service {

struct CheckpointStats {
  std::uint64_t transactions = 0;      ///< committed
  std::uint64_t failures = 0;          ///< failed transactions (their sessions stay pending)
  std::uint64_t sessions_written = 0;  ///< rows upserted, summed
  std::uint64_t sessions_deleted = 0;
  double last_write_s = 0.0;  ///< encode + transaction time of the last commit
  std::size_t last_batch_sessions = 0;
  std::string last_error;
};

class Checkpointer {
 public:
  /// `store` must outlive the checkpointer. Starts the writer thread.
  explicit Checkpointer(StateStore& store);
  ~Checkpointer();
  Checkpointer(const Checkpointer&) = delete;
  Checkpointer& operator=(const Checkpointer&) = delete;

  /// Queues a batch (any thread); the writer wakes up and commits it.
  void submit(CheckpointBatch&& batch);
  /// Writes everything pending, then stops the thread (graceful shutdown).
  void stop();
  CheckpointStats stats() const;

 private:
  void run();
  bool write_pending(std::unique_lock<std::mutex>& lock);

  StateStore* store_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<CheckpointBatch> pending_;  // protected by mu_
  bool stopping_ = false;                 // protected by mu_
  CheckpointStats stats_;                 // protected by mu_
  std::thread thread_;
};

}  // namespace terraloc::service
