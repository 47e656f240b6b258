// SessionMonitor, the one consumer of the loop's rings for `ankled serve` and `ankled run`: a
// session counts from the loop's acknowledgement of its start, its notifications follow the
// loop's order, its end names the reason, and what it reports does not depend on how often
// the rings are read.
#include "ankle/session/session_monitor.hpp"

#include <gtest/gtest.h>

#include <deque>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include "ankle/core/units.hpp"

namespace ankle::session {
namespace {

using control::EventKind;
using control::SessionState;

struct FakeRings {
  std::deque<control::LoopEvent> events;
  std::deque<control::TelemetrySample> samples;
  bool pop_event(control::LoopEvent& e) {
    if (events.empty()) return false;
    e = events.front();
    events.pop_front();
    return true;
  }
  bool pop_telemetry(control::TelemetrySample& s) {
    if (samples.empty()) return false;
    s = samples.front();
    samples.pop_front();
    return true;
  }
};

/// A session notification in one line: its kind and what it says, for comparing two runs.
std::string describe(const Notification& n) {
  std::ostringstream out;
  out.precision(17);
  if (const auto* s = std::get_if<SessionStateNotice>(&n))
    out << "state " << s->session_id << ' ' << s->patient_pseudonym << ' '
        << control::to_string(s->state) << ' ' << s->cycle << '/' << s->cycles << ' '
        << s->elapsed_s;
  if (const auto* r = std::get_if<RepetitionNotice>(&n))
    out << "repetition " << r->session.id << ' ' << r->repetition.report.index << ' '
        << r->repetition.report.t_end_s << ' ' << r->repetition.ended_unix_s.value_or(-1.0) << ' '
        << r->repetition.report.rom_positive_deg << ' ' << r->session.started_unix_s;
  if (const auto* m = std::get_if<SummaryNotice>(&n))
    out << "summary " << m->session.id << ' ' << control::to_string(m->summary.outcome) << ' '
        << m->summary.repetitions << ' ' << m->summary.duration_s << ' '
        << m->summary.rom_positive_deg << ' ' << m->summary.safety_events << ' ' << m->ended_unix_s;
  return out.str();
}

/// Writes down every call, one line each.
struct LogSink final : SessionSink {
  std::vector<std::string> calls;
  std::vector<Notification> session_notes;
  std::vector<SafetyNotice> safety_notes;
  std::vector<TelemetryNotice> telemetry;
  std::string reason;
  int recorded_samples = 0;
  void notify(Notification n) override {
    const Topic topic = topic_of(n);
    if (topic != Topic::telemetry) calls.push_back("notify " + std::string(to_string(topic)));
    if (auto* t = std::get_if<TelemetryNotice>(&n)) telemetry.push_back(*t);
    if (auto* e = std::get_if<SafetyNotice>(&n)) safety_notes.push_back(*e);
    if (topic == Topic::session) session_notes.push_back(std::move(n));
  }
  void acknowledged(const control::LoopEvent& e) override {
    calls.push_back("ack " + std::string(control::to_string(e.command)));
  }
  void started(const MonitoredSession& a) override {
    calls.push_back("started " + std::to_string(a.info.id));
  }
  void recorded(const MonitoredSession& /*a*/, const control::TelemetrySample& /*s*/) override {
    ++recorded_samples;
  }
  void repetition(const MonitoredSession& /*a*/, const store::Repetition& r) override {
    calls.push_back("repetition " + std::to_string(r.report.index));
  }
  void state_changed(const MonitoredSession& a, double /*elapsed_s*/, double /*unix_s*/) override {
    calls.push_back("state " + std::string(control::to_string(a.state)));
  }
  void safety_event(const safety::SafetyEvent& /*e*/,
                    const store::SafetyEventRecord& record) override {
    calls.push_back("safety " +
                    (record.session_id ? std::to_string(*record.session_id) : std::string("none")));
  }
  void finished(const MonitoredSession& /*a*/, const std::string& why, double /*elapsed_s*/,
                double /*ended_unix_s*/) override {
    reason = why;
    calls.push_back("finished");
  }
};

constexpr double kRateHz = 100.0;

class SessionMonitorTest : public ::testing::Test {
 protected:
  SessionMonitorTest() {
    core::PlanSpec spec = *core::preset("paper");
    spec.cycles = 2;
    spec.warmup_cycles = 0;
    plan_ = std::make_shared<const core::Plan>(spec);
  }

  SessionInfo info(std::uint64_t id = 7) const {
    SessionInfo i;
    i.id = id;
    i.patient_pseudonym = "P-1";
    i.started_by = "therapist";
    i.plan = plan_;
    return i;
  }

