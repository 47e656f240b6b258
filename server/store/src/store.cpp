#include "ankle/store/store.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <sodium.h>
#include <sqlite3.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <limits>

namespace ankle::store {
namespace {

double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// Each migration takes the schema from version i to i + 1; never edit a released one.
constexpr std::array<const char*, 3> kMigrations = {R"sql(
CREATE TABLE users(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  role TEXT NOT NULL CHECK(role IN ('observer','therapist','admin')),
  password_hash TEXT NOT NULL,
  created_at REAL NOT NULL);
CREATE TABLE tokens(
  hash BLOB PRIMARY KEY,
  user_id INTEGER NOT NULL REFERENCES users(id) ON DELETE CASCADE,
  expires_at REAL NOT NULL);
CREATE TABLE patients(
  id INTEGER PRIMARY KEY,
  pseudonym TEXT NOT NULL UNIQUE,
  doc TEXT NOT NULL,
  created_at REAL NOT NULL);
CREATE TABLE plans(
  id INTEGER PRIMARY KEY,
  patient_id INTEGER NOT NULL REFERENCES patients(id),
  doc TEXT NOT NULL,
  created_at REAL NOT NULL);
CREATE TABLE sessions(
  id INTEGER PRIMARY KEY,
  patient_id INTEGER NOT NULL REFERENCES patients(id),
  plan TEXT NOT NULL,
  state TEXT NOT NULL,
  cycle INTEGER NOT NULL DEFAULT 0,
  elapsed_s REAL NOT NULL DEFAULT 0,
  created_at REAL NOT NULL,
  updated_at REAL NOT NULL);
CREATE INDEX sessions_by_patient ON sessions(patient_id, id);
CREATE TABLE repetitions(
  session_id INTEGER NOT NULL REFERENCES sessions(id),
  idx INTEGER NOT NULL,
  doc TEXT NOT NULL,
  PRIMARY KEY(session_id, idx));
CREATE TABLE safety_events(
  id INTEGER PRIMARY KEY,
  session_id INTEGER REFERENCES sessions(id),
  doc TEXT NOT NULL,
  at REAL NOT NULL);
CREATE TABLE telemetry(
  session_id INTEGER NOT NULL REFERENCES sessions(id),
  t_s REAL NOT NULL,
  planned_deg REAL, measured_deg REAL,
  d1_mm REAL, d2_mm REAL, d3_mm REAL,
  f1_n REAL, f2_n REAL, f3_n REAL,
  state TEXT);
CREATE INDEX telemetry_by_session ON telemetry(session_id, t_s);
)sql",
                                                    R"sql(
CREATE TABLE audit(
  id INTEGER PRIMARY KEY,
  at REAL NOT NULL,
  username TEXT NOT NULL,
  address TEXT NOT NULL,
  action TEXT NOT NULL,
  target TEXT NOT NULL,
  outcome TEXT NOT NULL,
  detail TEXT NOT NULL DEFAULT '');
CREATE TRIGGER audit_append_only_update BEFORE UPDATE ON audit
  BEGIN SELECT RAISE(ABORT, 'the audit log is append-only'); END;
CREATE TRIGGER audit_append_only_delete BEFORE DELETE ON audit
  BEGIN SELECT RAISE(ABORT, 'the audit log is append-only'); END;
ALTER TABLE sessions ADD COLUMN started_by TEXT NOT NULL DEFAULT '';
ALTER TABLE sessions ADD COLUMN started_at REAL;
ALTER TABLE sessions ADD COLUMN ended_at REAL;
)sql",
                                                    R"sql(
ALTER TABLE sessions ADD COLUMN notes TEXT NOT NULL DEFAULT '';
ALTER TABLE sessions ADD COLUMN pain_before INTEGER;
ALTER TABLE sessions ADD COLUMN pain_after INTEGER;
ALTER TABLE sessions ADD COLUMN end_reason TEXT NOT NULL DEFAULT '';
ALTER TABLE sessions ADD COLUMN stopped_by TEXT NOT NULL DEFAULT '';
)sql"};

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

 private:
  void check(int rc) const {
    if (rc != SQLITE_OK) throw StoreError(std::string("database: ") + sqlite3_errmsg(db_));
  }
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

