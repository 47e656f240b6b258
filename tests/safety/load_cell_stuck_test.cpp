// A load cell that freezes while the legs stand still (docs/safety.md, load_cell_stuck; issue 27's
// adversarial pass: a cell stuck mid-contraction in an isometric hold), on the supervisor alone.
// The patient pushes in seeded random contractions (rise, hold with tremor, fall, rest); the
// legs hold their lengths; each drive's effort is what a real actuator's current loop reports:
// the load through static friction (a play of ±kFrictionN: the screw does not turn, so the
// position loop does not answer, until the load has changed by more than the friction), with
// its own noise, in 1 N steps (1 ‰ of a 1000 N rated force). The cell reads the load with a
// strain gauge's noise in 0.1 N steps. A clean hold never trips; a cell frozen mid-rise trips
// within kStuckEffortCycles cycles of the drive's effort moving SafetyLimits::stuck_effort_n from
// its value at the freeze, and never before.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "ankle/core/units.hpp"
#include "ankle/safety/supervisor.hpp"

namespace ankle::safety {
namespace {

constexpr double kCycle = 0.002;
constexpr double kFrictionN = 10.0;    // static friction of each actuator (a play of ±10 N)
constexpr double kEffortNoiseN = 1.5;  // the drives' current measurement, 1 σ
constexpr std::array<double, 3> kBaseN = {20.0, -15.0, 10.0};
constexpr std::array<double, 3> kNPerNm = {4.0, -2.5, 1.5};  // each leg's share of the torque

/// A patient's isometric contractions, seeded: each rises to 10–40 N·m over 0.3–0.8 s (half a
/// cosine), holds 1–2 s with a physiological tremor (8–12 Hz, 1–3 % of the peak) and a drift,
/// falls over 0.3–0.6 s, then rests 0.5–1.5 s.
class Contractions {
 public:
  explicit Contractions(unsigned seed) : rng_(seed) {
    double t = 0.2;
    while (t < 30.0) {
      Push p;
      p.start_s = t;
      p.peak_nm = uniform(10.0, 40.0) * (uniform(0.0, 1.0) < 0.5 ? 1.0 : -1.0);
      p.rise_s = uniform(0.3, 0.8);
      p.hold_s = uniform(1.0, 2.0);
      p.fall_s = uniform(0.3, 0.6);
      p.tremor_hz = uniform(8.0, 12.0);
      p.tremor_share = uniform(0.01, 0.03);
      pushes_.push_back(p);
      t += p.rise_s + p.hold_s + p.fall_s + uniform(0.5, 1.5);
    }
  }
  [[nodiscard]] double torque_nm(double t) const {
    for (const Push& p : pushes_) {
      const double u = t - p.start_s;
      if (u < 0.0 || u > p.rise_s + p.hold_s + p.fall_s) continue;
      const auto smooth = [](double x) { return 0.5 - 0.5 * std::cos(core::kPi * x); };
      double shape = 1.0;
      if (u < p.rise_s) shape = smooth(u / p.rise_s);
      if (u > p.rise_s + p.hold_s) shape = 1.0 - smooth((u - p.rise_s - p.hold_s) / p.fall_s);
      const double tremor = p.tremor_share * std::sin(2 * core::kPi * p.tremor_hz * u);
      return p.peak_nm * shape * (1.0 + tremor + 0.02 * std::sin(0.7 * u));
    }
    return 0.0;
  }
  /// A moment 30–70 % into a rise, of a contraction that begins before `before_s`.
  [[nodiscard]] double mid_rise_s(double before_s) {
    std::vector<const Push*> early;
    for (const Push& p : pushes_)
      if (p.start_s < before_s) early.push_back(&p);
    const Push& p = *early[static_cast<std::size_t>(uniform(0.0, 0.999) * early.size())];
    return p.start_s + uniform(0.3, 0.7) * p.rise_s;
  }

 private:
  struct Push {
    double start_s, peak_nm, rise_s, hold_s, fall_s, tremor_hz, tremor_share;
  };
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng_); }
  std::mt19937 rng_;
  std::vector<Push> pushes_;
};

