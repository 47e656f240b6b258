// The control loop's per-cycle logic (docs/architecture.md): commands in, master poll, the session
// state machine (the move to neutral, plan with warm-up and holds or a range-of-motion assessment,
// pause within T_1, resume, return to neutral), IK, CiA 402 enabling with the target latched to the
// actual position, the safety check through DeviceGuard, RPDOs and SYNC out, telemetry and events
// out. cycle() is noexcept and allocation-free; the non-real-time side talks to it only through
// lock-free rings and atomics. Who calls cycle() decides the clock: ControlLoop (real time) or a
// simulated-time driver.
#pragma once

#include <atomic>
#include <cstdint>

#include "ankle/canopen/homing.hpp"
#include "ankle/canopen/master.hpp"
#include "ankle/control/device_guard.hpp"
#include "ankle/control/loop_types.hpp"
#include "ankle/core/active_motion.hpp"
#include "ankle/core/assessment.hpp"
#include "ankle/core/kinematics.hpp"
#include "ankle/core/plan.hpp"
#include "ankle/core/transfer.hpp"
#include "ankle/rt/doorbell.hpp"
#include "ankle/rt/spsc_ring.hpp"
#include "ankle/safety/supervisor.hpp"

namespace ankle::control {

/// A cycle this much later than its period is a stall the motion restarts from rest after
/// (SessionEngine::restart_after_stall): the drives held their last target through it.
inline constexpr double kStallRestartS = 0.010;

struct EngineConfig {
  core::TransferLimits transfer;  ///< the move to neutral, return to neutral, rejoining a plan
  double enable_timeout_s = 1.0;  ///< the move to neutral gives up when the drives do not enable
  double min_pause_ramp_s = 0.2;  ///< pause/resume ramp: T_1, but never shorter than this
  /// The drives' position-loop stiffness (N/m; 0: rigid, nothing to compensate). In an active
  /// program each leg's target is lengthened by its measured force over it, so that the
  /// patient's push does not deflect the foot plate off the angle held or the set speed
  /// (docs/training-modes.md). Passive sessions are not compensated.
  double drive_stiffness_n_per_m = 0.0;
};

class SessionEngine {
 public:
  /// `cycle_s`: the period the engine is cycled at (the device stack's loop rate; the
  /// real-time loop runs at it, ControlLoop).
  SessionEngine(canopen::Master& master, const core::Kinematics& kinematics,
                safety::Supervisor& supervisor, double cycle_s,
                const EngineConfig& config = {}) noexcept;
  [[nodiscard]] double cycle_s() const noexcept { return cycle_s_; }

  /// One control cycle at loop time t (s, increasing). Real-time safe.
  void cycle(double t_s) noexcept;

  // --- Non-real-time side. submit() has one producer: callers serialise among themselves.
  /// False when the command ring is full (the caller reports it; nothing is queued).
  [[nodiscard]] bool submit(const Command& command) noexcept;
  /// Emergency stop: never queued behind commands, taken at the start of the next cycle.
  /// Any thread.
  void request_estop() noexcept { estop_requested_.store(true, std::memory_order_release); }
  /// The controlling client's keep-alive, in loop time (feeds the dead-man).
  void keepalive(double t_s) noexcept { keepalive_s_.store(t_s, std::memory_order_release); }
  /// Armed, the dead-man pauses a running session when no keep-alive came for the dead-man
  /// time. The daemon arms it for good: every session has
  /// one, whether or not a tablet holds control.
  void arm_deadman(bool armed) noexcept { deadman_armed_.store(armed, std::memory_order_release); }
  [[nodiscard]] bool pop_telemetry(TelemetrySample& s) noexcept { return telemetry_.try_pop(s); }
  [[nodiscard]] bool pop_event(LoopEvent& e) noexcept { return events_.try_pop(e); }
  /// Rung after every event the loop pushes (not per telemetry sample): the consumer of the
  /// rings waits on it instead of polling for acknowledgements.
  [[nodiscard]] rt::Doorbell& event_doorbell() noexcept { return event_doorbell_; }
  [[nodiscard]] std::uint64_t dropped_telemetry() const noexcept {
    return dropped_telemetry_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] std::uint64_t dropped_events() const noexcept {
    return dropped_events_.load(std::memory_order_relaxed);
  }