std::array<unsigned char, crypto_generichash_BYTES> token_hash(const std::string& token) {
  std::array<unsigned char, crypto_generichash_BYTES> h{};
  crypto_generichash(h.data(), h.size(), reinterpret_cast<const unsigned char*>(token.data()),
                     token.size(), nullptr, 0);
  return h;
}

nlohmann::json parse_doc(const std::string& text) {
  return nlohmann::json::parse(text);
}

// What a clinic records with a session: the columns notes, pain_before,
// pain_after, end_reason and stopped_by, selected from `first` on.
template <typename Query>
void add_clinical_columns(nlohmann::json& s, const Query& q, int first) {
  auto optional_int = [&](int col) {
    return q.is_null(col) ? nlohmann::json() : nlohmann::json(q.integer(col));
  };
  s["notes"] = q.text(first);
  s["pain_before"] = optional_int(first + 1);
  s["pain_after"] = optional_int(first + 2);
  s["end_reason"] = q.text(first + 3);
  s["stopped_by"] = q.text(first + 4);
}

}  // namespace

std::string_view to_string(Role r) noexcept {
  switch (r) {
    case Role::observer:
      return "observer";
    case Role::therapist:
      return "therapist";
    case Role::admin:
      return "admin";
  }
  return "observer";
}

std::optional<Role> role_from_string(std::string_view s) noexcept {
  if (s == "observer") return Role::observer;
  if (s == "therapist") return Role::therapist;
  if (s == "admin") return Role::admin;
  return std::nullopt;
}

Store::Store(const std::string& path) : path_(path) {
  if (sodium_init() < 0) throw StoreError("libsodium could not be initialised");
  // Password hashes and patient data: owner-only. SQLite gives its WAL and shared-memory
  // files the main file's mode, so creating that one 0600 covers all three.
  if (path != ":memory:" && path.rfind("file:", 0) != 0) {
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
    if (fd < 0) throw StoreError("cannot open database '" + path + "': " + std::strerror(errno));
    const bool tightened = ::fchmod(fd, 0600) == 0;
    ::close(fd);
    if (!tightened)
      throw StoreError("cannot make database '" + path + "' owner-only: " + std::strerror(errno));
    for (const char* suffix : {"-wal", "-shm"})
      (void)::chmod((path + suffix).c_str(), 0600);  // left by an older ankled, if any
  }
  if (sqlite3_open_v2(path.c_str(), &db_,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    const std::string why = db_ != nullptr ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw StoreError("cannot open database '" + path + "': " + why);
  }
  sqlite3_busy_timeout(db_, 5000);
  // WAL survives a kill -9 with every committed transaction; NORMAL sync is durable in WAL
  // up to the last checkpoint-safe commit and keeps telemetry inserts cheap.
  exec("PRAGMA journal_mode=WAL");
  exec("PRAGMA synchronous=NORMAL");
  exec("PRAGMA foreign_keys=ON");
  migrate();
}

Store::~Store() {
  sqlite3_close(db_);
}

void Store::exec(const char* sql) {
  char* error = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &error) != SQLITE_OK) {
    const std::string why = error != nullptr ? error : "unknown error";
    sqlite3_free(error);
    throw StoreError("database '" + path_ + "': " + why);
  }
}

void Store::rollback() noexcept {
  // SQLite may already have rolled back by itself (SQLITE_FULL, SQLITE_IOERR): a second
  // ROLLBACK would fail, and throwing from here would end the process mid-session.
  if (sqlite3_get_autocommit(db_) == 0) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
}

void Store::migrate() {
  const std::lock_guard lock(mutex_);
  exec("CREATE TABLE IF NOT EXISTS schema_version(version INTEGER NOT NULL)");
  std::int64_t version = 0;
  {
    Statement q(db_, "SELECT version FROM schema_version");
    if (q.step()) {
      version = q.integer(0);
    } else {
      exec("INSERT INTO schema_version VALUES(0)");
    }
  }
  if (version > static_cast<std::int64_t>(kMigrations.size()))
    throw StoreError("database '" + path_ + "' has schema version " + std::to_string(version) +
                     ", newer than this ankled (" + std::to_string(kMigrations.size()) + ")");
  for (auto v = static_cast<std::size_t>(version); v < kMigrations.size(); ++v) {
    exec("BEGIN IMMEDIATE");
    try {
      exec(kMigrations[v]);
      Statement u(db_, "UPDATE schema_version SET version = ?");
      u.bind(1, static_cast<std::int64_t>(v + 1)).run();
      exec("COMMIT");
    } catch (...) {
      rollback();
      throw;
    }
  }
}

