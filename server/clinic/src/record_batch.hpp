// The samples the records service's writer commits in one transaction (records_service.cpp):
// one commit, and so one fsync, for all that was queued (up to a bound) instead of one per
// sample, which is what kept the writer behind its robots at a clinic's scale (bench/README.md,
// "records"). Each sample's write is idempotent, so a batch cut off (a lost connection, a commit
// in doubt, a kill) is simply written again, and one the database refuses is written again a
// sample at a time, so that only the refused one is lost. Nothing is acknowledged to a robot
// before the batch holding its record committed.
#pragma once

#include <cstddef>
#include <functional>
#include <nlohmann/json.hpp>
#include <pqxx/connection>
#include <pqxx/transaction>
#include <utility>
#include <vector>

#include "ankle/clinic/records_writer.hpp"
#include "sample_queue.hpp"

namespace ankle::clinic {

class RecordBatch {
 public:
  struct Item;
  /// A sample's write in the transaction given, and nothing else (it may be run again).
  using Write = std::function<WriteResult(pqxx::work&, const Item&)>;
  struct Item {
    QueuedSample sample;
    nlohmann::json parsed;
    Write write;
    /// Once committed; `ignored` until then (and when it never was).
    WriteResult result = WriteResult::ignored;
  };

  void add(QueuedSample sample, nlohmann::json parsed, Write write) {
    items_.push_back({std::move(sample), std::move(parsed), std::move(write)});
  }
  [[nodiscard]] std::size_t size() const noexcept { return items_.size(); }
  [[nodiscard]] bool empty() const noexcept { return items_.empty(); }
  [[nodiscard]] std::vector<Item>& items() noexcept { return items_; }
  /// The items, leaving the batch empty.
  [[nodiscard]] std::vector<Item> take() { return std::exchange(items_, {}); }

  /// Every item in one transaction on `connection`, committed; each item's result is set only
  /// then. Throws what the database throws (nothing is committed, or the commit is in doubt).
  void write_together(pqxx::connection& connection) {
    std::vector<WriteResult> results;
    results.reserve(items_.size());
    pqxx::work w(connection);
    for (const Item& item : items_)
      results.push_back(item.write(w, item));
    w.commit();
    for (std::size_t i = 0; i < items_.size(); ++i)
      items_[i].result = results[i];
  }

  /// One item in a transaction of its own (the batch was refused), committed.
  static WriteResult write_alone(pqxx::connection& connection, const Item& item) {
    pqxx::work w(connection);
    const WriteResult result = item.write(w, item);
    w.commit();
    return result;
  }

 private:
  std::vector<Item> items_;
};

}  // namespace ankle::clinic
