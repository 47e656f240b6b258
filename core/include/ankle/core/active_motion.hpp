// The motion of one active program run (active_program.hpp), cycle by cycle: positioning with a
// transfer, the torque's zero at rest, then isometric contractions and rests at a held angle or
// isokinetic strokes at the set speed, then back to neutral. It owns the patient's torque
// estimate (patient_torque.hpp) and scores each contraction or stroke as it ends. Stepped in
// progress time (0 while paused) like an assessment; noexcept and allocation-free.
#pragma once

#include <cstdint>
#include <string_view>

#include "ankle/core/active_program.hpp"
#include "ankle/core/interactive_motion.hpp"
#include "ankle/core/patient_torque.hpp"
#include "ankle/core/transfer.hpp"

namespace ankle::core {

enum class ActivePhase : std::uint8_t {
  positioning,  ///< moving from neutral to the start (isometric: the angle; isokinetic: −end)
  tare,         ///< at rest, the patient relaxed: the torque's zero
  contraction,  ///< isometric: the patient pushes, the angle is held
  rest,         ///< between contractions or before a repetition
  stroke,       ///< isokinetic: moving at the set speed
  interactive,  ///< isotonic, assist-as-needed, active ROM: the patient moves the foot
  returning,    ///< back to neutral
  done,
};
[[nodiscard]] std::string_view to_string(ActivePhase p) noexcept;

class ActiveMotion {
 public:
  ActiveMotion() = default;
  /// At neutral, about to position for `program` (which must outlive the motion).
  explicit ActiveMotion(const ActiveProgram& program) noexcept;

  struct Input {
    double dtau_s = 0.0;  ///< progress time since the last step (0 while paused)
    Vec3 measured_pose = Vec3::Zero();
    Vec3 held_torque_nm = Vec3::Zero();  ///< Jᵀf at the measured pose
    double measured_rate_rad_s = 0.0;    ///< on the program's axis
    /// The largest leg force this cycle as a share of the force limit in force.
    double force_share = 0.0;
    /// At the program's own pace: not paused, nor in a pause's or a resume's ramp. What the
    /// patient does while the foot is slowed or held is not the stroke's (nor the contraction's).
    bool full_pace = true;
  };
  struct Output {
    MotionState setpoint;  ///< on the program's axis
    bool result_ready = false;
    ActiveResult result;  ///< when result_ready
  };
  [[nodiscard]] Output step(const Input& in) noexcept;

  [[nodiscard]] ActivePhase phase() const noexcept { return phase_; }
  [[nodiscard]] bool done() const noexcept { return phase_ == ActivePhase::done; }
  /// The zero could not be taken at rest (the patient pushed through every window): the run
  /// went back to neutral without an exercise, and is not complete.
  [[nodiscard]] bool not_at_rest() const noexcept { return not_at_rest_; }
  /// The patient's filtered torque on the program's axis (0 until tared).
  [[nodiscard]] double patient_torque_nm() const noexcept;
  [[nodiscard]] const PatientTorqueEstimator& estimator() const noexcept { return estimator_; }
  /// The direction the patient is asked to push now (+1, −1; 0 when resting or moving).
  [[nodiscard]] int push_sign() const noexcept;
  /// The contraction or repetition under way (0-based).
  [[nodiscard]] int index() const noexcept {
    return phase_ == ActivePhase::interactive ? interactive_.index() : index_;
  }
  /// Isometric: the angle held now, or next (the program's first until the first is done).
  [[nodiscard]] double held_angle_rad() const noexcept;
  /// The admittance modes' part (stiffness, target, the observer's energy).
  [[nodiscard]] const InteractiveMotion& interactive() const noexcept { return interactive_; }

 private:
  void begin_transfer(double to_rad, ActivePhase next) noexcept;
  void plan_transfer() noexcept;
  void brake(double dt_s) noexcept;
  void begin_stroke(int sign) noexcept;
  void begin_rest() noexcept;
  void begin_contraction() noexcept;
  void finish_result(Output& out) noexcept;
  void next_after_contraction() noexcept;
  void next_after_stroke() noexcept;
  [[nodiscard]] MotionState stroke_state(double t) const noexcept;
  void accumulate(const Input& in, double torque) noexcept;

  const ActiveProgram* program_ = nullptr;
  PatientTorqueEstimator estimator_;
  ActivePhase phase_ = ActivePhase::done;
  ActivePhase after_transfer_ = ActivePhase::done;
  Transfer transfer_;
  double transfer_to_rad_ = 0.0;
  bool braking_ = false;  ///< stopping the foot before the transfer (begin_transfer)
  InteractiveMotion interactive_;
  MotionState state_;
  double phase_t_s_ = 0.0;
  double tare_left_s_ = 0.0;
  bool not_at_rest_ = false;
  int angle_index_ = 0;  ///< isometric: the angle held now (IsometricSpec::angle)
  int direction_ = 0;    ///< isometric: index into the program's directions
  int index_ = 0;
  int sign_ = 1;  ///< isometric: push direction; isokinetic: stroke direction
  double stroke_from_rad_ = 0.0, stroke_length_rad_ = 0.0, stroke_s_ = 0.0;
  // The result being accumulated.
  ActiveResult acc_;
  double torque_sum_ = 0.0, angle_sum_ = 0.0, speed_sum_ = 0.0;
  int samples_ = 0, speed_samples_ = 0;
};

}  // namespace ankle::core
