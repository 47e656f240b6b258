#include "store_sink.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <utility>
#include <variant>

#include "ankle/device/log.hpp"
#include "ankle/recording/telemetry_csv.hpp"

namespace ankle::daemon {
StoreSink::StoreSink(store::Store& store, Notifier& notifier, std::function<double()> now_s,
                     ClinicRecords clinic_records)
    : store_(store),
      notifier_(notifier),
      now_s_(std::move(now_s)),
      clinic_records_(std::move(clinic_records)) {
  if (const char* fault = std::getenv("ANKLED_FAULT_EXIT_AFTER_WRITE"); fault != nullptr)
    exit_after_write_ = fault;
}

void StoreSink::started(const session::MonitoredSession& a) {
  pending_rows_.clear();
  last_recorded_t_s_ = -1.0;
  write("session start", a.info.id, [&] {
    store_.set_session_started(static_cast<std::int64_t>(a.info.id), a.info.started_by,
                               a.started_unix_s);
  });
}

void StoreSink::recorded(const session::MonitoredSession& a, const control::TelemetrySample& s) {
  if (last_recorded_t_s_ >= 0.0 &&
      s.t_s - last_recorded_t_s_ < 1.0 / store::kTelemetryRecordHz - 1e-6)
    return;
  last_recorded_t_s_ = s.t_s;
  pending_rows_.push_back(session::recorded_row(s, a.info.axis(), a.started_t_s));
}

void StoreSink::repetition(const session::MonitoredSession& a, const store::Repetition& r) {
  const auto id = static_cast<std::int64_t>(a.info.id);
  stage("repetition", a.info.id, [this, id, r] { store_.add_repetition(id, r); });
  const double elapsed_s = r.report.t_end_s - a.started_t_s;
  stage("progress", a.info.id, [this, id, state = a.state, elapsed_s, done = a.repetitions_done] {
    store_.set_session_state(id, state, elapsed_s, done);
  });
}

void StoreSink::active_result(const session::MonitoredSession& a, const core::ActiveResult& r) {
  write("active result", a.info.id,
        [&] { store_.add_active_result(static_cast<std::int64_t>(a.info.id), r); });
}

void StoreSink::active_curve(const session::MonitoredSession& a, int result_idx,
                             const session::ActiveCurve& curve) {
  write("active curve", a.info.id,
        [&] { store_.set_active_curve(static_cast<std::int64_t>(a.info.id), result_idx, curve); });
}

void StoreSink::state_changed(const session::MonitoredSession& a, double elapsed_s, double unix_s) {
  stage("session state", a.info.id,
        [this, id = static_cast<std::int64_t>(a.info.id), state = a.state, elapsed_s,
         done = a.repetitions_done,
         unix_s] { store_.set_session_state(id, state, elapsed_s, done, unix_s); });
}

void StoreSink::safety_event(const store::SafetyEventRecord& record) {
  std::optional<std::uint64_t> session_id;
  if (record.session_id) session_id = static_cast<std::uint64_t>(*record.session_id);
  stage("safety event", session_id, [this, record] { store_.add_safety_event(record); });
}

void StoreSink::finished(const session::MonitoredSession& a, const std::string& reason) {
  const auto id = static_cast<std::int64_t>(a.info.id);
  flush_telemetry(a.info.id);  // not the clinic's: its own transaction
  stage("session end", a.info.id,
        [this, id, reason] { store_.set_session_end_reason(id, reason); });
  if (a.info.assessment)
    stage("assessment", a.info.id,
          [this, id, result = a.assessment_result()] { store_.set_assessment_result(id, result); });
}

void StoreSink::flush_telemetry(std::uint64_t session_id) {
  write("telemetry", session_id,
        [&] { store_.add_telemetry(static_cast<std::int64_t>(session_id), pending_rows_); });
  pending_rows_.clear();  // dropped on failure: control goes on without the recording
}

void StoreSink::stage(const char* what, std::optional<std::uint64_t> session_id,
                      std::function<void()> write) {
  staged_.push_back({what, session_id, std::move(write)});
}

void StoreSink::record(const session::Notification& n) noexcept {
  if (staged_.empty() && held_rows_.empty() && std::holds_alternative<session::TelemetryNotice>(n))
    return;
  try {
    if (clinic_records_) {
      if (std::optional<store::OutboxRecord> row = clinic_records_(n))
        held_rows_.push_back(std::move(*row));
    }
  } catch (const std::exception& e) {
    // The robot's own record is kept all the same; the clinic's copy cannot be promised.
    log::warn("clinic_record_failed", {{"error", e.what()}});
  } catch (...) {
  }
  // A session's terminal state is followed at once by its end (SessionMonitor::finish): both
  // are written with the end's notification, so no reader finds a stopped assessment without
  // its result (api.assessment did, between the two transactions).
  if (const auto* state = std::get_if<session::SessionStateNotice>(&n);
      state != nullptr && control::is_terminal(state->state))
    return;
  std::vector<Staged> staged = std::exchange(staged_, {});
  std::vector<store::OutboxRecord> rows = std::exchange(held_rows_, {});
  if (rows.empty()) {
    for (Staged& s : staged)
      write(s.what, s.session_id, s.write);
    return;
  }
  // The fault point names any of the transaction's writes.
  const Staged* named = staged.empty() ? nullptr : &staged.front();
  for (const Staged& s : staged)
    if (exit_after_write_ == s.what) named = &s;
  write(named != nullptr ? named->what : "clinic record",
        named != nullptr ? named->session_id : std::nullopt, [&] {
          (void)store_.write_with_outbox(rows.back(), [&] {
            for (const Staged& s : staged)
              s.write();
            for (std::size_t i = 0; i + 1 < rows.size(); ++i)
              (void)store_.outbox_append(rows[i].topic, rows[i].sample);
          });
        });
}

void StoreSink::record_warning(const session::StorageWarning& warning) noexcept {
  try {
    if (!clinic_records_) return;
    if (const std::optional<store::OutboxRecord> row = clinic_records_(warning))
      (void)store_.outbox_append(row->topic, row->sample);
  } catch (...) {  // the store that failed the write fails this too, most likely: counted above
  }
}

template <typename Write>
void StoreSink::write(const char* what, std::optional<std::uint64_t> session_id,
                      Write&& write) noexcept {
  try {
    write();
    if (!exit_after_write_.empty() && exit_after_write_ == what) {
      std::fprintf(stderr, "ankled: ANKLED_FAULT_EXIT_AFTER_WRITE: stopping dead after the %s\n",
                   what);
      _exit(kFaultExitCode);
    }
  } catch (const std::exception&) {
    ++failures_;
    const double now = now_s_();
    if (now - last_warning_t_s_ < 10.0) return;  // one warning per 10 s, not per sample
    last_warning_t_s_ = now;
    log::warn("store_write_failed", {{"what", what}, {"failures", failures_}});
    try {
      session::StorageWarning warning;
      warning.t_s = now;
      if (session_id) warning.session_id = static_cast<std::int64_t>(*session_id);
      warning.message = std::string("the ") + what +
                        " could not be saved: the recording is incomplete (failed writes: " +
                        std::to_string(failures_) + ")";
      record_warning(warning);
      notifier_.post(std::move(warning));
    } catch (...) {  // out of memory while reporting: the count above still tells
    }
  } catch (...) {
    ++failures_;
  }
}

}  // namespace ankle::daemon