int Store::schema_version() {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT version FROM schema_version");
  return q.step() ? static_cast<int>(q.integer(0)) : 0;
}

bool Store::integrity_ok() {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "PRAGMA integrity_check");
  return q.step() && q.text(0) == "ok";
}

bool valid_user_name(std::string_view name) noexcept {
  if (name.empty() || name.size() > 64) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '-' || c == '.' ||
           c == '@';
  });
}

User Store::add_user(const std::string& name, Role role, const std::string& password) {
  if (!valid_user_name(name))
    throw StoreError("user name must be 1 to 64 letters, digits, '_', '-', '.' or '@'");
  if (password.size() < 8) throw StoreError("password must have at least 8 characters");
  char hash[crypto_pwhash_STRBYTES];
  if (crypto_pwhash_str(hash, password.data(), password.size(), crypto_pwhash_OPSLIMIT_INTERACTIVE,
                        crypto_pwhash_MEMLIMIT_INTERACTIVE) != 0)
    throw StoreError("out of memory hashing the password");
  const std::lock_guard lock(mutex_);
  {
    Statement q(db_, "SELECT 1 FROM users WHERE name = ?");
    if (q.bind(1, name).step()) throw StoreError("user '" + name + "' exists");
  }
  Statement ins(db_, "INSERT INTO users(name, role, password_hash, created_at) VALUES(?,?,?,?)");
  ins.bind(1, name)
      .bind(2, std::string(to_string(role)))
      .bind(3, std::string(hash))
      .bind(4, unix_now());
  ins.run();
  return {sqlite3_last_insert_rowid(db_), name, role};
}

std::int64_t Store::user_count() {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT COUNT(*) FROM users");
  return q.step() ? q.integer(0) : 0;
}

std::optional<User> Store::check_password(const std::string& name, const std::string& password) {
  User u;
  std::string hash;
  {
    const std::lock_guard lock(mutex_);
    Statement q(db_, "SELECT id, role, password_hash FROM users WHERE name = ?");
    if (q.bind(1, name).step()) {
      u.id = q.integer(0);
      u.name = name;
      u.role = role_from_string(q.text(1)).value_or(Role::observer);
      hash = q.text(2);
    }
  }
  if (hash.empty()) {
    // An unknown user costs the same verification as a known one: the answer's timing does
    // not tell which user names exist.
    const int never_matches =
        crypto_pwhash_str_verify(dummy_hash().c_str(), password.data(), password.size());
    static_cast<void>(never_matches);
    return std::nullopt;
  }
  // Verified outside the lock: argon2id takes tens of milliseconds by design.
  if (crypto_pwhash_str_verify(hash.c_str(), password.data(), password.size()) != 0)
    return std::nullopt;
  return u;
}

const std::string& Store::dummy_hash() {
  std::call_once(dummy_once_, [this] {
    std::array<unsigned char, 16> raw{};
    randombytes_buf(raw.data(), raw.size());
    char hash[crypto_pwhash_STRBYTES];
    if (crypto_pwhash_str(hash, reinterpret_cast<const char*>(raw.data()), raw.size(),
                          crypto_pwhash_OPSLIMIT_INTERACTIVE,
                          crypto_pwhash_MEMLIMIT_INTERACTIVE) == 0)
      dummy_hash_ = hash;
  });
  return dummy_hash_;
}

void Store::add_audit(const AuditEntry& e) {
  const std::lock_guard lock(mutex_);
  Statement ins(db_,
                "INSERT INTO audit(at, username, address, action, target, outcome, detail) "
                "VALUES(?,?,?,?,?,?,?)");
  ins.bind(1, e.at > 0.0 ? e.at : unix_now())
      .bind(2, e.username)
      .bind(3, e.address)
      .bind(4, e.action)
      .bind(5, e.target)
      .bind(6, e.outcome)
      .bind(7, e.detail)
      .run();
}

