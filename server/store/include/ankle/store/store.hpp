// The daemon's persistence (docs/architecture.md): one SQLite database in WAL mode with versioned
// schema migrations: users (argon2id password hashes), API tokens (stored hashed, expiring),
// patients, saved plans, sessions, per-repetition reports, safety events and telemetry
// recordings. It takes and returns typed records (records.hpp); documents (plans, limits,
// reports, events) are stored as the API's JSON (ankle/json/record_json.hpp), which only its
// sources see. Thread-safe (one connection, serialised); never used from the control loop.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "ankle/recording/telemetry_csv.hpp"
#include "ankle/records/protocols.hpp"
#include "ankle/records/records.hpp"

struct sqlite3;

namespace ankle::store {

class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The most an outbox record's sample may carry: each goes to the clinic as one DDS sample, which
/// must fit one datagram (dds::kMaxSampleTextBytes, and why, in ankle/dds/dds.hpp).
inline constexpr std::size_t kMaxOutboxSampleBytes = 60000;

/// A change refused because its record for the clinic would be longer than
/// kMaxOutboxSampleBytes (a patient with many goals with long notes): nothing of it is kept.
class RecordTooLong : public StoreError {
 public:
  using StoreError::StoreError;
};

enum class Role : std::uint8_t { observer, therapist, admin };
[[nodiscard]] std::string_view to_string(Role r) noexcept;
[[nodiscard]] std::optional<Role> role_from_string(std::string_view s) noexcept;

struct User {
  std::int64_t id = 0;
  std::string name;
  Role role = Role::observer;
  /// Set by check_password only: the password matched an account an admin disabled.
  bool disabled = false;
};

/// An account as an admin sees it (GET /users).
struct Account {
  User user;
  bool disabled = false;
  double created_at = 0.0;  ///< Unix time (s)
};

/// What an admin changes of an account (PATCH /users/{name}); unset: unchanged.
struct AccountChange {
  std::optional<bool> disabled;
  std::optional<std::string> password;  ///< at least 8 characters
  /// The caller's own token: a password reset ends every other token of the account, not it.
  std::string keep_token;
};

/// Why an account change was refused.
enum class AccountRefusal : std::uint8_t { none, no_such_user, last_admin };

struct AccountChangeResult {
  AccountRefusal refusal = AccountRefusal::none;
  Account account;  ///< after the change
  /// The account's tokens the change ended (disabled, or its password reset): its WebSockets
  /// close with them.
  bool tokens_ended = false;
};

struct IssuedToken {
  std::string token;        ///< shown once; only its hash is stored
  double expires_at = 0.0;  ///< Unix time (s)
};

/// A session of the patient on another robot of the clinic (Store::clinic_sessions).
struct ClinicSession {
  std::string robot;            ///< that robot's device id
  std::int64_t session_id = 0;  ///< its id there
  std::string summary_json;     ///< that robot's SessionSummary sample (its IDL field names)
};

/// A row of a session's recorded telemetry, in the recording's units.
using TelemetryRow = session::TelemetryRow;

/// The rate the daemon records a session's telemetry at: the stored rows are this far apart,
/// which the CSV export's derivatives rely on.
inline constexpr double kTelemetryRecordHz = 50.0;

/// One line of the append-only audit log: who did what, from where, with what outcome.
struct AuditEntry {
  std::int64_t id = 0;
  double at = 0.0;       ///< Unix time (s); 0: now
  std::string username;  ///< "" for an unauthenticated request
  std::string address;
  std::string action;   ///< e.g. "session.start", "login", "patient.update"
  std::string target;   ///< e.g. "session/12"
  std::string outcome;  ///< "ok" or the error code
  std::string detail;
};

/// A raise of a patient's limits that came from the clinic (another robot), held until a
/// therapist here confirms it; the limits lowered with it already apply.
struct ClinicRaise {
  core::RomLimits rom;  ///< the clinic's limits (every direction)
  double force_limit_n = 0.0;
  std::vector<std::string>
      raised;                ///< the limits above this robot's ("plantarflexion", "force_limit_n")
  double received_at = 0.0;  ///< Unix s
};

/// A patient of the clinic named by clinic id (docs/clinic.md): the store instance that
/// registered them and their id there, and that robot's device id as the clinic last saw it.
struct ClinicPatientRef {
  std::string origin_instance;
  std::int64_t local_id = 0;
  std::string robot;
};

/// The most a patient's limits may be on this device: its hard ROM limits and its force limit.
/// Limits from the clinic (another robot, maybe another model with wider ones) are clamped to
/// them when imported (docs/clinic.md, "Patients across robots").
struct LimitCeiling {
  core::RomLimits rom;  ///< rad
  double force_limit_n = 0.0;
};

/// A clinic limit this device could not take: above its ceiling, so the ceiling applies.
struct ClampedLimit {
  std::string limit;    ///< "plantarflexion", ..., "force_limit_n"
  double clinic = 0.0;  ///< the clinic's value (deg, N)
  double device = 0.0;  ///< this device's ceiling, which applies (deg, N)
};

/// A patient's place in the clinic (docs/clinic.md, "The same pseudonym on two robots").
struct ClinicLink {
  /// The robot that registered them, when another one did ("" when this one did).
  std::string from_robot;
  /// Patients of the same pseudonym on other robots, maybe the same person: until a therapist
  /// confirms it, two patients.
  std::vector<ClinicPatientRef> possible_duplicates;
  /// The one a therapist here confirmed as the same person, until the clinic merged them.
  std::optional<ClinicPatientRef> same_person_confirmed;
  /// The clinic's limits this device clamped at the last import that brought limits.
  std::vector<ClampedLimit> clamped;
  /// A raise of the limits from the clinic is held for a therapist here (clinic_raise()).
  bool raise_held = false;
  /// The clinic renamed them to a pseudonym another patient of this robot has: they keep the
  /// one they had here until that one is renamed ("" otherwise).
  std::string pseudonym_taken;
};

/// A record for the clinic's records service (docs/clinic.md, "The outbox"), as the outbox
/// keeps it.
struct OutboxRecord {
  std::string topic;   ///< the DDS topic of its type ("ankle_rehab_SessionSummary")
  std::string sample;  ///< its DDS sample as JSON (every field by its IDL name)
};

/// A record kept in the outbox until the clinic's records service acknowledges it.
struct OutboxEntry {
  std::int64_t seq = 0;
  std::string topic;   ///< the DDS topic of its type ("ankle_rehab_SessionSummary")
  std::string sample;  ///< its DDS sample as JSON (every field by its IDL name)
};

/// 1-64 letters, digits, '_', '-', '.' or '@': nothing that could forge a log line.
[[nodiscard]] bool valid_user_name(std::string_view name) noexcept;

class Store {
 public:
  /// Opens (creating) the database at `path` and migrates it to the current schema.
  explicit Store(const std::string& path);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  [[nodiscard]] int schema_version();
  /// The UUID made with this database (or at its upgrade to schema 10), never changed: the
  /// robot's record on DDS (DeviceIdentity2.store_instance, docs/clinic.md).
  [[nodiscard]] std::string instance_uuid();
  /// PRAGMA integrity_check == "ok".
  [[nodiscard]] bool integrity_ok();

