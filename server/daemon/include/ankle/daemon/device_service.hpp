// The daemon's non-real-time side of the control loop: it owns the device stack and the
// real-time loop, and a hub thread that drains the loop's rings when the loop rings for an
// event and when telemetry is due (100 Hz). The hub keeps the latest device snapshot, tracks the
// running session (state, per-repetition reports, safety events and a 50 Hz telemetry recording
// into the store), and hands notifications to subscribers (the WebSocket hub). Commands go in
// through the ring and are acknowledged by the loop; the e-stop bypasses the ring. The loop never
// waits on anything here.
//
// This is the one owner of "the active session": starting, pausing, resuming and stopping a
// session are serialised here, so exactly one start wins, every motion the loop runs belongs
// to the session that stop reaches, and the plan the loop points at lives until a later load
// has been acknowledged. A failing store never stops control: the write is dropped, counted
// and reported as a warning.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "ankle/control/control_loop.hpp"
#include "ankle/daemon/device_stack.hpp"
#include "ankle/json/control_json.hpp"
#include "ankle/session/session_recorder.hpp"
#include "ankle/store/store.hpp"

namespace ankle::daemon {

struct CommandResult {
  bool accepted = false;
  control::Rejection rejection = control::Rejection::none;
  bool timed_out = false;  ///< the loop did not answer in time (should never happen)
  control::SessionState state = control::SessionState::idle;
};

class DeviceService {
 public:
  DeviceService(const DeviceOptions& device, const control::LoopOptions& loop, store::Store& store);
  ~DeviceService();
  DeviceService(const DeviceService&) = delete;
  DeviceService& operator=(const DeviceService&) = delete;

  /// GET /device: always answers, from the latest telemetry. `session` describes the active
  /// session (patient, plan, progress), so that a reloaded or second tablet finds it.
  [[nodiscard]] nlohmann::json device_json() const;
  [[nodiscard]] bool simulated() const noexcept { return stack_->simulated(); }
  [[nodiscard]] const core::Kinematics& kinematics() const noexcept { return stack_->kinematics(); }
  [[nodiscard]] const safety::SafetyLimits& device_limits() const noexcept { return limits_; }

  /// Sends a device command (home, reset, disable) and waits (≤ 1 s) for the loop's
  /// acknowledgement.
  CommandResult command(control::CommandKind kind);
  /// Pause, resume or stop of stored session `session_id`: wrong_state unless it is the
  /// active session. Serialised with start_session().
  CommandResult session_command(std::int64_t session_id, control::CommandKind kind);
  void estop() noexcept { stack_->engine().request_estop(); }

  /// Who a session is for and who starts it.
  struct SessionPeople {
    std::int64_t patient_id = 0;
    std::string patient_pseudonym;  ///< the patient appears in notifications only by this
    std::string started_by;         ///< the user, recorded with the start
  };
  /// Loads `plan` for stored session `session_id` (with the patient's limits) and starts it.
  CommandResult start_session(std::int64_t session_id, std::unique_ptr<core::Plan> plan,
                              const safety::SafetyLimits& patient_limits,
                              const SessionPeople& people);
  /// The stored session the loop is running now, if any.
  [[nodiscard]] std::optional<std::int64_t> active_session() const;

  /// The controlling client's keep-alive (feeds the dead-man, armed in every session).
  void keepalive() noexcept;
  /// Loop time (s), for callers that measure the dead-man time themselves.
  [[nodiscard]] double now_s() const noexcept;

  using Listener = std::function<void(const std::string& topic, const nlohmann::json& params)>;
  /// Topics: "telemetry" (≤ 100 Hz), "session" ({"event":"state"|"repetition"|"summary"}),
  /// "safety". Called from the hub thread; a listener must not block (queue instead).
  int subscribe(Listener listener);
  void unsubscribe(int id);

  /// Prometheus text for the loop and the device.
  [[nodiscard]] std::string metrics_text() const;

 private:
  void hub();
  void on_sample(const control::TelemetrySample& s);
  void on_event(const control::LoopEvent& e);
  void finish_session(double ended_unix_s);
  /// The wall-clock time of a loop time: how hospitals' logs and REST tell when it happened.
  [[nodiscard]] double unix_at(double loop_t_s) const noexcept;
  /// The active session's context for its notifications.
  [[nodiscard]] json::SessionContext session_context() const;
  void publish(const std::string& topic, const nlohmann::json& params);
  CommandResult submit_and_wait(control::Command c);
  /// A store write from the hub: a failure is counted and reported, never thrown.
  template <typename Write>
  void store_write(const char* what, Write&& write) noexcept;

  store::Store& store_;
  safety::SafetyLimits limits_;
  std::unique_ptr<DeviceStack> stack_;
  std::unique_ptr<control::ControlLoop> loop_;
  rt::RealtimeReport realtime_;

  std::atomic<bool> running_{true};
  std::thread hub_thread_;

  mutable std::mutex mutex_;  // everything below; never taken by the loop
  std::condition_variable acked_;
  std::map<std::uint64_t, control::LoopEvent> acks_;
  std::uint64_t next_command_id_ = 1;
  std::mutex submit_mutex_;   // the command ring has one producer
  std::mutex session_mutex_;  // start/pause/resume/stop of sessions, one at a time
  control::TelemetrySample latest_;
  bool has_latest_ = false;
  nlohmann::json recent_faults_ = nlohmann::json::array();

  struct ActiveSession {
    std::int64_t id = 0;
    std::int64_t patient_id = 0;
    std::string patient_pseudonym;
    std::string started_by;  ///< the user who started it
    std::shared_ptr<const core::Plan> plan;
    std::unique_ptr<session::SessionRecorder> recorder;
    bool started = false;  ///< the loop acknowledged its start (set by the hub)
    std::vector<store::TelemetryRow> pending;
    double started_t_s = -1.0;
    double started_unix_s = 0.0;  ///< the start's wall-clock time (REST started_at, DDS)
    double last_recorded_t_s = -1.0;
    control::SessionState state = control::SessionState::ready;
    int cycle = 0;
    int safety_events = 0;
  };
  std::optional<ActiveSession> active_;
  /// The plan the loop points at: replaced only once a later load has been acknowledged.
  std::shared_ptr<const core::Plan> loaded_plan_;
  /// Plans of loads the loop never answered: it may still take them, so they live on.
  std::vector<std::shared_ptr<const core::Plan>> abandoned_plans_;
  std::uint64_t store_failures_ = 0;
  double last_store_warning_t_s_ = -1e9;

  /// Notifications made under the lock, published by the hub after it lets go.
  std::vector<std::pair<std::string, nlohmann::json>> outbox_;
  std::map<int, Listener> listeners_;
  int next_listener_ = 1;
  double last_telemetry_publish_t_s_ = -1.0;
  std::uint64_t sessions_started_ = 0;
};

}  // namespace ankle::daemon
