// The daemon's non-real-time side of the control loop: it owns the device stack and the
// real-time loop (LoopDriver), and a hub thread that drains the loop's rings when the loop rings
// for an event and when telemetry is due (100 Hz). The hub's SessionMonitor keeps the latest
// device snapshot and follows the running session; its findings go to the store (StoreSink)
// and to the subscribers (Notifier: the WebSocket hub, DDS). Commands go in through the ring
// and are acknowledged by the loop; the e-stop bypasses the ring. The loop never waits on
// anything here. What it reports are values (device_status.hpp): the API makes the JSON.
//
// A device the master refuses at boot (canopen::BootError) is kept as refused: no loop, no hub,
// nothing on the bus after the refusal, every command and session start refused; GET /device
// and /health say so and why until ankled is restarted (docs/can.md, "A refused device").
//
// This is the one owner of "the active session": starting, pausing, resuming and stopping a
// session are serialised here, so exactly one start wins, every motion the loop runs belongs
// to the session that stop reaches, and the plan the loop points at lives until a later load
// has been acknowledged. A failing store never stops control: the write is dropped, counted
// and reported as a warning.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "ankle/control/control_loop.hpp"
#include "ankle/device/device_stack.hpp"
#include "ankle/device/loop_driver.hpp"
#include "ankle/service/device_status.hpp"
#include "ankle/session/session_monitor.hpp"
#include "ankle/store/store.hpp"

namespace ankle::daemon {

struct BootRefusal;
class Notifier;
class StoreSink;

struct CommandResult {
  bool accepted = false;
  control::Rejection rejection = control::Rejection::none;
  bool timed_out = false;  ///< the loop did not answer in time (should never happen)
  control::SessionState state = control::SessionState::idle;
  bool device_refused = false;  ///< the device was refused at boot: nothing runs
};

class DeviceService : private session::SessionSink {
 public:
  using Listener = std::function<void(const session::Notification& notification)>;
  /// The clinic's outbox row of a notification that is a clinic record (none for the others):
  /// the store keeps it in the transaction of the record itself (docs/clinic.md, "The outbox").
  /// Called on the hub's thread; it must not call back into the service.
  using ClinicRecords =
      std::function<std::optional<store::OutboxRecord>(const session::Notification& notification)>;
  /// `listeners` are subscribed before the hub starts, so that they see every notification from
  /// the first (the boot's `restart` safety event among them). subscribe() later sees only what
  /// follows it. `clinic_records` (empty: no clinic outbox, no DDS) makes each record's outbox
  /// row, from the first record on.
  DeviceService(const DeviceOptions& device, const control::LoopOptions& loop, store::Store& store,
                std::vector<Listener> listeners = {}, ClinicRecords clinic_records = {});
  ~DeviceService() override;
  DeviceService(const DeviceService&) = delete;
  DeviceService& operator=(const DeviceService&) = delete;

  /// What GET /device shows, from the latest telemetry: always answers. May wait for the hub's
  /// lock.
  [[nodiscard]] DeviceStatus status() const;
  /// The version status() would carry now; never waits (the I/O threads check a cached body
  /// against it).
  [[nodiscard]] std::uint64_t status_version() const noexcept {
    return version_.load(std::memory_order_acquire);
  }
  [[nodiscard]] bool simulated() const noexcept { return simulated_; }
  /// The boot's refusal; null when the device booted.
  [[nodiscard]] const BootRefusal* refusal() const noexcept { return refusal_.get(); }
  [[nodiscard]] const core::Kinematics& kinematics() const noexcept { return kinematics_; }
  [[nodiscard]] const safety::SafetyLimits& device_limits() const noexcept { return limits_; }
  /// The control loop's rate (DeviceOptions::rate_hz), booted or refused.
  [[nodiscard]] double loop_rate_hz() const noexcept { return loop_rate_hz_; }
  /// canopen::legs_without_effort of the device's bus: "" when every drive reports its effort.
  [[nodiscard]] const std::string& legs_without_effort() const noexcept {
    return legs_without_effort_;
  }

