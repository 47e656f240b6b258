#include "store_sink.hpp"

#include "ankle/core/units.hpp"
#include "ankle/device/log.hpp"

namespace ankle::daemon {
namespace {

constexpr double kRecordHz = 50.0;

}  // namespace

StoreSink::StoreSink(store::Store& store, Notifier& notifier, std::function<double()> now_s)
    : store_(store), notifier_(notifier), now_s_(std::move(now_s)) {}

void StoreSink::started(const session::MonitoredSession& a) {
  pending_rows_.clear();
  last_recorded_t_s_ = -1.0;
  write("session start", a.info.id, [&] {
    store_.set_session_started(static_cast<std::int64_t>(a.info.id), a.info.started_by,
                               a.started_unix_s);
  });
}

void StoreSink::recorded(const session::MonitoredSession& a, const control::TelemetrySample& s) {
  if (last_recorded_t_s_ >= 0.0 && s.t_s - last_recorded_t_s_ < 1.0 / kRecordHz - 1e-6) return;
  last_recorded_t_s_ = s.t_s;
  store::TelemetryRow row;
  row.t_s = s.t_s - a.started_t_s;
  const auto axis = static_cast<std::size_t>(a.info.axis());
  row.planned_deg = core::rad_to_deg(s.planned_pose_rad[axis]);
  row.measured_deg = core::rad_to_deg(s.measured_pose_rad[axis]);
  for (std::size_t i = 0; i < 3; ++i) {
    row.d_mm[i] = s.actual_displacement_m[i] * 1e3;
    row.f_n[i] = s.force_n[i];
  }
  row.state = std::string(control::to_string(s.state));
  pending_rows_.push_back(std::move(row));
}

void StoreSink::repetition(const session::MonitoredSession& a, const session::RepetitionReport& r,
                           const nlohmann::json& report) {
  const auto id = static_cast<std::int64_t>(a.info.id);
  write("repetition", a.info.id, [&] { store_.add_repetition(id, r.index, report); });
  const double elapsed_s = r.t_end_s - a.started_t_s;
  write("progress", a.info.id, [&] {
    store_.set_session_state(id, std::string(control::to_string(a.state)), elapsed_s,
                             a.repetitions_done);
  });
}

void StoreSink::state_changed(const session::MonitoredSession& a, double elapsed_s, double unix_s) {
  write("session state", a.info.id, [&] {
    store_.set_session_state(static_cast<std::int64_t>(a.info.id),
                             std::string(control::to_string(a.state)), elapsed_s,
                             a.repetitions_done, unix_s);
  });
}

void StoreSink::safety_event(std::optional<std::uint64_t> session_id,
                             const nlohmann::json& notification) {
  std::optional<std::int64_t> session;
  if (session_id) session = static_cast<std::int64_t>(*session_id);
  write("safety event", session_id, [&] { store_.add_safety_event(session, notification); });
}

void StoreSink::finished(const session::MonitoredSession& a, const std::string& reason,
                         const nlohmann::json& assessment_result) {
  const auto id = static_cast<std::int64_t>(a.info.id);
  flush_telemetry(a.info.id);
  write("session end", a.info.id, [&] { store_.set_session_end_reason(id, reason); });
  if (!assessment_result.is_null())
    write("assessment", a.info.id, [&] { store_.set_assessment_result(id, assessment_result); });
}

void StoreSink::flush_telemetry(std::uint64_t session_id) {
  write("telemetry", session_id,
        [&] { store_.add_telemetry(static_cast<std::int64_t>(session_id), pending_rows_); });
  pending_rows_.clear();  // dropped on failure: control goes on without the recording
}

template <typename Write>
void StoreSink::write(const char* what, std::optional<std::uint64_t> session_id,
                      Write&& write) noexcept {
  try {
    write();
  } catch (const std::exception&) {
    ++failures_;
    const double now = now_s_();
    if (now - last_warning_t_s_ < 10.0) return;  // one warning per 10 s, not per sample
    last_warning_t_s_ = now;
    log::warn("store_write_failed", {{"what", what}, {"failures", failures_}});
    try {
      notifier_.post(
          "safety", nlohmann::json{
                        {"kind", "storage_failed"},
                        {"action", "none"},
                        {"warning", true},
                        {"t_s", now},
                        {"session_id", session_id ? nlohmann::json(*session_id) : nlohmann::json()},
                        {"message", std::string("the ") + what +
                                        " could not be saved: the recording is incomplete "
                                        "(failed writes: " +
                                        std::to_string(failures_) + ")"}});
    } catch (...) {  // out of memory while reporting: the count above still tells
    }
  } catch (...) {
    ++failures_;
  }
}

}  // namespace ankle::daemon