  // Users and tokens.
  /// Throws StoreError when the name is taken or the password is shorter than 8 characters.
  User add_user(const std::string& name, Role role, const std::string& password);
  [[nodiscard]] std::int64_t user_count();
  /// The user when the password matches (constant-time verify), else nothing.
  [[nodiscard]] std::optional<User> check_password(const std::string& name,
                                                   const std::string& password);
  IssuedToken issue_token(const User& user, double lifetime_s);
  [[nodiscard]] std::optional<User> user_for_token(const std::string& token);
  /// When a valid token expires (Unix s); nothing when it is unknown, expired or revoked.
  [[nodiscard]] std::optional<double> token_expires_at(const std::string& token);
  /// user_for_token from memory only, and only when no other thread is changing the token
  /// cache at that moment (it has a lock of its own, never held across a database call): for
  /// the I/O threads (the e-stop's log line, a body's deadline), which must not wait
  /// (docs/security.md). Nothing when the token is unknown, not cached, or the cache is busy.
  [[nodiscard]] std::optional<User> cached_user_for_token(const std::string& token);
  void revoke_token(const std::string& token);
  /// Every account, by name.
  [[nodiscard]] std::vector<Account> accounts();
  /// Disables or enables an account and/or resets its password. Disabling ends every token of
  /// the account, a password reset every one but `change.keep_token`. The last enabled admin
  /// cannot be disabled (checked and changed atomically). Throws StoreError for a short password.
  AccountChangeResult change_account(const std::string& name, const AccountChange& change);

