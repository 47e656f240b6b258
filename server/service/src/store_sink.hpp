// What the store keeps of the session the hub follows (session::SessionMonitor's findings): its
// start, states and end, repetitions, an assessment's result, every safety event, and a 50 Hz
// telemetry recording written once a second. Storage is not safety: a full disk or a broken
// database never stops the loop or the session; the write is dropped, counted, logged and
// reported to the therapist as a `storage_failed` warning (one per 10 s). Called by the hub
// under its lock.
//
// A record for the clinic (a session's state, repetition and end, a safety event) is kept in the
// clinic's outbox in the transaction of its own writes (a transactional outbox, docs/clinic.md):
// its writes wait from the sink call that reports it to the notification that follows it
// (record()), whose outbox row goes in with them. So no crash keeps one without the other.
//
// A fault-injection point for the tests of a crash (docs/clinic.md, "The outbox"), compiled in
// and inert unless set: with ANKLED_FAULT_EXIT_AFTER_WRITE naming one of the writes below
// ("session end", "safety event", "repetition", "session state", ...), ankled stops dead
// (_exit(kFaultExitCode), nothing flushed, nothing said to DDS) right after the store committed
// the first such write, as a power cut or SIGKILL at that instant would.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ankle/session/session_monitor.hpp"
#include "ankle/store/store.hpp"
#include "notifier.hpp"

namespace ankle::daemon {

class StoreSink {
 public:
  /// The outbox row of a notification that is a clinic record (DeviceService::ClinicRecords).
  using ClinicRecords =
      std::function<std::optional<store::OutboxRecord>(const session::Notification&)>;
  /// `now_s`: the loop's clock, for the warnings' time stamps. `clinic_records` empty: no
  /// clinic outbox (each write is its own, as it comes).
  StoreSink(store::Store& store, Notifier& notifier, std::function<double()> now_s,
            ClinicRecords clinic_records = {});

  void started(const session::MonitoredSession& a);
  void recorded(const session::MonitoredSession& a, const control::TelemetrySample& s);
  void repetition(const session::MonitoredSession& a, const store::Repetition& r);
  void active_result(const session::MonitoredSession& a, const core::ActiveResult& r);
  void active_curve(const session::MonitoredSession& a, int result_idx,
                    const session::ActiveCurve& curve);
  void state_changed(const session::MonitoredSession& a, double elapsed_s, double unix_s);
  void safety_event(const store::SafetyEventRecord& record);
  void finished(const session::MonitoredSession& a, const std::string& reason);
  /// Writes the recording gathered so far (the hub calls it once a second).
  void flush_telemetry(std::uint64_t session_id);
  /// The monitor's notification `n`, which follows the call that reported what it tells: the
  /// writes waiting from that call are written, with `n`'s outbox row when it is a clinic
  /// record, in one transaction.
  void record(const session::Notification& n) noexcept;

  [[nodiscard]] std::uint64_t failures() const noexcept { return failures_; }

  /// ankled's exit status when ANKLED_FAULT_EXIT_AFTER_WRITE stopped it.
  static constexpr int kFaultExitCode = 75;

 private:
  /// A store write: a failure is counted and reported, never thrown.
  template <typename Write>
  void write(const char* what, std::optional<std::uint64_t> session_id, Write&& write) noexcept;
  /// A record's write, waiting for its notification (record()).
  void stage(const char* what, std::optional<std::uint64_t> session_id,
             std::function<void()> write);
  /// The outbox row of a storage warning, alone: there is no record of it.
  void record_warning(const session::StorageWarning& warning) noexcept;

  struct Staged {
    const char* what;
    std::optional<std::uint64_t> session_id;
    std::function<void()> write;
  };

  store::Store& store_;
  Notifier& notifier_;
  std::function<double()> now_s_;
  ClinicRecords clinic_records_;
  std::vector<Staged> staged_;
  /// A session's terminal state's outbox row, held with its staged writes until its end's
  /// notification: the state, the end reason and the result then go in one transaction.
  std::vector<store::OutboxRecord> held_rows_;
  std::vector<store::TelemetryRow> pending_rows_;
  double last_recorded_t_s_ = -1.0;
  std::uint64_t failures_ = 0;
  double last_warning_t_s_ = -1e9;
  std::string exit_after_write_;  ///< ANKLED_FAULT_EXIT_AFTER_WRITE; empty: inert
};

}  // namespace ankle::daemon