  // --- Loop thread only (or after it stopped).
  [[nodiscard]] SessionState state() const noexcept { return state_; }
  /// The legs' CiA 402 homing (engine_homing.cpp) and whether every leg is homed: a leg with an
  /// incremental encoder is not until homed since power-on, one with an absolute encoder is.
  [[nodiscard]] const canopen::HomingSequence& homing() const noexcept { return homing_; }
  [[nodiscard]] bool pose_trusted() const noexcept;
  [[nodiscard]] std::uint64_t cycles() const noexcept { return cycle_count_; }

  static constexpr std::size_t kTelemetryCapacity = 4096;
  static constexpr std::size_t kEventCapacity = 1024;
  static constexpr std::size_t kCommandCapacity = 64;

 private:
  enum class Phase : std::uint8_t { hold, enabling, homing, plan, assess, active, transfer };
  enum class AfterTransfer : std::uint8_t { ready, stopped, paused_off_plan, rejoin_plan };

  void handle(const Command& c, double t_s) noexcept;
  /// Clears the latch when the hazards are gone (the reset's last step).
  Rejection finish_reset(double t_s) noexcept;
  /// A reset that started nodes again waits for them to report operational and to answer
  /// SYNC, then finishes (or is refused at its deadline).
  void continue_reset(double t_s) noexcept;
  void ack(const Command& c, Rejection r, double t_s) noexcept;
  void set_state(SessionState s, double t_s) noexcept;
  void push_event(const LoopEvent& e) noexcept;
  /// An event of this cycle's session: its kind, time, session id and state (from = to).
  [[nodiscard]] LoopEvent event(EventKind kind, double t_s) const noexcept;
  void begin_transfer(const core::Pose& target, AfterTransfer after) noexcept;
  void begin_ramp(double to) noexcept;
  /// After a cycle late by more than kStallRestartS: the motion starts again from rest.
  void restart_after_stall() noexcept;
  void advance(double t_s) noexcept;
  /// The speed scale's pause/resume ramp, for a plan and an assessment alike.
  void update_scale() noexcept;
  /// One cycle of an assessment: its motion, the result of a direction, its end.
  void advance_assessment(double dt_s, double t_s) noexcept;
  /// A one-axis program's setpoint (the assessment's, an active program's), scaled by the
  /// pause/resume ramp; the other axes held at neutral.
  void set_one_axis_setpoint(int axis, const core::MotionState& ms) noexcept;
  /// The end of a one-axis program's cycle: `end` (completed, or stopped for an active program
  /// whose zero found no rest) when it is done, held when paused at rest.
  void finish_one_axis_step(bool done, double t_s,
                            SessionState end = SessionState::completed) noexcept;
  /// Moves to neutral and back to a plan: at the assessment's pace while one is loaded.
  [[nodiscard]] core::TransferLimits transfer_limits() const noexcept;
  [[nodiscard]] double assessment_pause_ramp_s() const noexcept;
  /// One cycle of an active program (active_session.cpp): its motion, each contraction's or
  /// stroke's result, its end.
  void advance_active(double dt_s, double t_s) noexcept;
  [[nodiscard]] double active_pause_ramp_s() const noexcept;
  /// The phase a program runs in: plan, assess or active.
  [[nodiscard]] Phase program_phase() const noexcept;
  /// The supervisor's bounds for the active program loaded (active_session.cpp).
  [[nodiscard]] safety::ActiveBounds active_bounds() const noexcept;
  /// The legs' deflection under their measured forces (EngineConfig::drive_stiffness_n_per_m).
  [[nodiscard]] core::Vec3 deflection_m() const noexcept;
  /// The active program's part of a telemetry sample.
  void publish_active(TelemetrySample& s) const noexcept;
  /// Homing (engine_homing.cpp): begins with the drives enabled, steps the sequence (which
  /// commands the drives itself), then moves to neutral once every leg is homed; the
  /// supervisor's bounds for it in commanded_.
  void begin_homing(double t_s) noexcept;
  void advance_homing(double t_s) noexcept;
  void set_homing_commanded(double t_s) noexcept;
  void drive_outputs(bool enabled_states) noexcept;
  void react(const safety::Verdict& v, double t_s) noexcept;
  void publish(double t_s) noexcept;
  [[nodiscard]] bool all_enabled() const noexcept;
  /// The pause/resume ramp length for a plan (computed when it is loaded).
  [[nodiscard]] double pause_ramp_for(const core::Plan* plan) const noexcept;
  static constexpr double kMaxPauseRampS = 10.0;