  // Patients; the id is assigned here. Throws StoreError when the pseudonym is taken. Their
  // limits' first entry in the history is the creation's (`origin.source` "created").
  Patient add_patient(const Patient& patient,
                      const LimitOrigin& origin = {"", "created", {}, {}, {}});
  [[nodiscard]] std::optional<Patient> patient(std::int64_t id);
  [[nodiscard]] std::vector<Patient> patients();
  /// Replaces the stored patient `id` (the caller merges); nothing when the id is unknown.
  /// With `limits_changed`, the new limits join the patient's history in the same transaction.
  std::optional<Patient> update_patient(std::int64_t id, const Patient& patient,
                                        const std::optional<LimitOrigin>& limits_changed = {});
  /// The answer kept for user `user_id`'s Idempotency-Key `key` (POST /sessions), if any.
  [[nodiscard]] std::optional<StoredResponse> idempotent_response(std::int64_t user_id,
                                                                  const std::string& key);
  /// Keeps the first answer to `key` of `user_id` for at least kIdempotencyKeepS; older keys
  /// go as new ones come.
  void keep_idempotent_response(std::int64_t user_id, const std::string& key,
                                const StoredResponse& response);
  static constexpr double kIdempotencyKeepS = 24.0 * 3600.0;
  /// A patient's limit history, newest first; one entry by its id.
  [[nodiscard]] std::vector<LimitChange> limit_changes(std::int64_t patient_id);
  [[nodiscard]] std::optional<LimitChange> limit_change(std::int64_t id);

  // The clinic's normal ranges (store_goals.cpp): the six directions in core::kRomFields' order.
  [[nodiscard]] std::vector<NormalRange> normal_ranges();
  /// Replaces the ranges of the directions given (each with its own source), in one transaction.
  void set_normal_ranges(const std::vector<NormalRange>& ranges);
  /// The clinic's name on the reports ("" until an admin sets it).
  [[nodiscard]] std::string clinic_name();
  void set_clinic_name(const std::string& name, const std::string& by);
  // A patient's goals, oldest first; the id is assigned here.
  Goal add_goal(const Goal& goal);
  [[nodiscard]] std::vector<Goal> goals(std::int64_t patient_id);
  /// False when the patient has no such goal.
  bool delete_goal(std::int64_t patient_id, std::int64_t goal_id);

  // Saved plans per patient, newest first.
  PlanRecord add_plan(std::int64_t patient_id, const core::PlanSpec& plan);
  [[nodiscard]] std::vector<PlanRecord> plans(std::int64_t patient_id);