  /// Sends a device command (home, reset, disable) and waits (≤ 1 s) for the loop's
  /// acknowledgement.
  CommandResult command(control::CommandKind kind);
  /// Pause, resume or stop of stored session `session_id`: wrong_state unless it is the
  /// active session. Serialised with start_session().
  CommandResult session_command(std::int64_t session_id, control::CommandKind kind);
  void estop() noexcept {
    if (stack_) stack_->engine().request_estop();
  }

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
    std::shared_ptr<const core::ActiveProgram> active;  ///< or an active program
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

  /// The typed notifications (ankle/session/notification.hpp): telemetry (≤ 100 Hz), the
  /// session's events, safety events and storage warnings. Called from the hub thread; a
  /// listener must not block (queue instead).
  int subscribe(Listener listener);
  void unsubscribe(int id);

  /// The loop's, the bus's and the service's counters (/metrics).
  [[nodiscard]] DeviceMetrics metrics() const;

 private:
  void hub();
  // session::SessionSink, called by the hub under mutex_.
  void notify(session::Notification notification) override;
  void acknowledged(const control::LoopEvent& ack) override;
  void started(const session::MonitoredSession& a) override;
  void recorded(const session::MonitoredSession& a, const control::TelemetrySample& s) override;
  void repetition(const session::MonitoredSession& a, const store::Repetition& r) override;
  void active_result(const session::MonitoredSession& a, const core::ActiveResult& r) override;
  void active_curve(const session::MonitoredSession& a, int result_idx,
                    const session::ActiveCurve& curve) override;
  void state_changed(const session::MonitoredSession& a, double elapsed_s, double unix_s) override;
  void safety_event(const safety::SafetyEvent& e, const store::SafetyEventRecord& record) override;
  void finished(const session::MonitoredSession& a, const std::string& reason, double elapsed_s,
                double ended_unix_s) override;
  CommandResult submit_and_wait(control::Command c);
  [[nodiscard]] CommandResult refused_result() const noexcept;
  /// The state the loop reported last (idle before the first sample). Under mutex_.
  [[nodiscard]] control::SessionState latest_state() const noexcept;
  void changed() noexcept { version_.fetch_add(1, std::memory_order_release); }

  safety::SafetyLimits limits_;
  double loop_rate_hz_;
  std::string legs_without_effort_;
  bool simulated_;
  core::Kinematics kinematics_;  ///< the API's plan checks need it, booted or refused
  std::chrono::steady_clock::time_point created_ = std::chrono::steady_clock::now();
  std::unique_ptr<const BootRefusal> refusal_;
  std::unique_ptr<DeviceStack> stack_;                               ///< null when refused
  std::shared_ptr<const std::vector<canopen::NodeIdentity>> nodes_;  ///< as they booted
  std::unique_ptr<LoopDriver> driver_;
  std::unique_ptr<Notifier> notifier_;
  std::unique_ptr<StoreSink> store_sink_;

  std::atomic<bool> running_{true};
  std::thread hub_thread_;
  /// Bumped under mutex_ whenever monitor_ changes (status_version()).
  std::atomic<std::uint64_t> version_{1};

  mutable std::mutex mutex_;  // everything below, and the store sink; never taken by the loop
  std::condition_variable acked_;
  std::map<std::uint64_t, control::LoopEvent> acks_;
  std::uint64_t next_command_id_ = 1;
  std::mutex submit_mutex_;   // the command ring has one producer
  std::mutex session_mutex_;  // start/pause/resume/stop of sessions, one at a time
  std::optional<session::SessionMonitor> monitor_;  ///< none when refused

  /// The plan or assessment the loop points at: replaced only once a later load has been
  /// acknowledged.
  std::shared_ptr<const void> loaded_program_;
  /// Programs of loads the loop never answered: it may still take them, so they live on.
  std::vector<std::shared_ptr<const void>> abandoned_programs_;
  std::uint64_t sessions_started_ = 0;
};

}  // namespace ankle::daemon