  canopen::Master& master_;
  const core::Kinematics& kinematics_;
  safety::Supervisor& supervisor_;
  double cycle_s_;
  EngineConfig config_;
  DeviceGuard guard_;

  rt::SpscRing<Command, kCommandCapacity> commands_;
  rt::SpscRing<TelemetrySample, kTelemetryCapacity> telemetry_;
  rt::SpscRing<LoopEvent, kEventCapacity> events_;
  rt::Doorbell event_doorbell_;
  std::atomic<bool> estop_requested_{false};
  std::atomic<double> keepalive_s_{0.0};
  std::atomic<bool> deadman_armed_{false};
  std::atomic<std::uint64_t> dropped_telemetry_{0}, dropped_events_{0};

  SessionState state_ = SessionState::idle;
  Phase phase_ = Phase::hold;
  const core::Plan* plan_ = nullptr;
  const core::Assessment* assessment_ = nullptr;  ///< loaded instead of a plan
  core::AssessmentMotion assessment_motion_;
  const core::ActiveProgram* active_ = nullptr;  ///< loaded instead of a plan or assessment
  core::ActiveMotion active_motion_;
  double pause_ramp_s_ = 0.0;  ///< pause_ramp_for(plan_)
  bool plan_fresh_ = false;    ///< loaded and not yet run
  std::uint64_t session_id_ = 0;
  double last_t_s_ = 0.0;
  bool has_last_t_ = false;
  std::uint64_t cycle_count_ = 0;

  // Along the plan: plan time advances at speed_scale; pause/resume ramp the scale.
  double tau_s_ = 0.0;
  double scale_ = 0.0, scale_rate_ = 0.0;
  double ramp_from_ = 0.0, ramp_to_ = 0.0, ramp_t0_s_ = 0.0, ramp_len_s_ = 0.0;
  bool ramping_ = false;
  int repetition_ = -1;

  core::Transfer transfer_;
  double transfer_t0_s_ = 0.0;
  /// The motions' clock (cycle()): ramps and transfers start and run on it, and the plan's
  /// and the assessment's progress moves by its step.
  double motion_t_s_ = 0.0;
  double motion_step_s_ = 0.0;
  AfterTransfer after_transfer_ = AfterTransfer::ready;
  bool off_plan_ = false;  ///< paused away from the plan's pose (after a load reversal)
  bool reversing_ = false;
  double enable_deadline_s_ = 0.0;

  bool reset_pending_ = false;
  Command pending_reset_;
  double reset_deadline_s_ = 0.0;
  /// How long a reset waits for nodes it started again (their heartbeats come every 100 ms).
  static constexpr double kReestablishS = 0.5;

  canopen::HomingSequence homing_;
  std::array<bool, canopen::kDriveCount> leg_homed_{};
  /// The strap has been open since homing began: the device is empty (no strap_opened).
  bool empty_since_homing_ = false;

  core::TransferState setpoint_;  ///< pose, rate and acceleration commanded this cycle
  Commanded commanded_;
  std::array<std::uint16_t, canopen::kDriveCount> controlwords_{};
};

}  // namespace ankle::control