  // The clinic's plan library (store_library.cpp), by name; the id is assigned here. Throws
  // StoreError when another plan in use has the name (the schema's unique index).
  LibraryPlan add_library_plan(const LibraryPlan& plan);
  [[nodiscard]] std::vector<LibraryPlan> library_plans(bool with_retired);
  [[nodiscard]] std::optional<LibraryPlan> library_plan(std::int64_t id);
  /// Replaces library plan `plan.id` (the caller merges); `retired_at` 0: now. Nothing when
  /// the id is unknown.
  std::optional<LibraryPlan> update_library_plan(const LibraryPlan& plan);
  /// The steps a library plan's progression has taken for a patient: their completed sessions
  /// of it (per session), or the days before today (the robot's calendar) with one (per day).
  [[nodiscard]] int library_steps(std::int64_t patient_id, std::int64_t library_plan_id,
                                  Progression::Per per);
  /// A therapy session of a library plan (`protocol.library_plan_id`), with its step; and
  /// `continues` as add_session's.
  std::int64_t add_library_session(std::int64_t patient_id, const core::PlanSpec& plan,
                                   core::Side side, const SessionProtocol& protocol,
                                   std::optional<std::int64_t> continues = std::nullopt);
  /// The library plan a session ran, and its step (both empty for any other session).
  [[nodiscard]] SessionProtocol session_protocol(std::int64_t session_id);

  // Sessions: a therapy session runs a plan, an assessment session a range-of-motion
  // assessment. Created in state `created`; returns the id.
  // `side`: the ankle it trains or assesses; `continues`: the stopped session whose remaining
  // repetitions the plan is.
  std::int64_t add_session(std::int64_t patient_id, const core::PlanSpec& plan,
                           core::Side side = core::Side::unknown,
                           std::optional<std::int64_t> continues = std::nullopt);
  std::int64_t add_session(std::int64_t patient_id, const core::AssessmentSpec& assessment,
                           core::Side side = core::Side::unknown);
  /// An active session (isometric or isokinetic, by the spec's kind; its side the spec's).
  std::int64_t add_session(std::int64_t patient_id, const core::ActiveSpec& active);
  /// One more contraction's or stroke's result of an active session.
  void add_active_result(std::int64_t session_id, const core::ActiveResult& result);
  /// The curve of result `result_idx` (0-based, in the order they were added) of an active
  /// session; replaces an earlier one.
  void set_active_curve(std::int64_t session_id, int result_idx, const ActiveCurve& curve);
  /// With its repetitions and safety events.
  [[nodiscard]] std::optional<Session> session(std::int64_t id);
  /// Newest first, without repetitions and events; all patients when patient_id is empty.
  [[nodiscard]] std::vector<Session> sessions(std::optional<std::int64_t> patient_id);
  /// The loop's state: a terminal one (completed, stopped, aborted) also sets ended_at:
  /// `at_unix_s` when given (the time the loop changed state), else now.
  void set_session_state(std::int64_t id, control::SessionState state, double elapsed_s, int cycle,
                         std::optional<double> at_unix_s = std::nullopt);
  /// Who started the session, and when (Unix s).
  void set_session_started(std::int64_t id, const std::string& started_by, double started_unix_s);
  /// The therapist's notes and the patient's pain ratings.
  void set_session_notes(std::int64_t id, const SessionNotes& notes);
  /// Why the session ended: the latched hazards of an abort ("estop", ...), "stop", ...
  void set_session_end_reason(std::int64_t id, const std::string& end_reason);
  /// Corrects the side a session trained or assessed (e.g. of a record migrated as "unknown").
  void set_session_side(std::int64_t id, core::Side side);
  /// The user whose Stop ended the session.
  void set_session_stopped_by(std::int64_t id, const std::string& user);
  /// Replaces an earlier report of the same repetition.
  void add_repetition(std::int64_t session_id, const Repetition& repetition);
  /// An assessment session's result; replaces an earlier one of the same session.
  void set_assessment_result(std::int64_t session_id, const AssessmentResult& result);
  /// A patient's assessment sessions that have a result, newest first (without repetitions
  /// and events).
  [[nodiscard]] std::vector<Session> assessments(std::int64_t patient_id);
  /// Kept with the session it names (event.session_id), if any.
  void add_safety_event(const SafetyEventRecord& event);
  /// Newest first, at most `limit`; all sessions' and none's when session_id is empty.
  [[nodiscard]] std::vector<SafetyEventRecord> safety_events(std::optional<std::int64_t> session_id,
                                                             int limit = 100);
  /// One transaction per batch.
  void add_telemetry(std::int64_t session_id, const std::vector<TelemetryRow>& rows);
  [[nodiscard]] std::vector<TelemetryRow> telemetry(std::int64_t session_id);
  // Audit log (append-only: the schema refuses updates and deletes).
  void add_audit(const AuditEntry& entry);
  /// The entry of a request that proved no identity (no valid token, a failed login): at
  /// most one row per address a minute, whatever the address sends. The first request of a
  /// quiet address is written as it is, at once; those after it within the minute are
  /// counted, and written as one row (action "aggregate", the count, outcomes, actions and
  /// user names tried in `detail`) once the minute is over: at the next audit call after it,
  /// or when the store closes. An address that keeps sending gets one such row a minute.
  /// `entry.at` (0: now) is the clock.
  void add_unverified_audit(const AuditEntry& entry);
  /// Newest first, at most `limit`, older than `before_id` when it is positive (the counts
  /// of minutes that are over written first).
  [[nodiscard]] std::vector<AuditEntry> audit(int limit, std::int64_t before_id = 0);

