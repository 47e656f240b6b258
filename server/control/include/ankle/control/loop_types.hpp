// What crosses the real-time boundary of the control loop (docs/architecture.md): commands in,
// telemetry samples and events out, all trivially copyable so they travel through the SPSC rings
// without allocation or locks.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "ankle/core/active_motion.hpp"
#include "ankle/core/assessment.hpp"
#include "ankle/safety/supervisor.hpp"

namespace ankle::core {
class Plan;
}

namespace ankle::control {

/// idle → [homing →] moving_to_neutral → ready → running ⇄ paused → completed | stopped |
/// aborted (docs/architecture.md; homing only while a leg is not homed since power-on). `stopping`
/// is the return to neutral after a stop; `aborted` is a latched safety fault.
enum class SessionState : std::uint8_t {
  idle,               ///< drives disabled
  homing,             ///< CiA 402 homing of the legs not homed since power-on (no patient)
  moving_to_neutral,  ///< enabling the drives, then moving to the neutral pose
  ready,              ///< at neutral, drives enabled, a plan may start
  running,            ///< following the plan
  paused,             ///< decelerating to rest within T_1, or holding
  stopping,           ///< returning to neutral after a stop
  completed,          ///< the plan ran to its end (at neutral, drives enabled)
  stopped,            ///< stopped early, back at neutral
  aborted,            ///< a safety fault latched: quick stop, drives disabled until reset
};
[[nodiscard]] std::string_view to_string(SessionState s) noexcept;
/// Whether a session in this state has ended.
[[nodiscard]] constexpr bool is_terminal(SessionState s) noexcept {
  return s == SessionState::completed || s == SessionState::stopped || s == SessionState::aborted;
}

enum class CommandKind : std::uint8_t {
  load,     ///< take a plan, an assessment or an active program (and the limits)
  home,     ///< enable the drives and move to neutral
  start,    ///< run the loaded plan from the start
  pause,    ///< decelerate within T_1 and hold
  resume,   ///< continue the plan
  stop,     ///< return to neutral and end the session
  reset,    ///< clear a latched fault once the hazard is gone (drives stay disabled)
  disable,  ///< drives disabled, back to idle
};
[[nodiscard]] std::string_view to_string(CommandKind k) noexcept;

struct Command {
  CommandKind kind = CommandKind::pause;
  std::uint64_t id = 0;  ///< echoed in the acknowledgement
  /// For load: owned by the non-real-time side, which keeps it alive until the loop has
  /// acknowledged a later load (the loop may run it until then).
  const core::Plan* plan = nullptr;
  /// For load, instead of a plan: a range-of-motion assessment, owned likewise.
  const core::Assessment* assessment = nullptr;
  /// For load, instead of a plan or an assessment: an active program (isometric,
  /// isokinetic), owned likewise.
  const core::ActiveProgram* active = nullptr;
  std::uint64_t session_id = 0;
  safety::SafetyLimits patient_limits;  ///< for load: narrows the device limits
};

enum class Rejection : std::uint8_t {
  none,
  wrong_state,     ///< the command does not apply in the current state
  latched,         ///< a safety fault is latched: reset first
  hazard_present,  ///< reset refused while the hazard persists
  no_plan,         ///< start without a loaded plan or assessment
  /// home while a leg needs CiA 402 homing and the strap is closed (or not known yet):
  /// homing is for an empty device
  strap_closed,
};
[[nodiscard]] std::string_view to_string(Rejection r) noexcept;

enum class EventKind : std::uint8_t { command_ack, state_changed, safety, assessment, active };

struct LoopEvent {
  EventKind kind = EventKind::state_changed;
  double t_s = 0.0;
  std::uint64_t session_id = 0;
  // command_ack
  std::uint64_t command_id = 0;
  CommandKind command = CommandKind::pause;
  Rejection rejection = Rejection::none;
  // state_changed (and the state after an ack)
  SessionState from = SessionState::idle, to = SessionState::idle;
  // safety
  safety::SafetyEvent safety;
  // assessment: one direction of an assessment ended
  core::DirectionResult assessment;
  // active: one contraction or stroke of an active program ended
  core::ActiveResult active;
};

/// One control cycle, as measured and commanded. Angles in rad, lengths in m, forces in N.
struct TelemetrySample {
  std::uint64_t cycle = 0;
  double t_s = 0.0;       ///< loop time
  double plan_t_s = 0.0;  ///< time along the plan (stands still while paused)
  std::uint64_t session_id = 0;
  SessionState state = SessionState::idle;
  int repetition = -1;  ///< the plan cycle being run, -1 outside a plan
  bool warmup = false;
  double speed_scale = 0.0;  ///< 1 on the plan, ramping to 0 during a pause
  std::array<double, 3> planned_pose_rad{}, planned_rate_rad_s{}, planned_accel_rad_s2{};
  std::array<double, 3> measured_pose_rad{}, measured_rate_rad_s{};
  std::array<double, 3> commanded_displacement_m{}, actual_displacement_m{};
  std::array<double, 3> force_n{};
  /// The torque the legs hold against the patient on (α, β, γ), N·m (Jᵀ f).
  std::array<double, 3> torque_nm{};
  /// In an assessment: the direction being assessed (+1, −1; 0 otherwise) and the patient's
  /// resistance in it (the torque against the motion less its zero at neutral), N·m; in an
  /// isotonic program (`resisting`) the set resistance.
  std::int8_t assessment_sign = 0;
  double resistance_nm = 0.0;
  /// In an active program: its phase, the direction the patient is asked to push (+1, −1; 0
  /// resting or moving), the contraction or repetition under way, the patient's filtered
  /// torque on the program's axis (N·m, their sign) and the target (isometric: the angle
  /// held, rad; isokinetic: the set speed, rad/s; isotonic and active ROM: the admittance's
  /// angle, rad; assist-as-needed: the plan's angle, rad); in the admittance modes the virtual
  /// spring's stiffness (assist-as-needed), the passivity observer's energy and whether its
  /// controller damps.
  bool active = false;
  core::ActivePhase active_phase = core::ActivePhase::done;
  std::int8_t push_sign = 0;
  int active_index = 0;
  double patient_torque_nm = 0.0;
  double active_target = 0.0;
  double active_stiffness_nm_rad = 0.0;
  double active_energy_j = 0.0;
  bool passivity_damping = false;
  /// An active program's zero found the patient pushing (or the foot moving) in every window it
  /// tried: it stopped without an exercise (docs/training-modes.md, "The zero at rest").
  bool not_at_rest = false;
  /// Isotonic (push against resistance): resistance_nm is the set resistance τ_resist, N·m,
  /// the torque the patient's push must exceed before the foot moves.
  bool resisting = false;
  std::array<std::uint16_t, 3> statusword{};
  /// Each node's NMT state (drives 1–3, the I/O node) as its heartbeat said: CiA 301 values.
  std::array<std::uint8_t, 4> nmt_state{};
  bool strap_closed = false, stop_pressed = false, buckle_powered = false;
  bool io_known = false;  ///< the I/O node has reported its inputs (strap, stop button)
  /// Some leg's length is not known: an incremental encoder not homed since power-on, so
  /// `home` runs CiA 402 homing first, which wants the strap open and the foot out.
  bool homing_needed = false;
  bool latched = false;
  std::uint64_t latched_hazards = 0;  ///< bit i: safety::Hazard(i) latched
};

}  // namespace ankle::control