std::vector<AuditEntry> Store::audit(int limit, std::int64_t before_id) {
  const std::lock_guard lock(mutex_);
  Statement q(db_,
              "SELECT id, at, username, address, action, target, outcome, detail FROM audit "
              "WHERE id < ? ORDER BY id DESC LIMIT ?");
  q.bind(1, before_id > 0 ? before_id : std::numeric_limits<std::int64_t>::max())
      .bind(2, static_cast<std::int64_t>(limit));
  std::vector<AuditEntry> out;
  while (q.step()) {
    AuditEntry e;
    e.id = q.integer(0);
    e.at = q.real(1);
    e.username = q.text(2);
    e.address = q.text(3);
    e.action = q.text(4);
    e.target = q.text(5);
    e.outcome = q.text(6);
    e.detail = q.text(7);
    out.push_back(std::move(e));
  }
  return out;
}

IssuedToken Store::issue_token(const User& user, double lifetime_s) {
  std::array<unsigned char, 32> raw{};
  randombytes_buf(raw.data(), raw.size());
  std::array<char, 32 * 2 + 1> hex{};
  sodium_bin2hex(hex.data(), hex.size(), raw.data(), raw.size());
  IssuedToken t{std::string(hex.data()), unix_now() + lifetime_s};
  const auto h = token_hash(t.token);
  const std::lock_guard lock(mutex_);
  Statement del(db_, "DELETE FROM tokens WHERE expires_at < ?");
  del.bind(1, unix_now()).run();
  Statement ins(db_, "INSERT INTO tokens(hash, user_id, expires_at) VALUES(?,?,?)");
  ins.bind_blob(1, h.data(), h.size()).bind(2, user.id).bind(3, t.expires_at).run();
  return t;
}

std::optional<User> Store::user_for_token(const std::string& token) {
  if (token.empty() || token.size() > 256) return std::nullopt;
  const auto h = token_hash(token);
  const std::string key(reinterpret_cast<const char*>(h.data()), h.size());
  const double now = unix_now();
  const std::lock_guard lock(mutex_);
  // Every API request checks its token: answer from memory (keyed by the hash, never the
  // token) until it expires or this process revokes it.
  if (const auto it = token_cache_.find(key); it != token_cache_.end()) {
    if (it->second.expires_at > now) return it->second.user;
    token_cache_.erase(it);
  }
  Statement q(
      db_,
      "SELECT u.id, u.name, u.role, t.expires_at FROM tokens t JOIN users u ON u.id = t.user_id "
      "WHERE t.hash = ? AND t.expires_at > ?");
  q.bind_blob(1, h.data(), h.size()).bind(2, now);
  if (!q.step()) return std::nullopt;
  const User u{q.integer(0), q.text(1), role_from_string(q.text(2)).value_or(Role::observer)};
  if (token_cache_.size() > 10000) token_cache_.clear();
  token_cache_[key] = {u, q.real(3)};
  return u;
}

std::optional<User> Store::cached_user_for_token(const std::string& token) {
  if (token.empty() || token.size() > 256) return std::nullopt;
  const auto h = token_hash(token);
  const std::string key(reinterpret_cast<const char*>(h.data()), h.size());
  const double now = unix_now();
  const std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return std::nullopt;
  const auto it = token_cache_.find(key);
  if (it == token_cache_.end() || it->second.expires_at <= now) return std::nullopt;
  return it->second.user;
}

void Store::revoke_token(const std::string& token) {
  const auto h = token_hash(token);
  const std::lock_guard lock(mutex_);
  token_cache_.erase(std::string(reinterpret_cast<const char*>(h.data()), h.size()));
  Statement del(db_, "DELETE FROM tokens WHERE hash = ?");
  del.bind_blob(1, h.data(), h.size()).run();
}

nlohmann::json Store::add_patient(const nlohmann::json& patient) {
  const std::lock_guard lock(mutex_);
  const std::string pseudonym = patient.at("pseudonym").get<std::string>();
  {
    Statement q(db_, "SELECT 1 FROM patients WHERE pseudonym = ?");
    if (q.bind(1, pseudonym).step())
      throw StoreError("pseudonym '" + pseudonym + "' is already taken");
  }
  Statement ins(db_, "INSERT INTO patients(pseudonym, doc, created_at) VALUES(?,?,?)");
  ins.bind(1, pseudonym).bind(2, patient.dump()).bind(3, unix_now()).run();
  nlohmann::json out = patient;
  out["id"] = sqlite3_last_insert_rowid(db_);
  return out;
}