  // The clinic's outbox (store_outbox.cpp, docs/clinic.md): a record published for the
  // clinic's records service, kept until the service acknowledges it.
  /// Appends a record (its DDS topic and its sample's JSON); returns its sequence number,
  /// larger than every one before (never reused).
  std::int64_t outbox_append(const std::string& topic, const std::string& sample);
  /// Writes a record of the robot's own and its outbox row in one SQLite transaction, so that
  /// after any crash both are kept or neither: `write` makes this store's writes of the record
  /// (calls of this store on this thread, none of which begins a transaction of its own), then
  /// `record` is appended. Throws, keeping neither, when either fails; returns the row's
  /// sequence number (as outbox_append()).
  std::int64_t write_with_outbox(const OutboxRecord& record, const std::function<void()>& write);
  /// The newest sequence number the outbox holds (0: none): what a publisher starting has not
  /// published yet lies beyond it.
  [[nodiscard]] std::int64_t outbox_newest();
  /// Unacknowledged entries with seq > `after`, oldest first, at most `limit`.
  [[nodiscard]] std::vector<OutboxEntry> outbox_pending(std::int64_t after, int limit);
  /// Forgets the entries acknowledged (an unknown or already forgotten seq is no error);
  /// returns how many were still kept.
  int outbox_acknowledge(const std::vector<std::int64_t>& seqs);
  /// How many entries await an acknowledgement.
  [[nodiscard]] std::int64_t outbox_size();

