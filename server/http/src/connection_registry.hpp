// The connection registry (private to http_server.cpp): every open connection (HTTP or
// WebSocket), per address, what each is doing, and so which may be closed to make room. The
// rule it keeps (docs/security.md, "The e-stop gets through"): a slot held by a client that is
// not known to be trusted is never safe from a newcomer, so that no traffic of others can keep
// the e-stop out: at the general limit and at the per-address limit alike, a new connection
// closes the one least worth keeping; and beyond both, a reserve that serves only the e-stop
// and the health check.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "ankle/http/server_options.hpp"

namespace ankle::daemon::httpd {

using Clock = std::chrono::steady_clock;

class Evictable {
 public:
  virtual ~Evictable() = default;
  /// Closes the connection; thread-safe.
  virtual void evict() = 0;
};

/// What a connection is doing, in the order in which connections are closed to make room
/// (the first is closed first; of two in the same phase, the one in it longer).
enum class Phase {
  partial_header,  ///< has begun its first request header and not finished it (slowloris)
  open_body,       ///< the body of a request without a known token (the small pool)
  /// Has sent nothing yet (or is in its TLS handshake). After the slow ones: a tablet's
  /// e-stop, between its connect and its one packet, is here while its address's slow
  /// clients reconnect in bursts.
  silent,
  idle,         ///< between requests on a keep-alive connection
  in_progress,  ///< a request without a known token: handled, or its answer written
  trusted,      ///< a request with a known token, or the e-stop: never closed for room
  websocket,    ///< came with a valid ticket: never closed for room
};

class Registry {
 public:
  explicit Registry(const ServerOptions& o) : options_(o) {}

  struct Admission {
    std::uint64_t id = 0;
    /// Set: the connection has a reserved slot (only the e-stop and health are served there),
    /// and why it got no general one ("connection_limit", "per_address_limit").
    const char* reserve = nullptr;
    const char* refused = nullptr;     ///< why not, when not
    std::shared_ptr<Evictable> evict;  ///< to close to make room
  };

