// The session engine's test fixture: a booted master and the simulated device on simulated
// time, the engine between them, and helpers that submit commands and keep what the rings
// report.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "ankle/canopen/cia402.hpp"
#include "ankle/control/session_engine.hpp"
#include "ankle/core/units.hpp"
#include "support/alloc_counter.hpp"
#include "support/master_config.hpp"
#include "support/sim_rig.hpp"

namespace ankle::control::test_engine {

inline constexpr double kCycle = 0.002;
inline constexpr double kDeg = core::kPi / 180.0;

inline core::PlanSpec short_plan(int cycles = 1) {
  core::PlanSpec s;
  s.profile = core::ProfileKind::blended;
  s.amplitude_rad = 10.0 * kDeg;
  s.omega_max_rad_s = 8.0 * kDeg;
  s.ramp_s = 1.0;
  s.cycles = cycles;
  return s;
}

class EngineTest : public ::testing::Test {
 protected:
  explicit EngineTest(safety::SafetyLimits limits = {}, sim::SimConfig sim = {},
                      const EngineConfig& config = {},
                      canopen::MasterConfig master = test::master_config())
      : rig_({}, std::move(sim), std::move(master)),
        supervisor_(limits, kCycle),
        engine_(rig_.master(), kinematics_, supervisor_, kCycle, config) {}

  /// Runs n cycles (the engine, then the device answers), keeping every event and the last
  /// telemetry sample.
  void run_cycles(int n, bool count_allocations = false) {
    for (int k = 0; k < n; ++k) {
      const double t = rig_.advance(kCycle);
      {
        test::AllocationScope scope;
        engine_.cycle(t);
        if (count_allocations) allocations_ += scope.allocations();
      }
      rig_.step_device();
      drain();
    }
  }
  void run_for(double seconds) { run_cycles(static_cast<int>(std::lround(seconds / kCycle))); }
  /// Runs until the engine reaches `state` (true) or `timeout_s` passes (false).
  bool run_until(SessionState state, double timeout_s) {
    for (double t = 0; t < timeout_s; t += kCycle) {
      run_cycles(1);
      if (last_.state == state) return true;
    }
    return false;
  }
  void drain() {
    TelemetrySample s;
    while (engine_.pop_telemetry(s)) {
      last_ = s;
      samples_.push_back(s);
    }
    LoopEvent e;
    while (engine_.pop_event(e)) {
      if (e.kind == EventKind::command_ack) acks_.push_back(e);
      if (e.kind == EventKind::safety) safety_.push_back(e.safety);
      if (e.kind == EventKind::state_changed) states_.push_back(e.to);
      if (e.kind == EventKind::assessment) assessed_.push_back(e.assessment);
      if (e.kind == EventKind::active) results_.push_back(e.active);
    }
  }
  /// Submits and runs one cycle; returns the acknowledgement's rejection.
  Rejection send(CommandKind kind, const core::Plan* plan = nullptr,
                 const safety::SafetyLimits& patient = {},
                 const core::Assessment* assessment = nullptr) {
    Command c;
    c.kind = kind;
    c.id = ++next_id_;
    c.plan = plan;
    c.assessment = assessment;
    c.session_id = 7;
    c.patient_limits = patient;
    EXPECT_TRUE(engine_.submit(c));
    run_cycles(1);
    for (const LoopEvent& a : acks_)
      if (a.command_id == c.id) return a.rejection;
    ADD_FAILURE() << "no acknowledgement for " << to_string(kind);
    return Rejection::wrong_state;
  }
  /// Submits and runs until the acknowledgement (a reset may wait for nodes to start).
  Rejection send_and_wait(CommandKind kind, double timeout_s) {
    Command c;
    c.kind = kind;
    c.id = ++next_id_;
    EXPECT_TRUE(engine_.submit(c));
    for (double t = 0; t < timeout_s; t += kCycle) {
      run_cycles(1);
      for (const LoopEvent& a : acks_)
        if (a.command_id == c.id) return a.rejection;
    }
    ADD_FAILURE() << "no acknowledgement for " << to_string(kind) << " in " << timeout_s << " s";
    return Rejection::wrong_state;
  }
  /// Reset the start-up latch and home: the engine is then ready at neutral.
  void make_ready() {
    run_for(0.1);  // the I/O node reports the strap
    ASSERT_EQ(send(CommandKind::reset), Rejection::none);
    ASSERT_EQ(send(CommandKind::home), Rejection::none);
    ASSERT_TRUE(run_until(SessionState::ready, 10.0));
  }
  [[nodiscard]] double axis_angle(const std::array<double, 3>& pose) const { return pose[0]; }
  [[nodiscard]] bool has_event(safety::Hazard h) const {
    for (const auto& e : safety_)
      if (e.kind == h) return true;
    return false;
  }

  test::SimRig rig_;
  core::Kinematics kinematics_{core::Geometry::paper_default()};
  safety::Supervisor supervisor_;
  SessionEngine engine_;
  TelemetrySample last_;
  std::vector<TelemetrySample> samples_;
  std::vector<LoopEvent> acks_;
  std::vector<safety::SafetyEvent> safety_;
  std::vector<SessionState> states_;
  std::vector<core::DirectionResult> assessed_;
  std::vector<core::ActiveResult> results_;  ///< an active program's, as each ends
  std::uint64_t next_id_ = 0;
  std::size_t allocations_ = 0;
};

}  // namespace ankle::control::test_engine
