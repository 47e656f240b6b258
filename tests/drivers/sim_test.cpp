// The simulated device's models: servo tracking lag and ringing at its natural frequency,
// determinism with a seed, and the fault syntax (docs/can.md).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "ankle/canopen/cia402.hpp"
#include "ankle/canopen/sdo.hpp"
#include "ankle/canopen/services.hpp"
#include "ankle/sim/faults.hpp"
#include "ankle/sim/servo_model.hpp"
#include "ankle/sim/sim_device.hpp"

namespace ankle::sim {
namespace {

TEST(ServoModel, TracksARampWithTheSecondOrderLag) {
  ServoModel servo;
  const double v = 0.01, dt = 0.002;  // 10 mm/s
  double t = 0.0;
  for (int k = 0; k < 2500; ++k, t += dt)
    servo.step(v * t, dt);
  // Steady-state lag of a 2nd-order loop to a ramp: 2ζ/ω_n · v.
  const double wn = 2 * std::numbers::pi * 3.0;
  EXPECT_NEAR(v * (t - dt) - servo.position_m(), 2 * 0.15 / wn * v, 2e-5);
  EXPECT_NEAR(servo.velocity_m_s(), v, 1e-4);
}

TEST(ServoModel, AnAccelerationStepRingsAtTheNaturalFrequency) {
  // Target: at rest, then a constant-speed ramp (a step in acceleration) as the trapezoid has.
  // Measured as the master would: speed from the 1 µm encoder position, differentiated.
  ServoModel servo;
  const double dt = 0.002, v = 0.01;
  std::vector<double> error;
  double t = 0.0, previous_um = 0.0;
  for (int k = 0; k < 1500; ++k, t += dt) {
    servo.step(v * t, dt);
    const double position_um = std::round(servo.position_m() * 1e6);
    if (k > 0) error.push_back((position_um - previous_um) * 1e-6 / dt - v);
    previous_um = position_um;
  }
  // Zero crossings of the speed error (half periods of the damped oscillation), counted with
  // a 0.5 mm/s hysteresis so the encoder's 1 µm steps do not add crossings of their own.
  std::vector<double> crossings;
  int sign = 0;
  for (std::size_t k = 0; k < error.size(); ++k) {
    const int now = error[k] > 5e-4 ? 1 : error[k] < -5e-4 ? -1 : 0;
    if (now != 0 && sign != 0 && now != sign) crossings.push_back(k * dt);
    if (now != 0) sign = now;
  }
  ASSERT_GE(crossings.size(), 6u);
  const double period = 2 * (crossings[5] - crossings[1]) / 4;
  const double expected = 1.0 / (3.0 * std::sqrt(1 - 0.15 * 0.15));
  EXPECT_NEAR(period, expected, 0.02);
  // And it rings: the first overshoot is large, as with ζ = 0.15.
  double overshoot = 0;
  for (double e : error)
    overshoot = std::max(overshoot, e);
  EXPECT_GT(overshoot, 0.5 * v);
}

// Drives the device directly (no bus, no threads): boot messages ignored, PDO config by SDO is
// skipped by talking to the objects through frames the master would send.
std::vector<double> forces_with_noise(std::uint64_t seed) {
  SimConfig c;
  c.seed = seed;
  SimDevice d(c);
  std::vector<can::Frame> out;
  d.power_on(out);
  d.handle(canopen::nmt_frame(canopen::NmtCommand::start, 0), out);
  d.inject({FaultKind::load_noise, 1, 0.0});
  std::vector<double> forces;
  for (int k = 0; k < 50; ++k) {
    d.advance_to(k * 0.002, out);
    d.handle(canopen::sync_frame(), out);
    forces.push_back(d.leg_force_n(0));
  }
  return forces;
}

TEST(SimDevice, DeterministicWithASeed) {
  // The physical force is noise-free; compare what the load cell reports through its TPDO2.
  auto reported = [](std::uint64_t seed) {
    SimConfig c;
    c.seed = seed;
    SimDevice d(c);
    std::vector<can::Frame> out;
    d.power_on(out);
    // Map TPDO2 of drive 1 to the force object and start.
    auto sdo = [&](std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size) {
      std::uint8_t bytes[4] = {
          static_cast<std::uint8_t>(value), static_cast<std::uint8_t>(value >> 8),
          static_cast<std::uint8_t>(value >> 16), static_cast<std::uint8_t>(value >> 24)};
      d.handle(canopen::sdo_download_expedited(1, {index, sub}, std::span(bytes, size)), out);
    };
    sdo(0x1A01, 1, 0x21000010, 4);
    sdo(0x1A01, 0, 1, 1);
    sdo(0x1801, 1, 0x281, 4);
    d.handle(canopen::nmt_frame(canopen::NmtCommand::start, 0), out);
    d.inject({FaultKind::load_noise, 1, 0.0});
    std::vector<int> values;
    for (int k = 0; k < 50; ++k) {
      out.clear();
      d.advance_to(k * 0.002, out);
      d.handle(canopen::sync_frame(), out);
      for (const auto& f : out)
        if (f.id == 0x281) values.push_back(static_cast<std::int16_t>(f.data[0] | f.data[1] << 8));
    }
    return values;
  };
  const auto a = reported(7), b = reported(7), c = reported(8);
  ASSERT_EQ(a.size(), 50u);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  EXPECT_EQ(forces_with_noise(7), forces_with_noise(8));  // the physics itself has no noise
}

TEST(Faults, ParsesTheSpecSyntax) {
  EXPECT_EQ(parse_fault("load-spike:2@1.5"), (FaultSpec{FaultKind::load_spike, 2, 1.5}));
  EXPECT_EQ(parse_fault("drive-fault@3"),
            (FaultSpec{FaultKind::drive_fault, 1, 3.0}));  // node defaults to 1
  EXPECT_EQ(parse_fault("strap-open@0"), (FaultSpec{FaultKind::strap_open, 1, 0.0}));
  for (std::size_t k = 0; k < kFaultKindCount; ++k) {
    const auto kind = static_cast<FaultKind>(k);
    EXPECT_EQ(fault_from_string(to_string(kind)), kind);
    const FaultSpec f{kind, 3, 2.25};
    EXPECT_EQ(parse_fault(to_string(f)).kind, kind);
  }
}

TEST(Faults, BadSpecsNameWhatIsWrong) {
  auto message = [](const char* text) {
    try {
      (void)parse_fault(text);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("load-spike:2").find("KIND[:NODE]@SECONDS"), std::string::npos);
  EXPECT_NE(message("spike@1").find("unknown kind 'spike'"), std::string::npos);
  EXPECT_NE(message("spike@1").find("load-spike"), std::string::npos);  // lists the kinds
  EXPECT_NE(message("load-spike:4@1").find("node must be 1, 2 or 3"), std::string::npos);
  EXPECT_NE(message("bus-off:2@1").find("takes no node"), std::string::npos);
  EXPECT_NE(message("load-spike:1@soon").find("not a time"), std::string::npos);
  EXPECT_NE(message("load-spike:1@-1").find("not a time"), std::string::npos);
}

// ---- the nodes' watch on their master (docs/can.md) ------------------------------------------

using canopen::NmtState;
using canopen::PowerState;

/// The device on its own, talked to with the frames a master sends (SDO, NMT, RPDO, SYNC and
/// the master's heartbeat), on a clock stepped by hand: every frame it sends is kept with its
/// time, every reaction it reports too.
class Bench {
 public:
  explicit Bench(SimConfig config = {}) : d(std::move(config)) {
    d.set_reaction_sink([this](const SimReaction& r) { reactions.push_back(r); });
    d.power_on(out_);
    out_.clear();
  }

  canopen::SdoMessage write(std::uint8_t node, ObjectAddress a, std::uint32_t value,
                            std::size_t size) {
    std::uint8_t bytes[4] = {
        static_cast<std::uint8_t>(value), static_cast<std::uint8_t>(value >> 8),
        static_cast<std::uint8_t>(value >> 16), static_cast<std::uint8_t>(value >> 24)};
    return exchange(node, canopen::sdo_download_expedited(node, a, std::span(bytes, size)));
  }
  std::uint32_t read(std::uint8_t node, ObjectAddress a) {
    const canopen::SdoMessage m = exchange(node, canopen::sdo_upload_initiate(node, a));
    EXPECT_EQ(m.kind, canopen::SdoMessage::Kind::upload_expedited) << canopen::to_string(a);
    std::uint32_t v = 0;
    for (std::uint8_t i = 0; i < m.length; ++i)
      v |= static_cast<std::uint32_t>(m.data[i]) << (8 * i);
    return v;
  }

  /// What canopen::Master::boot() writes (docs/can.md), with the drives' RPDO1 mapped so that
  /// this bench can enable and move them; then NMT start.
  void configure(bool watch_master = true) {
    for (std::uint8_t node : {1, 2, 3}) {
      expect_ok(write(node, {0x1600, 1}, 0x60400010, 4));
      expect_ok(write(node, {0x1600, 2}, 0x607A0020, 4));
      expect_ok(write(node, {0x1600, 0}, 2, 1));
      expect_ok(write(node, {0x1400, 1}, 0x200U + node, 4));
      expect_ok(write(node, {0x6060, 0}, 8, 1));
      expect_ok(write(node, {0x6007, 0}, 3, 2));
      expect_ok(write(node, {0x605A, 0}, 2, 2));
    }
    expect_ok(write(10, {0x1600, 1}, 0x62000108, 4));
    expect_ok(write(10, {0x1600, 0}, 1, 1));
    expect_ok(write(10, {0x1400, 1}, 0x20A, 4));
    expect_ok(write(10, {0x6206, 1}, 1, 1));
    expect_ok(write(10, {0x6207, 1}, 0, 1));
    for (std::uint8_t node : {1, 2, 3, 10}) {
      expect_ok(write(node, {0x1017, 0}, 100, 2));
      if (watch_master) expect_ok(write(node, {0x1016, 1}, 0x007F0096, 4));
      expect_ok(write(node, {0x1029, 1}, 0, 1));
    }
    handle(canopen::nmt_frame(canopen::NmtCommand::start, 0));
  }

  /// One 2 ms master cycle: the master's heartbeat every 50 ms, RPDOs, SYNC.
  void cycle(std::uint16_t controlword, const std::array<std::int32_t, 3>& target_um,
             bool buckle = true) {
    step(0.002);
    if (t_ - last_heartbeat_s >= 0.050 - 1e-9) {
      handle(canopen::heartbeat_frame(0x7F, NmtState::operational));
      last_heartbeat_s = t_;
    }
    for (std::uint8_t i = 0; i < 3; ++i) {
      can::Frame f;
      f.id = 0x201U + i;
      f.dlc = 6;
      f.data[0] = static_cast<std::uint8_t>(controlword);
      f.data[1] = static_cast<std::uint8_t>(controlword >> 8);
      std::memcpy(f.data.data() + 2, &target_um[i], 4);
      handle(f);
    }
    handle(can::make_frame(
        0x20A, std::array<std::uint8_t, 1>{buckle ? std::uint8_t{1} : std::uint8_t{0}}));
    handle(canopen::sync_frame());
  }
  /// Enables every drive and moves drive 1 at `speed_mm_s` for `seconds`.
  void enable_and_move(double speed_mm_s, double seconds) {
    for (const std::uint16_t cw : {0x06, 0x07, 0x0F})
      cycle(cw, {0, 0, 0});
    for (int k = 0; k < 3; ++k)
      ASSERT_EQ(d.drive_state(k), PowerState::operation_enabled) << k;
    const int n = static_cast<int>(seconds / 0.002);
    for (int k = 1; k <= n; ++k)
      cycle(0x0F, {static_cast<std::int32_t>(std::lround(speed_mm_s * 1e3 * k * 0.002)), 0, 0});
  }
  void step(double dt_s) {
    t_ += dt_s;
    d.advance_to(t_, out_);
    keep();
  }
  void handle(const can::Frame& f) {
    d.handle(f, out_);
    keep();
  }
  [[nodiscard]] double now() const { return t_; }
  /// Frames the device sent with `id`, with their times.
  [[nodiscard]] std::vector<std::pair<double, can::Frame>> sent(std::uint32_t id) const {
    std::vector<std::pair<double, can::Frame>> r;
    for (const auto& f : frames)
      if (f.second.id == id) r.push_back(f);
    return r;
  }
  [[nodiscard]] bool reacted(std::uint8_t node, const std::string& text) const {
    for (const auto& r : reactions)
      if (r.node == node && r.what.find(text) != std::string::npos) return true;
    return false;
  }

  SimDevice d;
  std::vector<SimReaction> reactions;
  std::vector<std::pair<double, can::Frame>> frames;
  double last_heartbeat_s = -1.0;

 private:
  static void expect_ok(const canopen::SdoMessage& m) {
    EXPECT_EQ(m.kind, canopen::SdoMessage::Kind::download_initiate_ok)
        << canopen::to_string(m.address) << " abort " << std::hex << m.value;
  }
  canopen::SdoMessage exchange(std::uint8_t node, const can::Frame& request) {
    const std::size_t first = frames.size();
    handle(request);
    for (std::size_t k = first; k < frames.size(); ++k)
      if (frames[k].second.id == canopen::kSdoResponseBase + node)
        return canopen::decode_sdo_response(frames[k].second);
    ADD_FAILURE() << "no SDO answer from node " << int(node);
    return {};
  }
  void keep() {
    for (const auto& f : out_)
      frames.emplace_back(t_, f);
    out_.clear();
  }
  double t_ = 0.0;
  std::vector<can::Frame> out_;
};

TEST(SimWatch, ObjectsHaveDefaultsThatDoNotProtectAndTakeTheMastersValues) {
  Bench b;
  for (std::uint8_t node : {1, 2, 3, 10}) {
    EXPECT_EQ(b.read(node, {0x1016, 0}), 1u);
    EXPECT_EQ(b.read(node, {0x1016, 1}), 0u) << "consumer off until the master sets it";
    EXPECT_EQ(b.read(node, {0x1029, 1}), 0u);
    EXPECT_EQ(b.read(node, {0x1001, 0}), 0u);
    EXPECT_EQ(b.read(node, {0x1003, 0}), 0u);
  }
  EXPECT_EQ(b.read(1, {0x6007, 0}), 1u) << "CiA 402 default: fault";
  EXPECT_EQ(b.read(1, {0x605A, 0}), 2u);
  EXPECT_EQ(b.read(10, {0x6206, 1}), 0u) << "outputs keep their value unless configured";
  EXPECT_EQ(b.read(10, {0x6207, 1}), 0u);
  b.configure();
  EXPECT_EQ(b.read(2, {0x1016, 1}), 0x007F0096u);
  EXPECT_EQ(b.read(2, {0x6007, 0}), 3u);
  EXPECT_EQ(b.read(10, {0x6206, 1}), 1u);
  // The error history only takes 0 (clear it).
  EXPECT_EQ(b.write(1, {0x1003, 0}, 1, 1).value,
            static_cast<std::uint32_t>(canopen::SdoAbort::value_range));
  EXPECT_EQ(b.write(1, {0x1016, 0}, 2, 1).value,
            static_cast<std::uint32_t>(canopen::SdoAbort::read_only));
  EXPECT_FALSE(b.reacted(1, "lost")) << "no heartbeat of the master yet: nothing is watched";
}

TEST(SimWatch, ARefusedWriteAnswersWithItsAbortCode) {
  SimConfig c;
  c.refused_writes.push_back({2, {0x6007, 0}, 0x06090030});
  Bench b(c);
  const canopen::SdoMessage m = b.write(2, {0x6007, 0}, 3, 2);
  EXPECT_EQ(m.kind, canopen::SdoMessage::Kind::abort);
  EXPECT_EQ(m.value, 0x06090030u);
  EXPECT_EQ(b.write(1, {0x6007, 0}, 3, 2).kind, canopen::SdoMessage::Kind::download_initiate_ok);
}

TEST(SimWatch, OnTheMastersHeartbeatLossEveryNodeProtectsItself) {
  Bench b;
  b.configure();
  b.enable_and_move(20.0, 0.5);  // drive 1 at 20 mm/s; 2 and 3 enabled at rest
  ASSERT_TRUE(b.d.watching_master());
  const double last_heartbeat = b.last_heartbeat_s;
  const double x0 = b.d.leg_displacement_m(0);
  // The master falls silent: no heartbeat, no SYNC. 1 ms steps.
  while (b.now() < last_heartbeat + 0.149)
    b.step(0.001);
  EXPECT_EQ(b.d.drive_state(0), PowerState::operation_enabled) << "not before 150 ms";
  EXPECT_TRUE(b.d.buckle_powered());
  EXPECT_TRUE(b.sent(0x081).empty());
  // The drive keeps following its last target meanwhile (its own loop, no SYNC needed).
  EXPECT_GT(b.d.leg_displacement_m(0), x0 + 0.001);
  while (b.now() < last_heartbeat + 0.3)
    b.step(0.001);

  for (const std::uint32_t id : {0x081U, 0x082U, 0x083U, 0x08AU}) {
    const auto emcy = b.sent(id);
    ASSERT_EQ(emcy.size(), 1u) << std::hex << id << ": one EMCY per loss";
    const auto e = canopen::decode_emcy(emcy[0].second);
    ASSERT_TRUE(e.has_value());
    EXPECT_EQ(e->error_code, 0x8130);
    EXPECT_EQ(e->error_register, 0x11) << "generic + communication";
    EXPECT_GT(emcy[0].first, last_heartbeat + 0.150);
    EXPECT_LE(emcy[0].first, last_heartbeat + 0.151 + 1e-9);
    if (id == 0x08A) {
      EXPECT_EQ(e->manufacturer[0] & 1, 0) << "the EMCY shows the buckle output dropped";
    } else {
      const int sw = e->manufacturer[0] | e->manufacturer[1] << 8;
      EXPECT_EQ(canopen::decode_statusword(static_cast<std::uint16_t>(sw)),
                PowerState::quick_stop_active);
    }
  }
  for (int slot = 0; slot < 4; ++slot) {
    EXPECT_EQ(b.d.nmt_state(slot), NmtState::pre_operational) << slot;
    EXPECT_EQ(b.d.error_register(slot), 0x11) << slot;
  }
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(b.d.drive_state(i), PowerState::switch_on_disabled) << i;
  EXPECT_FALSE(b.d.buckle_powered());
  EXPECT_EQ(b.read(1, {0x1003, 1}) & 0xFFFF, 0x8130u) << "in the error history";
  // Along its ramp, not at once: from the speed it had (the servo was still following the
  // last target) at 0.5 m/s², to rest, then switch on disabled.
  double ramp_start = -1.0, at_rest = -1.0;
  for (const auto& r : b.reactions) {
    if (r.node == 1 && r.what.find("ramping down at 0.50 m/s^2") != std::string::npos)
      ramp_start = r.t_s;
    if (r.node == 1 && r.what.find("at rest after") != std::string::npos) at_rest = r.t_s;
  }
  ASSERT_GE(ramp_start, 0.0);
  ASSERT_GE(at_rest, 0.0);
  EXPECT_GT(at_rest - ramp_start, 0.010);
  EXPECT_LT(at_rest - ramp_start, 0.041) << "20 mm/s at most: 40 ms";
  EXPECT_TRUE(b.reacted(10, "buckle released"));
  EXPECT_TRUE(b.reacted(3, "NMT pre-operational"));
  // The heartbeats say pre-operational.
  const auto hb = b.sent(0x701);
  ASSERT_FALSE(hb.empty());
  EXPECT_EQ(hb.back().second.data[0], 0x7F);

  // Pre-operational: PDOs and SYNC change nothing, the buckle stays released.
  for (int k = 0; k < 20; ++k)
    b.cycle(0x0F, {0, 0, 0}, true);
  EXPECT_EQ(b.d.drive_state(0), PowerState::switch_on_disabled);
  EXPECT_FALSE(b.d.buckle_powered());
  // The master's heartbeat is back: the communication error clears (EMCY 0x0000), the
  // node stays where it is until the master starts it.
  ASSERT_EQ(b.sent(0x081).size(), 2u);
  EXPECT_EQ(canopen::decode_emcy(b.sent(0x081)[1].second)->error_code, 0x0000);
  EXPECT_EQ(b.d.error_register(0), 0);
  EXPECT_EQ(b.d.nmt_state(0), NmtState::pre_operational);
  b.handle(canopen::nmt_frame(canopen::NmtCommand::start, 0));
  for (const std::uint16_t cw : {0x06, 0x07, 0x0F})
    b.cycle(cw, {0, 0, 0});
  EXPECT_EQ(b.d.drive_state(0), PowerState::operation_enabled);
  EXPECT_TRUE(b.d.buckle_powered());
}

TEST(SimWatch, AnUnconfiguredNodeKeepsItsLastTargetAndTheBuckleLocked) {
  Bench b;
  b.configure(/*watch_master=*/false);
  b.enable_and_move(20.0, 0.2);
  for (int k = 0; k < 1000; ++k)
    b.step(0.001);
  EXPECT_EQ(b.d.drive_state(0), PowerState::operation_enabled);
  EXPECT_TRUE(b.d.buckle_powered());
  EXPECT_TRUE(b.sent(0x081).empty());
  EXPECT_EQ(b.d.nmt_state(0), NmtState::operational);
}

struct ObjectCase {
  const char* name;
  std::uint8_t node;
  ObjectAddress address;
  std::uint32_t value;
  std::size_t size;
  PowerState drive_after;  ///< drive 1's state 300 ms after the loss
  NmtState nmt_after;
  bool buckle_after;
  const char* reaction;  ///< drive 1's (or the I/O node's) line
};

// ctest lists the case by its name, not by its bytes.
void PrintTo(const ObjectCase& c, std::ostream* os) {
  *os << c.name;
}

class SimWatchObjects : public ::testing::TestWithParam<ObjectCase> {};

TEST_P(SimWatchObjects, TheReactionIsTheOneTheObjectsSay) {
  const ObjectCase& c = GetParam();
  Bench b;
  b.configure();
  EXPECT_EQ(b.write(c.node, c.address, c.value, c.size).kind,
            canopen::SdoMessage::Kind::download_initiate_ok);
  b.enable_and_move(20.0, 0.3);
  const double last = b.last_heartbeat_s;
  while (b.now() < last + 0.3)
    b.step(0.001);
  EXPECT_EQ(b.d.drive_state(0), c.drive_after) << canopen::to_string(b.d.drive_state(0));
  EXPECT_EQ(b.d.nmt_state(0), c.nmt_after);
  EXPECT_EQ(b.d.buckle_powered(), c.buckle_after);
  EXPECT_TRUE(b.reacted(c.node, c.reaction)) << c.reaction;
  EXPECT_EQ(b.sent(0x081).size(), 1u) << "the EMCY in every case";
}

INSTANTIATE_TEST_SUITE_P(Options, SimWatchObjects,
                         ::testing::Values(ObjectCase{"disable_voltage",
                                                      1,
                                                      {0x6007, 0},
                                                      2,
                                                      2,
                                                      PowerState::switch_on_disabled,
                                                      NmtState::pre_operational,
                                                      false,
                                                      "switch on disabled (0x6007 = 2)"},
                                           ObjectCase{"fault",
                                                      1,
                                                      {0x6007, 0},
                                                      1,
                                                      2,
                                                      PowerState::fault,
                                                      NmtState::pre_operational,
                                                      false,
                                                      "then fault (0x6007 = 1)"},
                                           ObjectCase{"no_action",
                                                      1,
                                                      {0x6007, 0},
                                                      0,
                                                      2,
                                                      PowerState::operation_enabled,
                                                      NmtState::pre_operational,
                                                      false,
                                                      "no reaction (0x6007 = 0)"},
                                           ObjectCase{"quick_stop_hold",
                                                      1,
                                                      {0x605A, 0},
                                                      6,
                                                      2,
                                                      PowerState::quick_stop_active,
                                                      NmtState::pre_operational,
                                                      false,
                                                      "holds in quick stop active"},
                                           ObjectCase{"stay_operational",
                                                      1,
                                                      {0x1029, 1},
                                                      1,
                                                      1,
                                                      PowerState::switch_on_disabled,
                                                      NmtState::operational,
                                                      false,
                                                      "at rest"},
                                           ObjectCase{"stopped",
                                                      1,
                                                      {0x1029, 1},
                                                      2,
                                                      1,
                                                      PowerState::switch_on_disabled,
                                                      NmtState::stopped,
                                                      false,
                                                      "NMT stopped"},
                                           ObjectCase{"outputs_kept",
                                                      10,
                                                      {0x6206, 1},
                                                      0,
                                                      1,
                                                      PowerState::switch_on_disabled,
                                                      NmtState::pre_operational,
                                                      true,
                                                      "buckle stays powered"}),
                         [](const ::testing::TestParamInfo<ObjectCase>& p) {
                           return std::string(p.param.name);
                         });

}  // namespace
}  // namespace ankle::sim