  Admission admit(const std::string& address) {
    const std::lock_guard lock(mutex_);
    Admission a;
    const bool address_full = general_of(address) >= options_.max_connections_per_address;
    Kind kind = Kind::general;
    if (address_full || general_ >= options_.max_connections) {
      // At the per-address limit, one of that address's own makes room; at the general one,
      // anyone's. Failing that, the reserve, where a newcomer may close a waiting one too.
      auto victim = least_worth(Kind::general, address_full ? &address : nullptr);
      if (victim == entries_.end()) {
        kind = Kind::reserve;
        a.reserve = address_full ? "per_address_limit" : "connection_limit";
        if (reserve_ >= options_.reserved_connections) {
          victim = least_worth(Kind::reserve, nullptr);
          if (victim == entries_.end()) {
            a.refused = "connection_limit";
            return a;
          }
        }
      }
      if (victim != entries_.end()) a.evict = close_for_room(victim->second);
    }
    a.id = next_id_++;
    Entry& e = entries_[a.id];
    e.address = address;
    e.since = Clock::now();
    count(e, kind);
    return a;
  }
  void attach(std::uint64_t id, std::weak_ptr<Evictable> conn) {
    const std::lock_guard lock(mutex_);
    if (auto it = entries_.find(id); it != entries_.end()) it->second.conn = std::move(conn);
  }
  /// The connection enters `phase` (not open_body: see open_body()).
  void set_phase(std::uint64_t id, Phase phase) {
    const std::lock_guard lock(mutex_);
    const auto it = entries_.find(id);
    if (it == entries_.end()) return;
    enter(it->second, phase);
    if (phase == Phase::websocket) it->second.conn.reset();
  }
  /// The connection reads the body of a request without a known token. The pool of those
  /// is small (`max_open_bodies`): when it is full, its oldest member is closed (returned,
  /// to be evicted by the caller), so that slow bodies cannot hold it either.
  std::shared_ptr<Evictable> open_body(std::uint64_t id) {
    const std::lock_guard lock(mutex_);
    const auto it = entries_.find(id);
    if (it == entries_.end() || it->second.evicting) return nullptr;
    std::shared_ptr<Evictable> victim;
    if (open_bodies_ >= options_.max_open_bodies) {
      auto oldest = entries_.end();
      for (auto o = entries_.begin(); o != entries_.end(); ++o)
        if (o->second.phase == Phase::open_body && !o->second.evicting && o != it &&
            !o->second.conn.expired() &&
            (oldest == entries_.end() || o->second.since < oldest->second.since))
          oldest = o;
      if (oldest != entries_.end()) victim = close_for_room(oldest->second);
    }
    enter(it->second, Phase::open_body);
    return victim;
  }
  /// A connection in the reserve moves to a general slot if one is free (and its address is
  /// below its limit); whether it did.
  bool promote(std::uint64_t id) {
    const std::lock_guard lock(mutex_);
    const auto it = entries_.find(id);
    if (it == entries_.end() || it->second.kind != Kind::reserve) return false;
    if (general_ >= options_.max_connections ||
        general_of(it->second.address) >= options_.max_connections_per_address)
      return false;
    release_slot(it->second);
    count(it->second, Kind::general);
    return true;
  }
  void remove(std::uint64_t id) {
    const std::lock_guard lock(mutex_);
    const auto it = entries_.find(id);
    if (it == entries_.end()) return;
    if (!it->second.evicting && it->second.phase == Phase::open_body) --open_bodies_;
    release_slot(it->second);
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
  enum class Kind { none, general, reserve };
  struct Entry {
    std::string address;
    std::weak_ptr<Evictable> conn;
    Phase phase = Phase::silent;
    Kind kind = Kind::none;  ///< the slot it counts in; none once it is being closed
    bool evicting = false;
    Clock::time_point since;  ///< when it entered its phase
  };
  using Entries = std::map<std::uint64_t, Entry>;

  [[nodiscard]] int general_of(const std::string& address) const {
    const auto it = per_address_.find(address);
    return it == per_address_.end() ? 0 : it->second;
  }
  void count(Entry& e, Kind kind) {
    e.kind = kind;
    if (kind == Kind::reserve) {
      ++reserve_;
    } else if (kind == Kind::general) {
      ++general_;
      ++per_address_[e.address];
    }
  }
  void release_slot(Entry& e) {
    if (e.kind == Kind::reserve) {
      --reserve_;
    } else if (e.kind == Kind::general) {
      --general_;
      if (const auto per = per_address_.find(e.address);
          per != per_address_.end() && --per->second <= 0)
        per_address_.erase(per);
    }
    e.kind = Kind::none;
  }
  /// Marks `e` as closed to make room: its slot is free at once (the close itself runs on
  /// the connection's strand); returns the connection to evict.
  std::shared_ptr<Evictable> close_for_room(Entry& e) {
    if (e.phase == Phase::open_body) --open_bodies_;
    release_slot(e);
    e.evicting = true;
    ++evicted_;
    return e.conn.lock();
  }
  void enter(Entry& e, Phase phase) {
    if (e.evicting) return;
    if (e.phase == Phase::open_body) --open_bodies_;
    if (phase == Phase::open_body) ++open_bodies_;
    e.phase = phase;
    e.since = Clock::now();
  }
  /// The connection of `kind` (of `address` when given) least worth keeping: the first by
  /// phase, then the longest in it; end() when every one is trusted or a WebSocket.
  Entries::iterator least_worth(Kind kind, const std::string* address) {
    auto best = entries_.end();
    for (auto it = entries_.begin(); it != entries_.end(); ++it) {
      const Entry& e = it->second;
      if (e.kind != kind || e.evicting || e.phase >= Phase::trusted || e.conn.expired()) continue;
      if (address != nullptr && e.address != *address) continue;
      if (best == entries_.end() || e.phase < best->second.phase ||
          (e.phase == best->second.phase && e.since < best->second.since))
        best = it;
    }
    return best;
  }

  const ServerOptions& options_;
  mutable std::mutex mutex_;
  Entries entries_;
  std::map<std::string, int> per_address_;  ///< general slots per address
  std::uint64_t next_id_ = 1;
  int general_ = 0, reserve_ = 0, open_bodies_ = 0;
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
