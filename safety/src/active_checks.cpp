// The supervisor's checks of an active program (supervisor.hpp ActiveBounds, docs/safety.md
// "Active programs"): the mode's speed, the torque per axis within the patient's bound and the
// device's at the pose, the virtual walls, a runaway (measured acceleration beyond the
// commanded) and a spasm (the torque's rise rate). Each on the raw measurements, independent of
// the engine's own torque estimate. Real-time: noexcept, allocation-free.
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "ankle/core/units.hpp"
#include "ankle/safety/supervisor.hpp"
#include "magnitude.hpp"

namespace ankle::safety {
namespace {

/// A first-order low-pass's smoothing factor for one step of dt at cut-off fc.
double smoothing(double dt_s, double cutoff_hz) noexcept {
  const double rc = 1.0 / (2.0 * core::kPi * cutoff_hz);
  return dt_s / (rc + dt_s);
}

}  // namespace

double device_torque_limit_nm(const core::Mat3& jacobian, int axis, double force_limit_n) noexcept {
  // The leg forces of a unit torque on `axis`: Jᵀ f = e → f = J⁻ᵀ e.
  core::Vec3 unit = core::Vec3::Zero();
  unit[axis] = 1.0;
  const core::Vec3 f = jacobian.transpose().partialPivLu().solve(unit);
  const double worst = largest_magnitude(f);
  return worst > 0.0 && std::isfinite(worst) ? force_limit_n / worst : 0.0;
}

void Supervisor::check_active(Verdict& v, const Measurements& m) noexcept {
  const ActiveBounds& b = m.active_bounds;
  const int axis = std::clamp(b.axis, 0, 2);
  // Speed: the mode's limit, never above the device's.
  const double speed_limit =
      std::min(limits_.angular_speed_rad_s, kActiveSpeedMargin * b.speed_rad_s);
  const double speed = largest_magnitude(m.measured_rate_rad_s);
  if (!(speed <= speed_limit))
    raise(v, m, Hazard::speed_exceeded, speed, speed_limit, Action::quick_stop);

  // Torque on every axis: the patient's bound, within the device's at this pose.
  for (int a = 0; a < 3; ++a) {
    const double device = device_torque_limit_nm(m.jacobian, a, limits_.force_n);
    const double bound = std::min(b.torque_nm, device);
    const double torque = std::abs(m.torque_nm[a]);
    if (!(torque <= bound))
      raise(v, m, Hazard::torque_over_limit, torque, bound, Action::quick_stop_release_buckle);
  }

  // Virtual walls: the program's range plus a margin, inside the patient's limits (the ROM
  // check above keeps the patient's own).
  const double q = m.measured_pose[axis];
  const double wall_pos =
      std::min(b.positive_rad + b.wall_margin_rad, limits_.rom.positive_rad(axis));
  const double wall_neg =
      std::min(b.negative_rad + b.wall_margin_rad, limits_.rom.negative_rad(axis));
  // `!(x <= bound)`: a NaN angle fails closed (it passed `q > wall_pos`).
  if (!(q <= wall_pos)) raise(v, m, Hazard::virtual_wall, q, wall_pos, Action::quick_stop);
  if (!(-q <= wall_neg)) raise(v, m, Hazard::virtual_wall, -q, wall_neg, Action::quick_stop);

  // Runaway and spasm need the last cycle.
  ActiveWatch& w = active_watch_;
  const core::Vec3& rate = m.measured_rate_rad_s;
  if (w.has_last) {
    // Two measurements lie sample_dt_s_ apart in the drives' time, under the command sent with
    // the SYNC before the later one's: on the loop's own dt a stall was compared one cycle
    // early (the model braked for the gap while the foot's samples had not seen it yet, and
    // then the other way round), and a late cycle's torque rose over a period it did not span.
    const double sample_dt = sample_dt_s_;
    const double k = smoothing(sample_dt, kRunawayFilterHz);
    w.accel_rad_s2 += k * ((rate - w.rate_rad_s) / sample_dt - w.accel_rad_s2);
    // The commanded speed through the servo's own response (second order, semi-implicit Euler
    // in steps of at most a period: ωn·h ≪ 2). The expected acceleration is the expected
    // speed's change over the samples' interval, as the measured, then through the same low-pass.
    const double wn = 2.0 * core::kPi * kRunawayServoHz;
    const core::Vec3 expected_before = w.expected_rate_rad_s;
    // A period under the command, then the drives hold their last target for the rest of a late
    // interval (a CSP drive, and the simulated ones: docs/can.md); steps end on the boundary
    // between the two (a step across it once held the drives for a whole period on a clock's
    // ordinary jitter, and the model fell behind the foot until it stopped as a runaway).
    const double moving_s = std::min(sample_dt, cycle_s_);
    for (double done = 0.0; done < sample_dt - 1e-12;) {
      const bool holding = done + 1e-12 >= moving_s;
      const double h = std::min(cycle_s_, (holding ? sample_dt : moving_s) - done);
      const core::Vec3 commanded = holding ? core::Vec3::Zero() : w.sample_command_rad_s;
      w.expected_accel_rad_s2 += h * (wn * wn * (commanded - w.expected_rate_rad_s) -
                                      2.0 * kRunawayServoDamping * wn * w.expected_accel_rad_s2);
      w.expected_rate_rad_s += h * w.expected_accel_rad_s2;
      done += h;
    }
    w.commanded_accel_rad_s2 +=
        k * ((w.expected_rate_rad_s - expected_before) / sample_dt - w.commanded_accel_rad_s2);
    // All three axes: one leg running away turns the foot about each of them.
    const double beyond = (w.accel_rad_s2 - w.commanded_accel_rad_s2).norm();
    inputs_.measured_accel_rad_s2 = w.accel_rad_s2[axis];
    inputs_.expected_accel_rad_s2 = w.commanded_accel_rad_s2[axis];
    w.runaway_cycles = !(beyond <= kRunawayAccelRadS2) ? w.runaway_cycles + 1 : 0;  // NaN counts
    if (w.runaway_cycles >= kRunawayCycles)
      raise(v, m, Hazard::runaway, beyond, kRunawayAccelRadS2, Action::quick_stop);
    const core::Vec3 previous = w.torque_nm;
    w.torque_nm += smoothing(sample_dt, kSpasmFilterHz) * (m.torque_nm - w.torque_nm);
    for (int a = 0; a < 3; ++a) {
      const double rise = std::abs(w.torque_nm[a] - previous[a]) / sample_dt;
      if (!(rise <= b.spasm_rate_nm_s))
        raise(v, m, Hazard::spasm, rise, b.spasm_rate_nm_s, Action::quick_stop_release_buckle);
    }
  } else {
    w.torque_nm = m.torque_nm;
    w.commanded_accel_rad_s2 = w.expected_accel_rad_s2 = m.commanded_accel_rad_s2;
    w.expected_rate_rad_s = m.commanded_rate_rad_s;
  }
  w.rate_rad_s = rate;
  w.sample_command_rad_s = m.commanded_rate_rad_s;
  w.has_last = true;
}

}  // namespace ankle::safety
