// A fixed set of worker threads with a bounded queue (private to http_server.cpp). The
// heavy pool runs at a lower CPU priority (nice), so that on a small machine the I/O threads
// win the CPU from a long plan check.
#pragma once

#include <pthread.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "ankle/device/log.hpp"

namespace ankle::daemon::httpd {

class WorkerPool {
 public:
  WorkerPool(const char* name, int threads, std::size_t queue_limit, int nice_increment)
      : limit_(queue_limit) {
    for (int i = 0; i < std::max(1, threads); ++i)
      threads_.emplace_back([this, name, nice_increment] {
        (void)pthread_setname_np(pthread_self(), name);
        // Linux: a thread's nice value is its own.
        if (nice_increment != 0)
          (void)setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), nice_increment);
        work();
      });
  }
  ~WorkerPool() { stop(); }
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  /// Queues `job` unless the queue is full (the caller answers 503).
  bool try_post(std::function<void()> job) {
    {
      const std::lock_guard lock(mutex_);
      if (stopping_) return false;
      if (queue_.size() >= limit_) {
        ++rejected_;
        return false;
      }
      queue_.push_back(std::move(job));
    }
    wake_.notify_one();
    return true;
  }
  /// Queues beyond the limit: for callers that bound themselves (a WebSocket connection has
  /// at most one message in here).
  void post(std::function<void()> job) {
    {
      const std::lock_guard lock(mutex_);
      if (stopping_) return;
      queue_.push_back(std::move(job));
    }
    wake_.notify_one();
  }
  /// Lets the running jobs finish and drops the queued ones.
  void stop() {
    std::deque<std::function<void()>> dropped;
    {
      const std::lock_guard lock(mutex_);
      stopping_ = true;
      dropped.swap(queue_);
    }
    wake_.notify_all();
    for (auto& t : threads_)
      if (t.joinable()) t.join();
    threads_.clear();
  }
  [[nodiscard]] std::size_t queued() const {
    const std::lock_guard lock(mutex_);
    return queue_.size();
  }
  [[nodiscard]] int busy() const { return busy_.load(); }
  [[nodiscard]] std::uint64_t rejected() const {
    const std::lock_guard lock(mutex_);
    return rejected_;
  }

 private:
  void work() {
    for (;;) {
      std::function<void()> job;
      {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
        if (stopping_) return;
        job = std::move(queue_.front());
        queue_.pop_front();
      }
      ++busy_;
      try {
        job();
      } catch (const std::exception& e) {
        log::error("worker_job_failed", {{"error", e.what()}});
      } catch (...) {
        log::error("worker_job_failed", {{"error", "unknown exception"}});
      }
      --busy_;
    }
  }

  const std::size_t limit_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> queue_;
  std::uint64_t rejected_ = 0;
  bool stopping_ = false;
  std::atomic<int> busy_{0};
  std::vector<std::thread> threads_;
};

}  // namespace ankle::daemon::httpd