/// The device under the patient: legs held at their lengths, cells and drives as above.
struct Hold {
  explicit Hold(unsigned seed) : patient(seed), rng(seed * 7919U + 1U) {}
  Contractions patient;
  std::mt19937 rng;
  std::array<double, 3> effort_n = kBaseN;  // the drives' force through their friction
  /// The measurements at `t`; a leg whose cell froze reads `frozen_n` instead.
  Measurements at(double t, int frozen_leg = -1, double frozen_n = 0.0) {
    std::normal_distribution<double> unit(0.0, 1.0);
    Measurements m;
    m.t_s = t;
    m.in_motion = true;
    m.active = true;
    m.active_bounds.torque_nm = 70.0;
    m.active_bounds.positive_rad = m.active_bounds.negative_rad = 0.1;
    m.active_bounds.speed_rad_s = 0.2;
    m.jacobian = 0.25 * core::Mat3::Identity();  // 300 N on a leg hold 75 N·m
    const double tau = patient.torque_nm(t);
    for (std::size_t i = 0; i < 3; ++i) {
      const double load = kBaseN[i] + kNPerNm[i] * tau;
      effort_n[i] = std::clamp(effort_n[i], load - kFrictionN, load + kFrictionN);
      m.drive_effort_n[i] = std::round(effort_n[i] + kEffortNoiseN * unit(rng));
      m.effort_known[i] = true;
      m.force_n[i] = std::round((load + 0.05 * unit(rng)) * 10.0) / 10.0;
      if (static_cast<int>(i) == frozen_leg) m.force_n[i] = frozen_n;
      m.torque_nm[static_cast<Eigen::Index>(i)] = 0.25 * m.force_n[i];
      m.actual_displacement_m[static_cast<Eigen::Index>(i)] = 0.01 + load * 2e-6;  // 500 N/mm
    }
    m.commanded_displacement_m = m.actual_displacement_m;
    return m;
  }
};

Supervisor ready(const Measurements& m) {
  Supervisor s(SafetyLimits{}, kCycle);
  EXPECT_EQ(s.reset(m), ResetResult::ok);
  SafetyEvent e;
  while (s.pop_event(e)) {
  }
  return s;
}

TEST(LoadCellStuck, ACleanHoldWithAPushingPatientNeverTrips) {
  for (unsigned seed = 1; seed <= 12; ++seed) {
    SCOPED_TRACE(seed);
    Hold hold(seed);
    Supervisor s = ready(hold.at(0.0));
    double t = 0.0;
    for (int k = 0; k < 15000; ++k) {  // 30 s of contractions
      t += kCycle;
      Measurements m = hold.at(t);
      // A single spike of the drive's current measurement (2 cycles) is no frozen cell.
      if (k % 1000 == 500) m.drive_effort_n[k % 3] += 80.0;
      ASSERT_EQ(s.check(m).action, Action::none) << "at " << t << " s";
    }
    SafetyEvent e;
    EXPECT_FALSE(s.pop_event(e));
  }
}

