// The connection registry (private to http_server.cpp): every open connection (HTTP or
// WebSocket), per address, and which are only waiting for a request header: those may be
// closed to make room, so that slow clients cannot hold the slots the e-stop needs.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "ankle/daemon/http_server.hpp"

namespace ankle::daemon::httpd {

using Clock = std::chrono::steady_clock;

class Evictable {
 public:
  virtual ~Evictable() = default;
  /// Closes the connection; thread-safe.
  virtual void evict() = 0;
};

class Registry {
 public:
  explicit Registry(const ServerOptions& o) : options_(o) {}

  struct Admission {
    std::uint64_t id = 0;
    bool reserve = false;              ///< beyond max_connections: e-stop or a valid token only
    const char* refused = nullptr;     ///< why not, when not
    std::shared_ptr<Evictable> evict;  ///< to close to make room
  };

  Admission admit(const std::string& address) {
    const std::lock_guard lock(mutex_);
    Admission a;
    const auto per = per_address_.find(address);
    if (per != per_address_.end() && per->second >= options_.max_connections_per_address) {
      a.refused = "per_address_limit";
      return a;
    }
    if (live_ >= options_.max_connections + options_.reserved_connections) {
      // Full: close the connection that has waited longest for a request header, one that never
      // sent a whole header first (slowloris), else an idle keep-alive one.
      auto best = entries_.end();
      for (auto it = entries_.begin(); it != entries_.end(); ++it) {
        const Entry& e = it->second;
        if (!e.waiting || e.evicting || e.websocket || e.conn.expired()) continue;
        if (best == entries_.end() || (!e.served && best->second.served) ||
            (e.served == best->second.served && e.waiting_since < best->second.waiting_since))
          best = it;
      }
      if (best == entries_.end() || !(a.evict = best->second.conn.lock())) {
        a.refused = "connection_limit";
        return a;
      }
      best->second.evicting = true;
      --live_;
      ++evicted_;
    }
    a.reserve = live_ >= options_.max_connections;
    a.id = next_id_++;
    Entry& e = entries_[a.id];
    e.address = address;
    e.waiting_since = Clock::now();
    ++live_;
    ++per_address_[address];
    return a;
  }
  void attach(std::uint64_t id, std::weak_ptr<Evictable> conn) {
    const std::lock_guard lock(mutex_);
    if (auto it = entries_.find(id); it != entries_.end()) it->second.conn = std::move(conn);
  }
  /// Whether the connection is waiting for (the rest of) a request header.
  void set_waiting(std::uint64_t id, bool waiting) {
    const std::lock_guard lock(mutex_);
    const auto it = entries_.find(id);
    if (it == entries_.end()) return;
    if (!waiting) it->second.served = true;
    it->second.waiting = waiting;
    if (waiting) it->second.waiting_since = Clock::now();
  }
  /// A WebSocket now (it came with a valid ticket): never closed to make room.
  void set_websocket(std::uint64_t id) {
    const std::lock_guard lock(mutex_);
    if (auto it = entries_.find(id); it != entries_.end()) {
      it->second.websocket = true;
      it->second.waiting = false;
      it->second.conn.reset();
    }
  }
  void remove(std::uint64_t id) {
    const std::lock_guard lock(mutex_);
    const auto it = entries_.find(id);
    if (it == entries_.end()) return;
    if (!it->second.evicting) --live_;
    if (const auto per = per_address_.find(it->second.address);
        per != per_address_.end() && --per->second <= 0)
      per_address_.erase(per);
    entries_.erase(it);
  }
  [[nodiscard]] int open() const {
    const std::lock_guard lock(mutex_);
    return static_cast<int>(entries_.size());
  }
  [[nodiscard]] std::uint64_t evicted() const {
    const std::lock_guard lock(mutex_);
    return evicted_;
  }

 private:
  struct Entry {
    std::string address;
    std::weak_ptr<Evictable> conn;
    bool waiting = true;
    bool served = false;  ///< has sent a whole request header
    bool evicting = false;
    bool websocket = false;
    Clock::time_point waiting_since;
  };
  const ServerOptions& options_;
  mutable std::mutex mutex_;
  std::map<std::uint64_t, Entry> entries_;
  std::map<std::string, int> per_address_;
  std::uint64_t next_id_ = 1;
  int live_ = 0;  ///< entries not being closed to make room
  std::uint64_t evicted_ = 0;
};

/// A connection's place in the registry, released when the connection ends.
class Slot {
 public:
  Slot(Registry& registry, std::uint64_t id) : registry_(registry), id_(id) {}
  ~Slot() { registry_.remove(id_); }
  Slot(const Slot&) = delete;
  Slot& operator=(const Slot&) = delete;
  [[nodiscard]] std::uint64_t id() const { return id_; }
  [[nodiscard]] Registry& registry() const { return registry_; }

 private:
  Registry& registry_;
  std::uint64_t id_;
};

}  // namespace ankle::daemon::httpd