std::optional<nlohmann::json> Store::patient(std::int64_t id) {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT doc FROM patients WHERE id = ?");
  if (!q.bind(1, id).step()) return std::nullopt;
  nlohmann::json doc = parse_doc(q.text(0));
  doc["id"] = id;
  return doc;
}

nlohmann::json Store::patients() {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT id, doc FROM patients ORDER BY id");
  nlohmann::json out = nlohmann::json::array();
  while (q.step()) {
    nlohmann::json doc = parse_doc(q.text(1));
    doc["id"] = q.integer(0);
    out.push_back(std::move(doc));
  }
  return out;
}

std::optional<nlohmann::json> Store::update_patient(std::int64_t id,
                                                    const nlohmann::json& patient) {
  const std::lock_guard lock(mutex_);
  const std::string pseudonym = patient.at("pseudonym").get<std::string>();
  {
    Statement q(db_, "SELECT 1 FROM patients WHERE pseudonym = ? AND id <> ?");
    if (q.bind(1, pseudonym).bind(2, id).step())
      throw StoreError("pseudonym '" + pseudonym + "' is already taken");
  }
  nlohmann::json doc = patient;
  doc.erase("id");
  Statement up(db_, "UPDATE patients SET pseudonym = ?, doc = ? WHERE id = ?");
  up.bind(1, pseudonym).bind(2, doc.dump()).bind(3, id).run();
  if (sqlite3_changes(db_) == 0) return std::nullopt;
  doc["id"] = id;
  return doc;
}

nlohmann::json Store::add_plan(std::int64_t patient_id, const nlohmann::json& plan) {
  const std::lock_guard lock(mutex_);
  Statement ins(db_, "INSERT INTO plans(patient_id, doc, created_at) VALUES(?,?,?)");
  const double now = unix_now();
  ins.bind(1, patient_id).bind(2, plan.dump()).bind(3, now).run();
  return {{"id", sqlite3_last_insert_rowid(db_)},
          {"patient_id", patient_id},
          {"plan", plan},
          {"created_at", now}};
}

nlohmann::json Store::plans(std::int64_t patient_id) {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT id, doc, created_at FROM plans WHERE patient_id = ? ORDER BY id DESC");
  q.bind(1, patient_id);
  nlohmann::json out = nlohmann::json::array();
  while (q.step())
    out.push_back({{"id", q.integer(0)},
                   {"patient_id", patient_id},
                   {"plan", parse_doc(q.text(1))},
                   {"created_at", q.real(2)}});
  return out;
}

nlohmann::json Store::add_session(std::int64_t patient_id, const nlohmann::json& plan) {
  const std::lock_guard lock(mutex_);
  const double now = unix_now();
  Statement ins(db_,
                "INSERT INTO sessions(patient_id, plan, state, created_at, updated_at) "
                "VALUES(?,?,'created',?,?)");
  ins.bind(1, patient_id).bind(2, plan.dump()).bind(3, now).bind(4, now).run();
  return {{"id", sqlite3_last_insert_rowid(db_)},
          {"patient_id", patient_id},
          {"plan", plan},
          {"state", "created"},
          {"created_at", now}};
}

std::optional<nlohmann::json> Store::session(std::int64_t id) {
  const std::lock_guard lock(mutex_);
  nlohmann::json s;
  {
    Statement q(db_,
                "SELECT patient_id, plan, state, cycle, elapsed_s, created_at, updated_at, "
                "started_by, started_at, ended_at, notes, pain_before, pain_after, end_reason, "
                "stopped_by FROM sessions WHERE id = ?");
    if (!q.bind(1, id).step()) return std::nullopt;
    const nlohmann::json plan = parse_doc(q.text(1));
    s = {{"id", id},
         {"patient_id", q.integer(0)},
         {"plan", plan},
         {"state", q.text(2)},
         {"progress",
          {{"cycle", q.integer(3)}, {"cycles", plan.value("cycles", 1)}, {"elapsed_s", q.real(4)}}},
         {"created_at", q.real(5)},
         {"updated_at", q.real(6)},
         {"started_by", q.text(7)},
         {"started_at", q.is_null(8) ? nlohmann::json() : nlohmann::json(q.real(8))},
         {"ended_at", q.is_null(9) ? nlohmann::json() : nlohmann::json(q.real(9))}};
    add_clinical_columns(s, q, 10);
  }
  nlohmann::json reps = nlohmann::json::array();
  {
    Statement q(db_, "SELECT doc FROM repetitions WHERE session_id = ? ORDER BY idx");
    q.bind(1, id);
    while (q.step())
      reps.push_back(parse_doc(q.text(0)));
  }
  nlohmann::json events = nlohmann::json::array();
  {
    Statement q(db_, "SELECT doc FROM safety_events WHERE session_id = ? ORDER BY id");
    q.bind(1, id);
    while (q.step())
      events.push_back(parse_doc(q.text(0)));
  }
  s["repetitions"] = std::move(reps);
  s["events"] = std::move(events);
  return s;
}

