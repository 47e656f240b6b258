// What the store's translation units share (private to server/store/src): the prepared
// statement wrapper, the schema's migrations and small helpers.
#pragma once

#include <sqlite3.h>

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "ankle/store/store.hpp"

namespace ankle::store::detail {

/// Runs `read`, which reads a stored document; what a document the server cannot read throws
/// (a JSON, API or argument error) becomes a StoreError naming it (`what`), not a request's
/// error. A function, not a template, so that this header stays clear of the JSON library.
void read_stored(const std::string& what, const std::function<void()>& read);

/// A new session row in state `created`; the caller holds the store's lock. `program`: the
/// session's plan, assessment or active program as its document.
std::int64_t insert_session(sqlite3* db, std::int64_t patient_id, const std::string& program,
                            SessionKind kind, core::Side side,
                            std::optional<std::int64_t> continues = std::nullopt);

inline double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

/// One prepared statement; binds by position from 1, steps, finalises.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK)
      throw StoreError(std::string("database: ") + sqlite3_errmsg(db));
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  Statement& bind(int i, std::int64_t v) {
    check(sqlite3_bind_int64(stmt_, i, v));
    return *this;
  }
  Statement& bind(int i, double v) {
    check(sqlite3_bind_double(stmt_, i, v));
    return *this;
  }
  Statement& bind(int i, const std::string& v) {
    check(sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
    return *this;
  }
  Statement& bind_blob(int i, const unsigned char* data, std::size_t n) {
    check(sqlite3_bind_blob(stmt_, i, data, static_cast<int>(n), SQLITE_TRANSIENT));
    return *this;
  }
  Statement& bind_null(int i) {
    check(sqlite3_bind_null(stmt_, i));
    return *this;
  }
  Statement& bind(int i, int v) { return bind(i, static_cast<std::int64_t>(v)); }
  /// NULL when empty.
  template <class T>
  Statement& bind(int i, const std::optional<T>& v) {
    return v ? bind(i, *v) : bind_null(i);
  }
  /// Binds `values` at 1, 2, … in the order given: one line per statement, no hand-counted
  /// positions to drift from the SQL's.
  template <class... A>
  Statement& bind_all(const A&... values) {
    int i = 0;
    (bind(++i, values), ...);
    return *this;
  }
  /// Every remaining row, each made by read(row).
  template <class Read>
  auto rows(Read&& read) {
    std::vector<std::invoke_result_t<Read&, const Statement&>> out;
    while (step())
      out.push_back(read(std::as_const(*this)));
    return out;
  }
  /// Reads the row's columns 0, 1, … in the order given into `out`, each by its type (a
  /// std::array takes as many columns as it has elements; std::optional is empty for NULL).
  template <class... T>
  void columns(T&... out) const {
    int col = 0;
    (read_column(col, out), ...);
  }
  /// True while there is a row.
  bool step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw StoreError(std::string("database: ") + sqlite3_errmsg(db_));
  }
  void run() { (void)step(); }
  /// Ready for the next row of a batch: same statement, new bindings.
  void reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
  [[nodiscard]] std::int64_t integer(int col) const { return sqlite3_column_int64(stmt_, col); }
  [[nodiscard]] double real(int col) const { return sqlite3_column_double(stmt_, col); }
  [[nodiscard]] bool is_null(int col) const {
    return sqlite3_column_type(stmt_, col) == SQLITE_NULL;
  }
  [[nodiscard]] std::string text(int col) const {
    const auto* p = sqlite3_column_text(stmt_, col);
    return p != nullptr ? std::string(reinterpret_cast<const char*>(p)) : std::string();
  }
  [[nodiscard]] std::optional<double> optional_real(int col) const {
    return is_null(col) ? std::nullopt : std::optional<double>(real(col));
  }
  [[nodiscard]] std::optional<int> optional_int(int col) const {
    return is_null(col) ? std::nullopt : std::optional<int>(static_cast<int>(integer(col)));
  }