  // The clinic's patients (store_clinic_import.cpp, docs/clinic.md "Patients across robots"):
  // a patient as the records service merged them (ClinicPatient, its record's JSON), imported
  // on the DDS listener's thread. A patient of another robot is made here by pseudonym (no
  // name); a lowering of limits applies at once, a raise is held for a therapist to confirm;
  // each change is in the audit (action "patient.clinic_import", user "clinic").
  enum class ClinicImport { created, updated, unchanged, pseudonym_taken };
  // The clinic's limits are clamped to `ceiling` first (what was clamped is in the audit and
  // clinic_link()).
  ClinicImport import_clinic_patient(const std::string& origin_instance, std::int64_t local_id,
                                     const std::string& record_json, const LimitCeiling& ceiling);
  /// The patient's history from the clinic's other robots (store_clinic_history.cpp, docs/
  /// clinic.md "History from every robot"): the `history` of the same ClinicPatient record,
  /// after import_clinic_patient; replaces what was kept, this robot's own sessions left out.
  void import_clinic_history(const std::string& origin_instance, std::int64_t local_id,
                             const std::string& record_json);
  /// The patient's sessions on the clinic's other robots, newest first (read-only here).
  [[nodiscard]] std::vector<ClinicSession> clinic_sessions(std::int64_t patient_id);
  /// The patient's assessments with a result on the clinic's other robots, newest first, as
  /// sessions of this patient (`robot` set, the id the other robot's; no repetitions).
  [[nodiscard]] std::vector<Session> clinic_assessments(std::int64_t patient_id);
  /// The clinic's raise of the patient's limits held for a therapist, if any.
  [[nodiscard]] std::optional<ClinicRaise> clinic_raise(std::int64_t patient_id);
  /// Applies the held raise (a limit history entry "clinic" by `username`, audited by the
  /// caller); nothing when none is held.
  std::optional<Patient> confirm_clinic_raise(std::int64_t patient_id, const std::string& username);
  /// The patient's place in the clinic (store_clinic_same.cpp); nullopt for no such patient.
  [[nodiscard]] std::optional<ClinicLink> clinic_link(std::int64_t patient_id);
  /// A therapist confirms that the patient and `other` (one of their possible duplicates) are
  /// one person: the confirmation leaves in the outbox for the records service, which merges
  /// them and sends the merged patient back. false (nothing done) when `other` is not one of
  /// the patient's possible duplicates.
  bool confirm_same_person(std::int64_t patient_id, const ClinicPatientRef& other,
                           const std::string& username);

  /// Start-up after a crash: sessions left in a live state are marked "interrupted".
  /// Returns how many.
  int mark_interrupted();

 private:
  void exec(const char* sql);
  void rollback() noexcept;
  /// Runs `change` in a transaction of its own, rolled back when it throws; the caller holds
  /// mutex_.
  template <class Change>
  void in_transaction(Change&& change) {
    exec("BEGIN");
    try {
      change();
      exec("COMMIT");
    } catch (...) {
      rollback();
      throw;
    }
  }
  const std::string& dummy_hash();
  std::once_flag dummy_once_;
  std::string dummy_hash_;
  void migrate();
  /// Recursive: write_with_outbox() holds it across the record's own writes.
  std::recursive_mutex mutex_;
  struct CachedToken {
    User user;
    double expires_at = 0.0;
  };
  /// The token's user and expiry, from the cache or the database; the caller holds mutex_.
  std::optional<CachedToken> find_token(const std::string& token);
  /// Ends every token of `user_id` but `keep_token` (none when empty); the caller holds mutex_.
  void end_tokens(std::int64_t user_id, const std::string& keep_token);
  std::map<std::string, CachedToken> token_cache_;  ///< by token hash, under token_cache_mutex_
  /// token_cache_'s alone, taken inside mutex_ (never the other way round) and held for a map
  /// operation only, so that cached_user_for_token() never waits on the database.
  std::mutex token_cache_mutex_;

  /// One address's unverified requests (add_unverified_audit).
  struct UnverifiedWindow {
    bool open = false;        ///< counting since `start`
    bool noisy = false;       ///< the last window counted some: the next one counts from its first
    double start = 0.0;       ///< Unix s
    double written_at = 0.0;  ///< of the last aggregate row
    std::int64_t count = 0;   ///< counted, not yet written
    double first_at = 0.0, last_at = 0.0;
    std::map<std::string, std::int64_t> outcomes, actions, usernames;
  };
  // The caller holds mutex_.
  void insert_audit(const AuditEntry& entry);
  void sweep_unverified(double now_unix_s);
  void close_unverified(const std::string& address, UnverifiedWindow& w, double now_unix_s);
  /// Writes what the open windows counted (on closing).
  void flush_unverified() noexcept;
  std::map<std::string, UnverifiedWindow> unverified_;  ///< by address
  double unverified_swept_at_ = 0.0;
  sqlite3* db_ = nullptr;
  std::string path_;
};

}  // namespace ankle::store
