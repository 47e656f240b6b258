// The daemon's non-real-time side of the control loop: it owns the device stack and the
// real-time loop (LoopDriver), and a hub thread that drains the loop's rings when the loop rings
// for an event and when telemetry is due (100 Hz). The hub's SessionMonitor keeps the latest
// device snapshot and follows the running session; this class is its sink: the store (session
// states, repetitions, safety events, a 50 Hz telemetry recording) and the subscribers (the
// WebSocket hub, DDS). Commands go in through the ring and are acknowledged by the loop; the
// e-stop bypasses the ring. The loop never waits on anything here.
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
#include "ankle/device/device_stack.hpp"
#include "ankle/device/loop_driver.hpp"
#include "ankle/session/session_monitor.hpp"
#include "ankle/store/store.hpp"

namespace ankle::daemon {

struct CommandResult {
  bool accepted = false;
  control::Rejection rejection = control::Rejection::none;
  bool timed_out = false;  ///< the loop did not answer in time (should never happen)
  control::SessionState state = control::SessionState::idle;
};

class DeviceService : private session::SessionSink {
 public:
  DeviceService(const DeviceOptions& device, const control::LoopOptions& loop, store::Store& store);
  ~DeviceService() override;
  DeviceService(const DeviceService&) = delete;
  DeviceService& operator=(const DeviceService&) = delete;

  /// GET /device: always answers, from the latest telemetry. `session` describes the active
  /// session (patient, plan, progress), so that a reloaded or second tablet finds it.
  [[nodiscard]] nlohmann::json device_json() const;
  /// device_json() serialised, built at most once per change of what it shows (a drain of the
  /// loop's rings, a session followed or forgotten). May wait for the hub's lock.
  [[nodiscard]] std::shared_ptr<const std::string> device_body() const;
  /// The body device_body() built last, if nothing it shows has changed since and it is at
  /// most `max_age_s` old ("live" is judged by its age); null otherwise. Never waits: the I/O
  /// threads answer GET /device with it.
  [[nodiscard]] std::shared_ptr<const std::string> current_device_body(
      double max_age_s) const noexcept;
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
  /// What a session runs: a plan, or a range-of-motion assessment.
  struct SessionProgram {
    std::shared_ptr<const core::Plan> plan;
    std::shared_ptr<const core::Assessment> assessment;
  };
  /// Loads `program` for stored session `session_id` (with `limits`: the patient's, or an
  /// assessment's) and starts it.
  CommandResult start_session(std::int64_t session_id, const SessionProgram& program,
                              const safety::SafetyLimits& limits, const SessionPeople& people);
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
  // session::SessionSink, called by the hub under mutex_.
  void notify(const std::string& topic, const nlohmann::json& params) override;
  void acknowledged(const control::LoopEvent& ack) override;
  void started(const session::MonitoredSession& a) override;
  void recorded(const session::MonitoredSession& a, const control::TelemetrySample& s) override;
  void repetition(const session::MonitoredSession& a, const store::Repetition& r,
                  const nlohmann::json& report) override;
  void state_changed(const session::MonitoredSession& a, double elapsed_s, double unix_s) override;
  void safety_event(const safety::SafetyEvent& e, std::optional<std::uint64_t> session_id,
                    const nlohmann::json& notification) override;
  void finished(const session::MonitoredSession& a, const std::string& reason, double elapsed_s,
                double ended_unix_s, const nlohmann::json& assessment_result) override;
  void flush_telemetry(std::int64_t session_id);
  void publish(const std::string& topic, const nlohmann::json& params);
  CommandResult submit_and_wait(control::Command c);
  [[nodiscard]] nlohmann::json device_json_locked() const;  ///< under mutex_
  /// The state the loop reported last (idle before the first sample). Under mutex_.
  [[nodiscard]] control::SessionState latest_state() const noexcept;
  /// A store write from the hub: a failure is counted and reported, never thrown.
  template <typename Write>
  void store_write(const char* what, Write&& write) noexcept;

  store::Store& store_;
  safety::SafetyLimits limits_;
  std::unique_ptr<DeviceStack> stack_;
  nlohmann::json nodes_;  ///< what the nodes reported at boot (GET /device `nodes`)
  std::unique_ptr<LoopDriver> driver_;

  std::atomic<bool> running_{true};
  std::thread hub_thread_;

  /// GET /device's body and what it showed: `shown` is bumped under mutex_ whenever monitor_
  /// changes, so a body built under mutex_ with the same count is current.
  struct DeviceBody {
    std::uint64_t shown = 0;
    double built_s = 0.0;
    std::string text;
  };
  std::atomic<std::uint64_t> shown_{1};
  mutable std::atomic<std::shared_ptr<const DeviceBody>> device_body_;

  mutable std::mutex mutex_;  // everything below; never taken by the loop
  std::condition_variable acked_;
  std::map<std::uint64_t, control::LoopEvent> acks_;
  std::uint64_t next_command_id_ = 1;
  std::mutex submit_mutex_;   // the command ring has one producer
  std::mutex session_mutex_;  // start/pause/resume/stop of sessions, one at a time
  session::SessionMonitor monitor_;

  /// The 50 Hz recording of the followed session, written to the store once a second.
  std::vector<store::TelemetryRow> pending_rows_;
  double last_recorded_t_s_ = -1.0;
  /// The plan or assessment the loop points at: replaced only once a later load has been
  /// acknowledged.
  std::shared_ptr<const void> loaded_program_;
  /// Programs of loads the loop never answered: it may still take them, so they live on.
  std::vector<std::shared_ptr<const void>> abandoned_programs_;
  std::uint64_t store_failures_ = 0;
  double last_store_warning_t_s_ = -1e9;

  /// Notifications made under the lock, published by the hub after it lets go.
  std::vector<std::pair<std::string, nlohmann::json>> outbox_;
  std::map<int, Listener> listeners_;
  int next_listener_ = 1;
  std::uint64_t sessions_started_ = 0;
};

}  // namespace ankle::daemon