  static control::LoopEvent ack(control::CommandKind kind, double t_s, std::uint64_t session,
                                control::Rejection rejection = control::Rejection::none) {
    control::LoopEvent e;
    e.kind = EventKind::command_ack;
    e.command = kind;
    e.t_s = t_s;
    e.session_id = session;
    e.rejection = rejection;
    return e;
  }

  /// One sample of the plan at plan time `plan_t_s`, measured where it was planned.
  control::TelemetrySample sample(double t_s, double plan_t_s, std::uint64_t session,
                                  SessionState state) const {
    control::TelemetrySample s;
    s.t_s = t_s;
    s.plan_t_s = plan_t_s;
    s.session_id = session;
    s.state = state;
    s.repetition = plan_t_s < plan_->duration_s() ? plan_->cycle_at(plan_t_s) : -1;
    const auto axis = static_cast<std::size_t>(plan_->axis());
    s.measured_pose_rad[axis] = plan_->sample(plan_t_s).angle;
    s.planned_pose_rad[axis] = s.measured_pose_rad[axis];
    return s;
  }

  /// The rings of a whole session: ready, the start at t = 1 s, the plan to its end, completed.
  FakeRings whole_session(std::uint64_t id) const {
    FakeRings r;
    r.samples.push_back(sample(0.99, 0.0, id, SessionState::ready));
    r.events.push_back(ack(control::CommandKind::start, 1.0, id));
    const int n = static_cast<int>(plan_->duration_s() * kRateHz);
    for (int k = 0; k <= n; ++k)
      r.samples.push_back(sample(1.0 + k / kRateHz, k / kRateHz, id, SessionState::running));
    r.samples.push_back(
        sample(1.0 + (n + 1) / kRateHz, plan_->duration_s(), id, SessionState::completed));
    return r;
  }

