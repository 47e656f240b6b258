// A bounded queue of DDS samples between the subscriber's listener (which must never wait for
// the database) and the writer thread: try_push refuses when full instead of blocking.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

namespace ankle::clinic {

struct QueuedSample {
  std::string topic;
  std::string json;
  /// When DDS delivered it: a heartbeat's arrival, however long it waited for the database.
  std::chrono::system_clock::time_point received_at = std::chrono::system_clock::now();
};

class SampleQueue {
 public:
  explicit SampleQueue(std::size_t capacity) : capacity_(capacity) {}

  /// False when full: the sample is not taken.
  [[nodiscard]] bool try_push(QueuedSample sample) {
    {
      const std::lock_guard lock(mutex_);
      if (items_.size() >= capacity_) return false;
      items_.push_back(std::move(sample));
    }
    ready_.notify_one();
    return true;
  }

  /// The oldest samples, at most `limit` (all there are up to it, without waiting for more),
  /// waiting at most `timeout` for the first: a batch for one transaction.
  [[nodiscard]] std::vector<QueuedSample> pop_some(std::size_t limit,
                                                   std::chrono::milliseconds timeout) {
    std::vector<QueuedSample> out;
    std::unique_lock lock(mutex_);
    if (!ready_.wait_for(lock, timeout, [this] { return !items_.empty(); })) return out;
    while (!items_.empty() && out.size() < limit) {
      out.push_back(std::move(items_.front()));
      items_.pop_front();
    }
    return out;
  }

  [[nodiscard]] std::size_t size() const {
    const std::lock_guard lock(mutex_);
    return items_.size();
  }

 private:
  std::size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<QueuedSample> items_;
};

}  // namespace ankle::clinic
