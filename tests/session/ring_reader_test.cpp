// The one way both `ankled serve` and `ankled run` read the loop's rings: events before
// samples, samples stamped with the time they were measured, and "no session" as null.
#include "ankle/session/ring_reader.hpp"

#include <gtest/gtest.h>

#include <deque>
#include <string>
#include <vector>

namespace ankle::session {
namespace {

// Two rings as the engine has them, filled as one loop cycle fills them.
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

TEST(RingReader, EventsReachTheConsumerBeforeTheSampleTheirCycleEnded) {
  FakeRings rings;
  for (int cycle = 0; cycle < 3; ++cycle) {
    control::LoopEvent e;
    e.kind = control::EventKind::safety;
    e.t_s = cycle;
    rings.events.push_back(e);
    control::TelemetrySample s;
    s.cycle = static_cast<std::uint64_t>(cycle);
    s.t_s = cycle;
    s.state = cycle == 2 ? control::SessionState::aborted : control::SessionState::running;
    rings.samples.push_back(s);
  }
  std::vector<std::string> seen;
  const std::size_t samples = drain_rings(
      rings, [&](const control::LoopEvent&) { seen.emplace_back("event"); },
      [&](const control::TelemetrySample&) { seen.emplace_back("sample"); });
  EXPECT_EQ(samples, 3u);
  const std::vector<std::string> expected = {"event",  "event",  "event",
                                             "sample", "sample", "sample"};
  EXPECT_EQ(seen, expected);
  EXPECT_TRUE(rings.events.empty());
  EXPECT_TRUE(rings.samples.empty());
}

TEST(RingReader, ASampleCarriesTheWallClockTimeItWasMeasuredAt) {
  // Read 0.25 s after it was measured: its time is then, not now.
  EXPECT_DOUBLE_EQ(unix_at(10.0, 10.25, 1'700'000'000.0), 1'700'000'000.0 - 0.25);
  EXPECT_DOUBLE_EQ(unix_at(5.0, 5.0, 42.0), 42.0);
}

TEST(RingReader, ASafetyEventOutsideASessionNamesNoSession) {
  safety::SafetyEvent e;
  e.kind = safety::Hazard::estop;
  e.action = safety::Action::quick_stop;
  const store::SafetyEventRecord none = safety_record(e, 0);
  EXPECT_FALSE(none.session_id.has_value());
  EXPECT_EQ(none.kind, "estop");
  const store::SafetyEventRecord in_session = safety_record(e, 7);
  EXPECT_EQ(in_session.session_id, std::optional<std::int64_t>(7));
}

}  // namespace
}  // namespace ankle::session