nlohmann::json Store::sessions(std::optional<std::int64_t> patient_id) {
  const std::lock_guard lock(mutex_);
  Statement q(
      db_,
      patient_id
          ? "SELECT id, patient_id, plan, state, cycle, elapsed_s, created_at, "
            "started_by, started_at, ended_at, notes, pain_before, "
            "pain_after, end_reason, stopped_by FROM sessions WHERE patient_id = ? ORDER BY id DESC"
          : "SELECT id, patient_id, plan, state, cycle, elapsed_s, created_at, "
            "started_by, started_at, ended_at, notes, pain_before, "
            "pain_after, end_reason, stopped_by FROM sessions ORDER BY id DESC");
  if (patient_id) q.bind(1, *patient_id);
  nlohmann::json out = nlohmann::json::array();
  while (q.step()) {
    const nlohmann::json plan = parse_doc(q.text(2));
    out.push_back(
        {{"id", q.integer(0)},
         {"patient_id", q.integer(1)},
         {"plan", plan},
         {"state", q.text(3)},
         {"progress",
          {{"cycle", q.integer(4)}, {"cycles", plan.value("cycles", 1)}, {"elapsed_s", q.real(5)}}},
         {"created_at", q.real(6)},
         {"started_by", q.text(7)},
         {"started_at", q.is_null(8) ? nlohmann::json() : nlohmann::json(q.real(8))},
         {"ended_at", q.is_null(9) ? nlohmann::json() : nlohmann::json(q.real(9))}});
    add_clinical_columns(out.back(), q, 10);
  }
  return out;
}

void Store::set_session_notes(std::int64_t id, const std::string& notes,
                              std::optional<int> pain_before, std::optional<int> pain_after) {
  const std::lock_guard lock(mutex_);
  Statement up(db_,
               "UPDATE sessions SET notes = ?, pain_before = ?, pain_after = ?, updated_at = ? "
               "WHERE id = ?");
  up.bind(1, notes);
  if (pain_before) {
    up.bind(2, static_cast<std::int64_t>(*pain_before));
  } else {
    up.bind_null(2);
  }
  if (pain_after) {
    up.bind(3, static_cast<std::int64_t>(*pain_after));
  } else {
    up.bind_null(3);
  }
  up.bind(4, unix_now()).bind(5, id).run();
}

void Store::set_session_end_reason(std::int64_t id, const std::string& end_reason) {
  const std::lock_guard lock(mutex_);
  Statement up(db_, "UPDATE sessions SET end_reason = ? WHERE id = ?");
  up.bind(1, end_reason).bind(2, id).run();
}

void Store::set_session_stopped_by(std::int64_t id, const std::string& user) {
  const std::lock_guard lock(mutex_);
  Statement up(db_, "UPDATE sessions SET stopped_by = ? WHERE id = ?");
  up.bind(1, user).bind(2, id).run();
}

void Store::set_session_started(std::int64_t id, const std::string& started_by,
                                double started_unix_s) {
  const std::lock_guard lock(mutex_);
  Statement up(db_, "UPDATE sessions SET started_by = ?, started_at = ? WHERE id = ?");
  up.bind(1, started_by).bind(2, started_unix_s).bind(3, id).run();
}