TEST(LoadCellStuck, ACellFrozenMidContractionTripsWithinItsLatencyOfTheEffortMoving) {
  const double limit_n = SafetyLimits{}.stuck_effort_n;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    SCOPED_TRACE(seed);
    Hold hold(seed);
    const int leg = static_cast<int>(seed % 3);
    const auto l = static_cast<std::size_t>(leg);
    const double freeze_s = hold.patient.mid_rise_s(20.0);
    Supervisor s = ready(hold.at(0.0));
    double t = 0.0, frozen_n = 0.0, effort_at_freeze_n = 0.0, departed_s = -1.0, clear_s = -1.0,
           trip_s = -1.0;
    bool frozen = false;
    for (int k = 0; k < 15000 && trip_s < 0.0; ++k) {
      t += kCycle;
      Measurements m = hold.at(t, frozen ? leg : -1, frozen_n);
      if (!frozen && t >= freeze_s) {
        frozen = true;
        frozen_n = m.force_n[l];
        effort_at_freeze_n = m.drive_effort_n[l];
      }
      const double moved_n = std::abs(m.drive_effort_n[l] - effort_at_freeze_n);
      if (frozen && departed_s < 0.0 && moved_n > limit_n) departed_s = t;
      // Beyond the effort's noise (4 σ): from here the bound holds every cycle.
      if (frozen && clear_s < 0.0 && moved_n > limit_n + kEffortNoiseN * 4) clear_s = t;
      const Verdict v = s.check(m);
      if (v.action != Action::none) {
        EXPECT_EQ(v.action, Action::quick_stop);
        trip_s = t;
      }
    }
    ASSERT_GT(trip_s, 0.0) << "a cell frozen mid-rise while the legs stand still is never seen";
    ASSERT_GT(departed_s, 0.0);
    EXPECT_GE(trip_s, departed_s + (kStuckEffortCycles - 1) * kCycle - 1e-9)
        << "tripped before the effort said the force had changed";
    // Its latency: kStuckEffortCycles cycles once the effort is beyond the bound for good (or
    // sooner: it tripped before the effort had cleared the bound by its noise).
    if (clear_s > 0.0) EXPECT_LE(trip_s - clear_s, kStuckEffortCycles * kCycle + 1e-9);
    EXPECT_LE(trip_s - departed_s, 0.1) << "the effort dithered at the bound for long";
    SafetyEvent e;
    ASSERT_TRUE(s.pop_event(e));
    EXPECT_EQ(e.kind, Hazard::load_cell_stuck);
    EXPECT_EQ(e.leg, leg);
    EXPECT_EQ(e.quantity, Quantity::force_n);
    EXPECT_GT(e.value, limit_n);
    EXPECT_DOUBLE_EQ(e.limit, limit_n);
    EXPECT_TRUE(s.is_latched(Hazard::load_cell_stuck));
    // Still frozen, the reset is refused.
    EXPECT_EQ(s.reset(hold.at(t + kCycle, leg, frozen_n)), ResetResult::hazard_present);
  }
}

TEST(LoadCellStuck, ADriveEnabledAgainStartsItsEffortAfresh) {
  // A quiet cell on an unloaded leg reads the same 0.1 N for seconds; its drive disabled reports
  // no effort, enabled it holds the platform's weight: the step is the drive's, not the load's.
  Hold hold(5);
  Measurements m = hold.at(0.0);
  m.force_n = {12.3, 12.3, 12.3};
  Supervisor s = ready(m);
  double t = 0.0;
  for (int k = 0; k < 600; ++k) {
    m.t_s = t += kCycle;
    const bool enabled = k < 100 || k >= 300;
    m.effort_known = {enabled, enabled, enabled};
    m.drive_effort_n = {k < 300 ? 12.0 : 60.0, 12.0, 12.0};  // re-enabled under 48 N more
    ASSERT_EQ(s.check(m).action, Action::none) << "at " << t << " s";
  }
  m.t_s = t += kCycle;
  m.drive_effort_n[0] = 100.0;  // while enabled: 40 N away from the new start, for 5 cycles
  for (int k = 0; k < kStuckEffortCycles - 1; ++k) {
    ASSERT_EQ(s.check(m).action, Action::none);
    m.t_s = t += kCycle;
  }
  EXPECT_EQ(s.check(m).action, Action::quick_stop);
}

TEST(LoadCellStuck, WithoutTheDrivesEffortOnlyTheLegsMotionCanShowIt) {
  // The stated fallback (docs/safety.md): a drive without an effort in its PDOs leaves the
  // motion rule alone, which a hold never meets.
  Hold hold(3);
  const double freeze_s = hold.patient.mid_rise_s(20.0);
  Supervisor s = ready(hold.at(0.0));
  double t = 0.0, frozen_n = 0.0;
  bool frozen = false;
  for (int k = 0; k < 15000; ++k) {
    t += kCycle;
    Measurements m = hold.at(t, frozen ? 0 : -1, frozen_n);
    if (!frozen && t >= freeze_s) {
      frozen = true;
      frozen_n = m.force_n[0];
    }
    m.effort_known = {false, false, false};
    ASSERT_EQ(s.check(m).action, Action::none) << "at " << t << " s";
  }
}

}  // namespace
}  // namespace ankle::safety
