// A bounded multi-producer single-consumer queue: producers block (up to a
// deadline) when it is full, the consumer takes everything queued at once.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <mutex>
#include <vector>

namespace terraloc::service {

template <typename T>
class BoundedQueue {
 public:
  explicit BoundedQueue(std::size_t capacity) : capacity_(capacity) {}

  /// Appends `item`; waits up to `timeout` for room. False if full or closed.
  bool push(T item, std::chrono::milliseconds timeout) {
    std::unique_lock lock(mu_);
    if (!not_full_.wait_for(lock, timeout, [&] { return closed_ || items_.size() < capacity_; }))
      return false;
    if (closed_) return false;
    items_.push_back(std::move(item));
    lock.unlock();
    not_empty_.notify_one();
    return true;
  }

  /// Appends `items` in order under one lock and one wake-up, waiting up to
  /// `timeout` in all for room. Returns how many were queued (the first n);
  /// the rest stay in `items` unconsumed.
  std::size_t push_all(std::vector<T>& items, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    std::size_t n = 0;
    std::unique_lock lock(mu_);
    while (n < items.size()) {
      if (!not_full_.wait_until(lock, deadline, [&] { return closed_ || items_.size() < capacity_; })) break;
      if (closed_) break;
      while (n < items.size() && items_.size() < capacity_) items_.push_back(std::move(items[n++]));
      not_empty_.notify_one();  // the consumer may drain while we wait for more room
    }
    return n;
  }

  /// Moves every queued item into `out` (cleared first); waits up to `timeout`
  /// for at least one. False when closed and empty (the consumer should end).
  bool pop_all(std::vector<T>& out, std::chrono::milliseconds timeout) {
    out.clear();
    std::unique_lock lock(mu_);
    not_empty_.wait_for(lock, timeout, [&] { return closed_ || !items_.empty(); });
    while (!items_.empty()) {
      out.push_back(std::move(items_.front()));
      items_.pop_front();
    }
    const bool more = !(closed_ && out.empty());
    lock.unlock();
    not_full_.notify_all();
    return more;
  }

  /// No more pushes; the consumer still drains what is queued.
  void close() {
    {
      std::lock_guard lock(mu_);
      closed_ = true;
    }
    not_empty_.notify_all();
    not_full_.notify_all();
  }

  std::size_t size() const {
    std::lock_guard lock(mu_);
    return items_.size();
  }

 private:
  const std::size_t capacity_;
  mutable std::mutex mu_;
  std::condition_variable not_empty_, not_full_;
  std::deque<T> items_;
  bool closed_ = false;
};

}  // namespace terraloc::service