  std::shared_ptr<const core::Plan> plan_;
  core::Kinematics kinematics_{core::Geometry::paper_default()};
};

TEST_F(SessionMonitorTest, ASessionStartsAtTheLoopsAcknowledgementOfItsStart) {
  LogSink sink;
  SessionMonitor monitor(kinematics_, kRateHz, sink);
  monitor.follow(info());
  FakeRings rings;
  rings.samples.push_back(sample(0.5, 0.0, 7, SessionState::ready));
  rings.events.push_back(ack(control::CommandKind::home, 0.4, 7));
  // A start acknowledged for another session, or refused, does not start this one.
  rings.events.push_back(ack(control::CommandKind::start, 0.45, 8));
  rings.events.push_back(
      ack(control::CommandKind::start, 0.46, 7, control::Rejection::wrong_state));
  (void)monitor.drain(rings, 0.5, 1000.5);
  ASSERT_NE(monitor.active(), nullptr);
  EXPECT_FALSE(monitor.active()->started);
  EXPECT_EQ(sink.recorded_samples, 0);
  EXPECT_TRUE(sink.session_notes.empty());

  rings.events.push_back(ack(control::CommandKind::start, 0.6, 7));
  rings.samples.push_back(sample(0.6, 0.0, 7, SessionState::running));
  (void)monitor.drain(rings, 0.7, 1000.7);
  ASSERT_NE(monitor.active(), nullptr);
  EXPECT_TRUE(monitor.active()->started);
  EXPECT_DOUBLE_EQ(monitor.active()->started_t_s, 0.6);
  // Stamped with the wall-clock time it happened, not the time it was read.
  EXPECT_NEAR(monitor.active()->started_unix_s, 1000.6, 1e-9);
  EXPECT_EQ(sink.recorded_samples, 1);
  const std::vector<std::string> expected = {"ack home",      "ack start", "ack start",
                                             "started 7",     "ack start", "state running",
                                             "notify session"};
  EXPECT_EQ(sink.calls, expected);
  ASSERT_TRUE(std::holds_alternative<SessionStateNotice>(sink.session_notes.back()));
  const auto& running = std::get<SessionStateNotice>(sink.session_notes.back());
  EXPECT_EQ(running.state, SessionState::running);
  EXPECT_EQ(running.session_id, 7);
}

TEST_F(SessionMonitorTest, AWholeSessionReportsEachRepetitionThenItsSummaryAndIsDropped) {
  LogSink sink;
  SessionMonitor monitor(kinematics_, kRateHz, sink);
  monitor.follow(info());
  FakeRings rings = whole_session(7);
  (void)monitor.drain(rings, 100.0, 2000.0);
  EXPECT_EQ(monitor.active(), nullptr);
  EXPECT_EQ(sink.reason, "completed");
  std::vector<std::string> milestones;
  for (const auto& c : sink.calls)
    if (c.rfind("ack", 0) != 0 && c != "notify session") milestones.push_back(c);
  const std::vector<std::string> expected = {"started 7",    "state running",   "repetition 0",
                                             "repetition 1", "state completed", "finished"};
  EXPECT_EQ(milestones, expected);
  ASSERT_FALSE(sink.session_notes.empty());
  ASSERT_TRUE(std::holds_alternative<SummaryNotice>(sink.session_notes.back()));
  const auto& summary = std::get<SummaryNotice>(sink.session_notes.back());
  EXPECT_EQ(summary.session.id, 7);
  EXPECT_EQ(summary.summary.repetitions, 2);
  EXPECT_EQ(summary.summary.outcome, SessionState::completed);
  EXPECT_EQ(summary.session.patient_pseudonym, "P-1");
}

TEST_F(SessionMonitorTest, AnAbortNamesItsHazardsButNotTheStartUpLatch) {
  LogSink sink;
  SessionMonitor monitor(kinematics_, kRateHz, sink);
  monitor.follow(info());
  FakeRings rings;
  rings.events.push_back(ack(control::CommandKind::start, 1.0, 7));
  rings.samples.push_back(sample(1.0, 0.0, 7, SessionState::running));
  control::LoopEvent fault;
  fault.kind = EventKind::safety;
  fault.session_id = 7;
  fault.safety.kind = safety::Hazard::estop;
  rings.events.push_back(fault);
  control::TelemetrySample end = sample(1.01, 0.01, 7, SessionState::aborted);
  end.latched_hazards = (1U << static_cast<unsigned>(safety::Hazard::restart)) |
                        (1U << static_cast<unsigned>(safety::Hazard::estop));
  rings.samples.push_back(end);
  (void)monitor.drain(rings, 1.02, 5.0);
  EXPECT_EQ(sink.reason, "estop");
  ASSERT_EQ(sink.safety_notes.size(), 1u);
  EXPECT_EQ(sink.safety_notes[0].event.session_id, std::optional<std::int64_t>(7));
  EXPECT_EQ(sink.safety_notes[0].event.kind, "estop");
  // The fault reached the sinks before the sample that ended the session.
  EXPECT_EQ(sink.calls[2], "safety 7");
  ASSERT_TRUE(std::holds_alternative<SummaryNotice>(sink.session_notes.back()));
  const auto& aborted = std::get<SummaryNotice>(sink.session_notes.back());
  EXPECT_EQ(aborted.summary.outcome, SessionState::aborted);
  EXPECT_EQ(aborted.summary.safety_events, 1);
}

TEST_F(SessionMonitorTest, AProgramWhoseZeroFoundNoRestSaysSoAndAStopSaysStop) {
  // The loop marks the end's sample (an active program that stopped because the patient pushed
  // through its zero, docs/training-modes.md); a therapist's stop stays "stop".
  for (const bool not_at_rest : {true, false}) {
    LogSink sink;
    SessionMonitor monitor(kinematics_, kRateHz, sink);
    monitor.follow(info());
    FakeRings rings;
    rings.events.push_back(ack(control::CommandKind::start, 1.0, 7));
    rings.samples.push_back(sample(1.0, 0.0, 7, SessionState::running));
    control::TelemetrySample end = sample(1.01, 0.01, 7, SessionState::stopped);
    end.not_at_rest = not_at_rest;
    rings.samples.push_back(end);
    (void)monitor.drain(rings, 1.02, 5.0);
    EXPECT_EQ(sink.reason, not_at_rest ? "not_at_rest" : "stop");
  }
}

TEST_F(SessionMonitorTest, ASessionWhoseStartWasRefusedCanBeForgottenAStartedOneCannot) {
  LogSink sink;
  SessionMonitor monitor(kinematics_, kRateHz, sink);
  monitor.follow(info(3));
  EXPECT_FALSE(monitor.forget(4));
  EXPECT_TRUE(monitor.forget(3));
  EXPECT_EQ(monitor.active(), nullptr);
  monitor.follow(info(5));
  FakeRings rings;
  rings.events.push_back(ack(control::CommandKind::start, 1.0, 5));
  (void)monitor.drain(rings, 1.0, 1.0);
  EXPECT_FALSE(monitor.forget(5));
  EXPECT_NE(monitor.active(), nullptr);
}

TEST_F(SessionMonitorTest, TelemetryIsTheNewestSampleOfADrainAtMostAtThePublishRate) {
  LogSink sink;
  SessionMonitor monitor(kinematics_, 500.0, sink, 100.0);
  FakeRings rings;
  for (int k = 0; k < 5; ++k)
    rings.samples.push_back(sample(k * 0.002, 0.0, 0, SessionState::idle));
  (void)monitor.drain(rings, 0.010, 50.0);
  ASSERT_EQ(sink.telemetry.size(), 1u);
  EXPECT_DOUBLE_EQ(sink.telemetry[0].sample.t_s, 0.008);
  // 4 ms later: not due yet.
  rings.samples.push_back(sample(0.012, 0.0, 0, SessionState::idle));
  (void)monitor.drain(rings, 0.012, 50.002);
  EXPECT_EQ(sink.telemetry.size(), 1u);
  rings.samples.push_back(sample(0.018, 0.0, 0, SessionState::idle));
  (void)monitor.drain(rings, 0.020, 50.010);
  ASSERT_EQ(sink.telemetry.size(), 2u);
  EXPECT_DOUBLE_EQ(monitor.last_published_t_s(), 0.018);
  ASSERT_NE(monitor.latest(), nullptr);
  EXPECT_DOUBLE_EQ(monitor.latest()->t_s, 0.018);
}

TEST_F(SessionMonitorTest, TheSampleInWhichAFaultLatchesIsPublishedAtItsOwnTime) {
  // A drain 60 ms late (the hub starved by a flood of requests) holds 30 samples; the fault
  // latched in the 4th. Publishing only the newest would date the latch 52 ms late.
  LogSink sink;
  SessionMonitor monitor(kinematics_, 500.0, sink, 100.0);
  FakeRings rings;
  rings.samples.push_back(sample(0.0, 0.0, 0, SessionState::idle));
  (void)monitor.drain(rings, 0.0, 50.0);
  ASSERT_EQ(sink.telemetry.size(), 1u);
  for (int k = 1; k <= 30; ++k) {
    control::TelemetrySample s = sample(k * 0.002, 0.0, 0, SessionState::idle);
    s.latched = k >= 4;
    rings.samples.push_back(s);
  }
  (void)monitor.drain(rings, 0.060, 50.060);
  ASSERT_EQ(sink.telemetry.size(), 3u);
  EXPECT_TRUE(sink.telemetry[1].sample.latched);
  EXPECT_DOUBLE_EQ(sink.telemetry[1].sample.t_s, 0.008);
  EXPECT_NEAR(sink.telemetry[1].sample_unix_s, 50.008, 1e-9);
  EXPECT_DOUBLE_EQ(sink.telemetry[2].sample.t_s, 0.060);  // and the newest, as due
  // Cleared: published at once too, even though the last publication was 2 ms ago.
  control::TelemetrySample clear = sample(0.062, 0.0, 0, SessionState::idle);
  rings.samples.push_back(clear);
  (void)monitor.drain(rings, 0.062, 50.062);
  ASSERT_EQ(sink.telemetry.size(), 4u);
  EXPECT_FALSE(sink.telemetry[3].sample.latched);
}

TEST_F(SessionMonitorTest, WhatASessionReportsDoesNotDependOnHowOftenTheRingsAreRead) {
  // `ankled serve` drains when the hub wakes, `ankled run` every 10 ms of loop time: the
  // session notifications, repetitions and recording must be the same.
  auto run = [&](std::size_t chunk) {
    LogSink sink;
    SessionMonitor monitor(kinematics_, kRateHz, sink);
    monitor.follow(info());
    FakeRings all = whole_session(7);
    FakeRings part;
    // Each read takes every event pushed so far, then the samples: a chunk of them.
    while (!all.samples.empty()) {
      for (std::size_t k = 0; k < chunk && !all.samples.empty(); ++k) {
        part.samples.push_back(all.samples.front());
        all.samples.pop_front();
      }
      const double now = part.samples.back().t_s;
      while (!all.events.empty() && all.events.front().t_s <= now) {
        part.events.push_back(all.events.front());
        all.events.pop_front();
      }
      (void)monitor.drain(part, now, 1e6 + now);
    }
    return sink;
  };
  const LogSink one = run(1), many = run(37);
  EXPECT_EQ(one.calls, many.calls);
  EXPECT_EQ(one.recorded_samples, many.recorded_samples);
  ASSERT_EQ(one.session_notes.size(), many.session_notes.size());
  for (std::size_t i = 0; i < one.session_notes.size(); ++i)
    EXPECT_EQ(describe(one.session_notes[i]), describe(many.session_notes[i])) << i;
}

}  // namespace
}  // namespace ankle::session
