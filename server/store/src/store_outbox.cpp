// The clinic's outbox (docs/clinic.md, issue 29): every record the robot publishes for the
// clinic's records service waits here, by a sequence number that only grows, until the
// service acknowledges it on DDS after its commit. A record of the robot's own goes in with its
// outbox row in one transaction (write_with_outbox: a transactional outbox), so that no crash
// leaves one without the other. The robot never waits for the service: the DDS thread
// publishes what is here, the acknowledgements delete.
#include <sqlite3.h>

#include "ankle/store/store.hpp"
#include "store_internal.hpp"

namespace ankle::store {

using detail::Statement;

std::int64_t detail::insert_outbox(sqlite3* db, const std::string& topic,
                                   const std::string& sample) {
  Statement ins(db, "INSERT INTO outbox(topic, sample, created_at) VALUES(?,?,?)");
  ins.bind_all(topic, sample, unix_now()).run();
  return sqlite3_last_insert_rowid(db);
}

std::int64_t Store::outbox_append(const std::string& topic, const std::string& sample) {
  const std::lock_guard lock(mutex_);
  return detail::insert_outbox(db_, topic, sample);
}

std::int64_t Store::write_with_outbox(const OutboxRecord& record,
                                      const std::function<void()>& write) {
  const std::lock_guard lock(mutex_);
  std::int64_t seq = 0;
  in_transaction([&] {
    if (write) write();
    seq = detail::insert_outbox(db_, record.topic, record.sample);
  });
  return seq;
}

std::int64_t Store::outbox_newest() {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT coalesce(max(seq), 0) FROM outbox");
  (void)q.step();
  return q.integer(0);
}

std::vector<OutboxEntry> Store::outbox_pending(std::int64_t after, int limit) {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT seq, topic, sample FROM outbox WHERE seq > ? ORDER BY seq LIMIT ?");
  q.bind(1, after).bind(2, static_cast<std::int64_t>(limit));
  std::vector<OutboxEntry> entries;
  while (q.step())
    entries.push_back({q.integer(0), q.text(1), q.text(2)});
  return entries;
}

int Store::outbox_acknowledge(const std::vector<std::int64_t>& seqs) {
  if (seqs.empty()) return 0;
  const std::lock_guard lock(mutex_);
  exec("BEGIN IMMEDIATE");
  int forgotten = 0;
  try {
    Statement del(db_, "DELETE FROM outbox WHERE seq = ?");
    for (const std::int64_t seq : seqs) {
      del.bind(1, seq).run();
      forgotten += sqlite3_changes(db_);
      del.reset();
    }
    exec("COMMIT");
  } catch (...) {
    rollback();
    throw;
  }
  return forgotten;
}

std::int64_t Store::outbox_size() {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT count(*) FROM outbox");
  (void)q.step();
  return q.integer(0);
}

}  // namespace ankle::store
