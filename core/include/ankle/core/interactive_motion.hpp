// The interactive part of the admittance modes (active_program.hpp: isotonic, assist-as-needed,
// active range of motion), cycle by cycle once the torque is tared: the admittance
// (admittance.hpp) driven by the patient's torque gives the setpoint, the passivity observer
// watches it, and each stroke, plan cycle or direction is scored as it ends. ActiveMotion runs
// the positioning, the tare and the way back around it. Stepped in progress time (0 while
// paused); noexcept and allocation-free.
#pragma once

#include "ankle/core/active_program.hpp"
#include "ankle/core/admittance.hpp"

namespace ankle::core {

class InteractiveMotion {
 public:
  InteractiveMotion() = default;
  /// Starts `program` (an admittance kind, outliving the motion) at rest at `angle_rad`.
  void begin(const ActiveProgram& program, double angle_rad) noexcept;

  struct Input {
    double dtau_s = 0.0;           ///< progress time (0 while paused)
    double torque_nm = 0.0;        ///< the patient's filtered torque on the axis
    double raw_torque_nm = 0.0;    ///< unfiltered (the passivity observer's port)
    double robot_torque_nm = 0.0;  ///< the device's torque on the foot on the axis
    double angle_rad = 0.0;        ///< measured, on the axis
    double rate_rad_s = 0.0;       ///< measured, on the axis
    double force_share = 0.0;      ///< the largest leg force as a share of the limit
    /// At the program's own pace: not paused, nor in a pause's or a resume's ramp. What the
    /// patient does while the foot is slowed or held is not the stroke's (nor the contraction's).
    bool full_pace = true;
  };
  struct Output {
    MotionState setpoint;
    bool result_ready = false;
    ActiveResult result;
    bool finished = false;  ///< the protocol is over (or the observer stopped it)
  };
  [[nodiscard]] Output step(const Input& in) noexcept;

  /// The virtual spring's stiffness now (assist-as-needed), N·m/rad.
  [[nodiscard]] double stiffness_nm_rad() const noexcept {
    return admittance_.parameters().stiffness_nm_rad;
  }
  /// The plan's angle now (assist-as-needed), else the setpoint.
  [[nodiscard]] double target_rad() const noexcept { return target_rad_; }
  [[nodiscard]] double energy_j() const noexcept { return observer_.energy_j(); }
  [[nodiscard]] bool passivity_damping() const noexcept { return extra_damping_ > 0.0; }
  /// The direction asked (active ROM) or moving (isotonic), 0 when none.
  [[nodiscard]] int push_sign() const noexcept { return sign_; }
  [[nodiscard]] int index() const noexcept { return index_; }

 private:
  void start_result(int sign) noexcept;
  void accumulate(const Input& in) noexcept;
  void finish_result(Output& out) noexcept;
  void step_isotonic(const Input& in, Output& out) noexcept;
  void step_assist(const Input& in, Output& out) noexcept;
  void step_rom(const Input& in, Output& out) noexcept;

  const ActiveProgram* program_ = nullptr;
  Admittance admittance_;
  PassivityObserver observer_;
  double extra_damping_ = 0.0;
  double t_s_ = 0.0, phase_t_s_ = 0.0;
  double target_rad_ = 0.0;
  int sign_ = 0, index_ = 0, direction_ = 0;
  bool open_ = false;  ///< a result is being accumulated
  // isotonic: the stroke under way
  double stroke_start_rad_ = 0.0, still_s_ = 0.0;
  int strokes_[2] = {0, 0};  ///< per direction: [0] positive, [1] negative
  // the result being accumulated
  ActiveResult acc_;
  double torque_sum_ = 0.0, speed_sum_ = 0.0, steady_push_sum_ = 0.0;
  double error_sq_sum_ = 0.0, stiffness_sum_ = 0.0;
  int samples_ = 0, speed_samples_ = 0;
};

}  // namespace ankle::core