void Store::set_session_state(std::int64_t id, const std::string& state, double elapsed_s,
                              int cycle, std::optional<double> at_unix_s) {
  const std::lock_guard lock(mutex_);
  const bool ended =
      state == "completed" || state == "stopped" || state == "aborted" || state == "interrupted";
  Statement up(db_,
               ended ? "UPDATE sessions SET state = ?, elapsed_s = ?, cycle = ?, updated_at = ?, "
                       "ended_at = ? WHERE id = ?"
                     : "UPDATE sessions SET state = ?, elapsed_s = ?, cycle = ?, updated_at = ? "
                       "WHERE id = ?");
  const double now = at_unix_s.value_or(unix_now());
  up.bind(1, state).bind(2, elapsed_s).bind(3, static_cast<std::int64_t>(cycle)).bind(4, now);
  if (ended) up.bind(5, now);
  up.bind(ended ? 6 : 5, id).run();
}

void Store::add_repetition(std::int64_t session_id, int index, const nlohmann::json& report) {
  const std::lock_guard lock(mutex_);
  Statement ins(db_, "INSERT OR REPLACE INTO repetitions(session_id, idx, doc) VALUES(?,?,?)");
  ins.bind(1, session_id).bind(2, static_cast<std::int64_t>(index)).bind(3, report.dump()).run();
}

void Store::add_safety_event(std::optional<std::int64_t> session_id, const nlohmann::json& event) {
  const std::lock_guard lock(mutex_);
  Statement ins(db_, "INSERT INTO safety_events(session_id, doc, at) VALUES(?,?,?)");
  if (session_id) {
    ins.bind(1, *session_id);
  } else {
    ins.bind_null(1);
  }
  ins.bind(2, event.dump()).bind(3, unix_now()).run();
}

nlohmann::json Store::safety_events(std::optional<std::int64_t> session_id, int limit) {
  const std::lock_guard lock(mutex_);
  Statement q(db_,
              session_id
                  ? "SELECT doc FROM safety_events WHERE session_id = ? ORDER BY id DESC LIMIT ?"
                  : "SELECT doc FROM safety_events ORDER BY id DESC LIMIT ?");
  int i = 1;
  if (session_id) q.bind(i++, *session_id);
  q.bind(i, static_cast<std::int64_t>(limit));
  nlohmann::json out = nlohmann::json::array();
  while (q.step())
    out.push_back(parse_doc(q.text(0)));
  return out;
}

void Store::add_telemetry(std::int64_t session_id, const std::vector<TelemetryRow>& rows) {
  if (rows.empty()) return;
  const std::lock_guard lock(mutex_);
  exec("BEGIN");
  try {
    Statement ins(db_,
                  "INSERT INTO telemetry(session_id, t_s, planned_deg, measured_deg, d1_mm, d2_mm, "
                  "d3_mm, f1_n, f2_n, f3_n, state) VALUES(?,?,?,?,?,?,?,?,?,?,?)");
    for (const TelemetryRow& r : rows) {
      ins.reset();
      ins.bind(1, session_id).bind(2, r.t_s).bind(3, r.planned_deg).bind(4, r.measured_deg);
      for (int i = 0; i < 3; ++i) {
        ins.bind(5 + i, r.d_mm[i]);
        ins.bind(8 + i, r.f_n[i]);
      }
      ins.bind(11, r.state).run();
    }
    exec("COMMIT");
  } catch (...) {
    rollback();
    throw;
  }
}

std::vector<TelemetryRow> Store::telemetry(std::int64_t session_id) {
  const std::lock_guard lock(mutex_);
  Statement q(db_,
              "SELECT t_s, planned_deg, measured_deg, d1_mm, d2_mm, d3_mm, f1_n, f2_n, f3_n, state "
              "FROM telemetry WHERE session_id = ? ORDER BY t_s");
  q.bind(1, session_id);
  std::vector<TelemetryRow> out;
  while (q.step()) {
    TelemetryRow r;
    r.t_s = q.real(0);
    r.planned_deg = q.real(1);
    r.measured_deg = q.real(2);
    for (int i = 0; i < 3; ++i) {
      r.d_mm[i] = q.real(3 + i);
      r.f_n[i] = q.real(6 + i);
    }
    r.state = q.text(9);
    out.push_back(std::move(r));
  }
  return out;
}

int Store::mark_interrupted() {
  const std::lock_guard lock(mutex_);
  Statement up(db_,
               "UPDATE sessions SET state = 'interrupted', updated_at = ?1, ended_at = ?1 "
               "WHERE state IN ('homing','ready','running','paused','stopping')");
  up.bind(1, unix_now()).run();
  return sqlite3_changes(db_);
}

}  // namespace ankle::store
