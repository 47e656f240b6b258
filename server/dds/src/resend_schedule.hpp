// When the robot sends an outbox record again (outbox_link.hpp): a record unacknowledged since
// it was last sent is due again after its interval, which starts at kFirstInterval and doubles
// with each resend up to kMaxInterval, so that a records service that is slow (its commits,
// its queue) is not buried by resends of what it is about to acknowledge (bench/README.md,
// "records": a resend deadline of 3 s fed on itself). An acknowledged record is no longer the
// outbox's, so never sent again; when acknowledgements come back after a silence, or a new
// records service matches, the intervals start again from kFirstInterval (the service is back:
// what it has not got it should get soon). The robot never waits for any of this to treat.
// The publisher's thread's own; times are given, so that a test runs it on its own clock.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <map>

namespace ankle::dds {

class ResendSchedule {
 public:
  using Clock = std::chrono::steady_clock;
  static constexpr Clock::duration kFirstInterval = std::chrono::seconds(3);
  static constexpr Clock::duration kMaxInterval = std::chrono::seconds(60);

  /// `seq` was published now: first sent (its interval kFirstInterval) or sent again (its
  /// interval doubled, at most kMaxInterval).
  void sent(std::int64_t seq, Clock::time_point now) {
    const auto it = entries_.find(seq);
    if (it == entries_.end()) {
      entries_.emplace(seq, Entry{now, kFirstInterval});
      return;
    }
    it->second.interval = std::min(it->second.interval * 2, kMaxInterval);
    it->second.sent_at = now;
  }

  /// Whether the unacknowledged `seq` is to be published again now: never sent by this
  /// process (kept from before a restart), or its interval has passed since its last send.
  [[nodiscard]] bool due(std::int64_t seq, Clock::time_point now) const {
    const auto it = entries_.find(seq);
    return it == entries_.end() || now - it->second.sent_at >= it->second.interval;
  }

  /// The interval `seq` waits from its last send (kFirstInterval for one never sent).
  [[nodiscard]] Clock::duration interval(std::int64_t seq) const {
    const auto it = entries_.find(seq);
    return it == entries_.end() ? kFirstInterval : it->second.interval;
  }

  /// Every record's interval back to kFirstInterval, from its last send.
  void restart_intervals() {
    for (auto& [seq, e] : entries_)
      e.interval = kFirstInterval;
  }

  /// The outbox's oldest unacknowledged record is `oldest`: those before it were acknowledged
  /// and leave the schedule, which so holds little more than the outbox.
  void forget_before(std::int64_t oldest) {
    entries_.erase(entries_.begin(), entries_.lower_bound(oldest));
  }
  /// The outbox is empty.
  void forget_all() { entries_.clear(); }

  [[nodiscard]] std::size_t size() const noexcept { return entries_.size(); }

 private:
  struct Entry {
    Clock::time_point sent_at;
    Clock::duration interval;
  };
  std::map<std::int64_t, Entry> entries_;
};

}  // namespace ankle::dds