 private:
  void read_column(int& col, std::int64_t& v) const { v = integer(col++); }
  void read_column(int& col, int& v) const { v = static_cast<int>(integer(col++)); }
  void read_column(int& col, double& v) const { v = real(col++); }
  void read_column(int& col, std::string& v) const { v = text(col++); }
  void read_column(int& col, std::optional<double>& v) const { v = optional_real(col++); }
  void read_column(int& col, std::optional<int>& v) const { v = optional_int(col++); }
  void read_column(int& col, std::optional<std::string>& v) const {
    v = is_null(col) ? std::nullopt : std::optional<std::string>(text(col));
    ++col;
  }
  void read_column(int& col, std::optional<std::int64_t>& v) const {
    v = is_null(col) ? std::nullopt : std::optional<std::int64_t>(integer(col));
    ++col;
  }
  template <std::size_t N>
  void read_column(int& col, std::array<double, N>& v) const {
    for (double& x : v)
      x = real(col++);
  }
  void check(int rc) const {
    if (rc != SQLITE_OK) throw StoreError(std::string("database: ") + sqlite3_errmsg(db_));
  }
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

/// The schema, one step per version (store_schema.cpp): all of them, or all but the last in
/// the upgrade test's older build (ANKLE_STORE_PREVIOUS_SCHEMA).
extern const std::span<const char* const> kMigrations;

/// A patient's stored document (the API's without "id"), and one read back (store_records.cpp).
std::string patient_doc(const Patient& p);
Patient read_patient(std::int64_t id, const std::string& text);
/// Adds the limits of `p` to its history; the caller holds the store's lock (store_limits.cpp).
void insert_limit_change(sqlite3* db, const Patient& p, const LimitOrigin& origin);

/// Appends a record to the clinic's outbox; its sequence number. The caller holds the store's
/// lock, in the record's transaction where it has one (store_outbox.cpp).
std::int64_t insert_outbox(sqlite3* db, const std::string& topic, const std::string& sample);

/// The outbox topic of a patient's clinic record (docs/clinic.md): outbox-only, no DDS topic.
inline constexpr const char* kPatientChangeTopic = "clinic_patient_change";
/// Puts the patient's clinic record into the outbox when a field the clinic keeps changed since
/// the record sent before (store_clinic.cpp); the caller holds the store's lock, in the
/// change's transaction.
void record_patient_change(sqlite3* db, std::int64_t patient_id, const std::string& changed_by);
/// The outbox topic of a therapist's confirmation that a patient here and one of the same
/// pseudonym from another robot are one person (store_clinic_same.cpp).
inline constexpr const char* kSamePersonTopic = "clinic_patient_same_person";
/// Puts a therapist's confirmation that the patient and the clinic patient `other` are one
/// person into the outbox, stamped by this store's clinic clock (store_clinic.cpp); the caller
/// holds the store's lock, in its transaction.
void record_same_person(sqlite3* db, std::int64_t patient_id, const ClinicPatientRef& other,
                        const std::string& changed_by);

/// The outbox topic of a session's side, notes and pain (docs/clinic.md): outbox-only.
inline constexpr const char* kSessionNotesTopic = "session_notes";
/// Puts the session's side, notes and pain into the outbox (store_session_notes.cpp); the
/// caller holds the store's lock, in the change's transaction.
void record_session_notes(sqlite3* db, std::int64_t session_id);

/// This store's instance (its uuid); the caller holds the store's mutex.
std::string store_instance(sqlite3* db);
/// The patient here of the clinic id (origin_instance, local_id) (docs/clinic.md): one of
/// this store's own (`instance`) by its id, else the one imported with that id; none when there
/// is none (store_clinic_history.cpp).
std::optional<std::int64_t> clinic_patient_here(sqlite3* db, const std::string& instance,
                                                const std::string& origin_instance,
                                                std::int64_t local_id);

}  // namespace ankle::store::detail
