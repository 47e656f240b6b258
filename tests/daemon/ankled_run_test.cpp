// `ankled run` as a black box (docs/safety.md): every injectable fault ends the session in
// the safe state with the right event, and the CAN trace shows the quick-stop controlwords and,
// where the table says so, the buckle release within one cycle of the revealing frame; the
// paper's blended-vs-trapezoid comparison on the simulated device; the summary, the telemetry
// CSV, exit codes and bad input.
#include <linux/can/error.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "ankle/can/candump.hpp"
#include "ankle/safety/supervisor.hpp"
#include "support/process.hpp"

namespace {

using nlohmann::json;

constexpr double kCycle = 0.002;
constexpr double kFeedbackTimeout = 0.010;

std::string temp_path(const std::string& name) {
  static int n = 0;
  return testing::TempDir() + "/ankled_" + std::to_string(::getpid()) + "_" + std::to_string(n++) +
         "_" + name;
}

struct RunResult {
  int exit_code;
  json summary;
  std::string err;
};

RunResult ankled_run(std::vector<std::string> args) {
  // DDS of `ankled run` is tested in a private network namespace (tests/api/test_dds.py).
  args.insert(args.begin(), {"run", "--no-dds"});
  const auto r = ankle::test::run_process(ANKLED_BIN, args);
  RunResult out{r.exit_code, json(), r.err};
  if (!r.out.empty() && r.out[0] == '{') out.summary = json::parse(r.out);
  return out;
}

bool is_quick_stop(const ankle::can::Frame& f) {
  return f.id >= 0x201 && f.id <= 0x203 && f.dlc == 6 && f.data[0] == 0x02 && f.data[1] == 0;
}
bool is_release(const ankle::can::Frame& f) {
  return f.id == 0x20A && f.dlc == 1 && (f.data[0] & 1) == 0;
}
/// EMCY 0x8130 (heartbeat error) from drive 1–3 or the I/O node 10.
bool is_master_loss_emcy(const ankle::can::Frame& f) {
  return (f.id == 0x081 || f.id == 0x082 || f.id == 0x083 || f.id == 0x08A) && f.dlc == 8 &&
         f.data[0] == 0x30 && f.data[1] == 0x81;
}

struct FaultCase {
  const char* fault;
  const char* hazard;  ///< the event that must be logged
  /// The frame that reveals the hazard; null: a time-out (no frame), see `silent_node`.
  std::function<bool(const ankle::can::Frame&)> reveals;
  bool releases_buckle;
  int silent_node = 0;  ///< for time-outs: the drive whose TPDO1s stop
  int unseen_node = 0;  ///< a drive whose final state the trace cannot show (silent, rebooted)
};

// ctest lists the case by its fault, not by its bytes.
void PrintTo(const FaultCase& c, std::ostream* os) {
  *os << c.fault;
}

class FaultRun : public ::testing::TestWithParam<FaultCase> {};

TEST_P(FaultRun, EndsSafeWithTheEventAndReactsWithinOneCycle) {
  const FaultCase& c = GetParam();
  const std::string trace = temp_path("trace.log");
  constexpr double kInjectAfter = 3.0;  // on the way out, at constant speed
  const RunResult r =
      ankled_run({"--preset", "paper", "--fast", "--inject",
                  std::string(c.fault) + "@" + std::to_string(kInjectAfter), "--can-log", trace});
  ASSERT_EQ(r.exit_code, 3) << r.err;
  const json& s = r.summary;
  EXPECT_EQ(s["state"], "aborted");
  std::optional<double> event_t;
  for (const json& e : s["safety_events"])
    if (e["kind"] == c.hazard && !event_t) event_t = e["t_s"].get<double>();
  ASSERT_TRUE(event_t.has_value()) << c.hazard << " not logged: " << s["safety_events"].dump();
  // The first event is this fault's reaction (load-spike also trips fluctuation and reversal
  // in the same cycle; a silent node trips the feedback time-out before the heartbeat one).
  const json& first = s["safety_events"][0];
  EXPECT_TRUE(first["action"] == "quick_stop" || first["action"] == "quick_stop_release_buckle")
      << first.dump();

  const auto records = ankle::can::read_candump_file(trace);
  ASSERT_FALSE(records.empty());
  std::optional<double> revealed, last_tpdo, quick_stop, released;
  std::optional<bool> buckle_before;
  const double fault_t = first["t_s"].get<double>() - 1.0;  // well before the reaction
  for (const auto& rec : records) {
    const ankle::can::Frame& f = rec.frame;
    const double t = rec.timestamp_s;
    if (t < fault_t) {
      if (f.id == 0x20A && f.dlc == 1) buckle_before = (f.data[0] & 1) != 0;
      continue;
    }
    if (!quick_stop && c.silent_node != 0 && f.id == 0x180u + c.silent_node) last_tpdo = t;
    if (!revealed && c.reveals && c.reveals(f)) revealed = t;
    if (!quick_stop && is_quick_stop(f) && t >= fault_t + 0.5) quick_stop = t;
    if (!released && is_release(f) && t >= fault_t + 0.5) released = t;
  }
  ASSERT_EQ(buckle_before, std::optional<bool>(true)) << "the buckle held the strap before";
  ASSERT_TRUE(quick_stop.has_value()) << "no quick-stop controlword in the trace";
  if (!c.reveals && c.silent_node == 0) {
    // Revealed by a frame the supervisor judges over a window (the trace and the event share
    // the loop's clock): the frame of the cycle the event names.
    revealed = *event_t;
  }
  if (revealed) {
    ASSERT_TRUE(revealed.has_value()) << "no revealing frame in the trace";
    EXPECT_GE(*quick_stop, *revealed - 1e-6);  // candump keeps microseconds
    EXPECT_LE(*quick_stop - *revealed, kCycle + 1e-6);
  } else {
    ASSERT_TRUE(last_tpdo.has_value());
    // A silent drive's load cell goes quiet with it: force_missing stops the device after
    // kForceMissingCycles cycles, before the feedback time-out.
    EXPECT_LE(*quick_stop - *last_tpdo, (ankle::safety::kForceMissingCycles + 1) * kCycle + 1e-6);
  }
  if (c.releases_buckle) {
    ASSERT_TRUE(released.has_value()) << "no buckle release";
    if (c.silent_node != 0) {
      // The release is the silent drive's own hazard's (feedback time-out, heartbeat): missing
      // for more than the time-out, detected in the cycle after, released in that cycle.
      EXPECT_LE(*released - *last_tpdo, kFeedbackTimeout + 2 * kCycle + 1e-6);
    } else {
      EXPECT_LE(*released - *quick_stop, 1e-6) << "released in the same cycle as the stop";
    }
  } else {
    EXPECT_FALSE(released.has_value()) << "the buckle stays powered";
  }
  // Safe state at the end: every drive commanded to quick stop, none enabled.
  std::array<std::uint16_t, 3> last_status{};
  std::array<std::uint8_t, 3> last_cw{};
  for (const auto& rec : records) {
    const auto& f = rec.frame;
    if (f.id >= 0x181 && f.id <= 0x183 && f.dlc == 6)
      last_status[f.id - 0x181] = static_cast<std::uint16_t>(f.data[0] | f.data[1] << 8);
    // A drive that lost the master (bus off too long, master-loss) reports the statusword
    // after its own reaction in its EMCY 0x8130: pre-operational, it sends no TPDO after it.
    if (is_master_loss_emcy(f) && f.id != 0x08A)
      last_status[f.id - 0x081] = static_cast<std::uint16_t>(f.data[3] | f.data[4] << 8);
    if (f.id >= 0x201 && f.id <= 0x203 && f.dlc == 6) last_cw[f.id - 0x201] = f.data[0];
  }
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(last_cw[i], 0x02) << "drive " << i + 1;
    if (static_cast<int>(i) + 1 == c.unseen_node) continue;
    EXPECT_NE(last_status[i] & 0x6F, 0x27) << "drive " << i + 1 << " still operation enabled";
  }
  std::remove(trace.c_str());
}

std::int16_t force_of(const ankle::can::Frame& f) {
  return static_cast<std::int16_t>(f.data[0] | f.data[1] << 8);
}

/// The first TPDO1 of `id` whose position differs from the one before by more than 3 mm.
std::function<bool(const ankle::can::Frame&)> position_jump_of(std::uint32_t id) {
  auto previous = std::make_shared<std::optional<std::int32_t>>();
  return [id, previous](const ankle::can::Frame& f) {
    if (f.id != id || f.dlc != 6) return false;
    std::int32_t p = 0;
    std::memcpy(&p, f.data.data() + 2, 4);  // little-endian on this machine and on the bus
    const bool jumped = previous->has_value() && std::abs(p - **previous) > 3000;
    *previous = p;
    return jumped;
  };
}

INSTANTIATE_TEST_SUITE_P(
    EveryFault, FaultRun,
    ::testing::Values(
        FaultCase{"drive-fault:2", "drive_fault",
                  [](const ankle::can::Frame& f) { return f.id == 0x082 && f.dlc == 8; }, true},
        FaultCase{"heartbeat-loss:2", "heartbeat_loss", nullptr, true, 2, 2},
        FaultCase{"node-reboot:3", "node_reboot",
                  [](const ankle::can::Frame& f) {
                    return f.id == 0x703 && f.dlc == 1 && f.data[0] == 0;
                  },
                  true, 0, 3},
        FaultCase{"bus-off", "bus_off",
                  [](const ankle::can::Frame& f) { return f.error && (f.id & CAN_ERR_BUSOFF); },
                  true},
        FaultCase{"frame-drop:2", "feedback_timeout", nullptr, true, 2},
        FaultCase{"frame-delay:1", "feedback_timeout", nullptr, true, 1},
        FaultCase{"load-spike:1", "force_over_limit",
                  [](const ankle::can::Frame& f) {
                    return f.id == 0x281 && std::abs(force_of(f)) > 3000;
                  },
                  true},
        // A frozen reading is revealed by the TPDO2 that repeats it once the leg has moved
        // far enough: the check is the supervisor's own; here, the reaction follows the event.
        FaultCase{"load-stuck:2", "load_cell_stuck", nullptr, false, 0},
        FaultCase{"load-noise:3", "force_fluctuation", nullptr, true, 0},
        FaultCase{"encoder-jump:2", "tracking_error", position_jump_of(0x182), false},
        FaultCase{"stop-button", "stop_button",
                  [](const ankle::can::Frame& f) { return f.id == 0x18A && (f.data[0] & 2); },
                  true},
        FaultCase{"strap-open", "strap_opened",
                  [](const ankle::can::Frame& f) { return f.id == 0x18A && !(f.data[0] & 1); },
                  false},
        // The nodes hear nothing from the master: their TPDOs stop at once (no SYNC reaches
        // them), and 150 ms after the last heartbeat they heard they protect themselves.
        FaultCase{"master-loss", "master_loss", nullptr, true, 1}),
    [](const ::testing::TestParamInfo<FaultCase>& p) {
      std::string name = p.param.fault;
      for (char& ch : name)
        ch = std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
      return name;
    });

// The master's frames stop reaching the nodes mid-motion (a cut cable): the master sees its
// feedback stop and quick-stops, which the nodes cannot hear; they protect themselves 150 ms
// after the last heartbeat they heard, and report it with EMCY 0x8130 and their heartbeats.
TEST(AnkledRun, MasterLossTheNodesProtectThemselvesAndTheMasterLatchesIt) {
  const std::string trace = temp_path("master_loss.log");
  const RunResult r =
      ankled_run({"--preset", "paper", "--fast", "--inject", "master-loss@3", "--can-log", trace});
  ASSERT_EQ(r.exit_code, 3) << r.err;
  std::set<std::string> kinds;
  for (const json& e : r.summary["safety_events"])
    kinds.insert(e["kind"].get<std::string>());
  // The drives' frames stop with the SYNCs: their load cells go quiet first (force_missing at
  // 3 cycles), their positions next (feedback_timeout after 10 ms).
  EXPECT_EQ(r.summary["safety_events"][0]["kind"], "force_missing");
  EXPECT_TRUE(kinds.count("feedback_timeout")) << r.summary["safety_events"].dump();
  EXPECT_TRUE(kinds.count("master_loss")) << r.summary["safety_events"].dump();
  EXPECT_TRUE(kinds.count("node_not_operational")) << r.summary["safety_events"].dump();

  const auto records = ankle::can::read_candump_file(trace);
  std::optional<double> last_tpdo;
  std::map<std::uint32_t, ankle::can::CandumpRecord> emcy;  // the first per node
  std::map<std::uint32_t, std::uint8_t> heartbeat_after;    // each node's last NMT state
  for (const auto& rec : records) {
    const auto& f = rec.frame;
    if (is_master_loss_emcy(f) && !emcy.count(f.id)) emcy.emplace(f.id, rec);
    if (emcy.empty() && f.id >= 0x181 && f.id <= 0x183) last_tpdo = rec.timestamp_s;
    if (!emcy.empty() && (f.id == 0x701 || f.id == 0x702 || f.id == 0x703 || f.id == 0x70A))
      heartbeat_after[f.id] = f.data[0];
  }
  ASSERT_TRUE(last_tpdo.has_value());
  ASSERT_EQ(emcy.size(), 4u) << "EMCY 0x8130 from drives 1-3 and the I/O node";
  // The last heartbeat the nodes heard went out in a cycle before the one of the last
  // answered SYNC's TPDO.
  std::optional<double> last_heard;
  for (const auto& rec : records)
    if (rec.frame.id == 0x77F && rec.timestamp_s < *last_tpdo - kCycle / 2)
      last_heard = rec.timestamp_s;
  ASSERT_TRUE(last_heard.has_value()) << "no master heartbeat in the trace";
  for (const auto& [id, rec] : emcy) {
    const double after = rec.timestamp_s - *last_heard;
    // 150 ms, plus a cycle of the consumer's granularity and one for the frame to reach the
    // master's next poll (this trace is the master's).
    EXPECT_GE(after, 0.150 - 1e-6) << std::hex << id;
    EXPECT_LE(after, 0.150 + 2 * kCycle + 1e-6) << std::hex << id;
    EXPECT_EQ(rec.frame.data[2] & 0x10, 0x10) << "error register: communication";
    if (id == 0x08A) {
      EXPECT_EQ(rec.frame.data[3] & 1, 0) << "the I/O node dropped the buckle output";
    } else {
      const int sw = rec.frame.data[3] | rec.frame.data[4] << 8;
      EXPECT_EQ(sw & 0x6F, 0x07) << "drive " << (id - 0x80) << " quick-stopping";
    }
  }
  for (const auto& [id, state] : heartbeat_after)
    EXPECT_EQ(state, 0x7F) << std::hex << id << " pre-operational";
  EXPECT_EQ(heartbeat_after.size(), 4u);
  std::remove(trace.c_str());
}

// For 100 ms drive 2's TPDOs come 25 ms late: its load cell is silent for more than 3 cycles at
// 500 Hz, a force_missing stop by default; --force-missing-ms lengthens that window as
// [safety] force_missing_ms does, and the same run completes (the feedback time-out raised
// beyond the gap in both, so that it is the load cells' window alone that decides).
TEST(AnkledRun, ForceMissingMsLengthensTheLoadCellsWindowAsTheSafetySettingDoes) {
  const std::vector<std::string> base = {
      "--preset", "paper",    "--cycles",        "1",
      "--fast",   "--inject", "frame-delay:2@1", "--feedback-timeout-ms",
      "200"};
  const RunResult stopped = ankled_run(base);
  ASSERT_EQ(stopped.exit_code, 3) << stopped.err;
  ASSERT_FALSE(stopped.summary["safety_events"].empty());
  EXPECT_EQ(stopped.summary["safety_events"][0]["kind"], "force_missing");
  std::vector<std::string> lengthened = base;
  lengthened.insert(lengthened.end(), {"--force-missing-ms", "200"});
  const RunResult completed = ankled_run(lengthened);
  EXPECT_EQ(completed.exit_code, 0) << completed.err;
  EXPECT_EQ(completed.summary["state"], "completed");
  EXPECT_TRUE(completed.summary["safety_events"].empty())
      << completed.summary["safety_events"].dump();
}

TEST(AnkledRun, SpasmReversesToNeutralAndTheSessionEndsSafe) {
  const RunResult r = ankled_run({"--preset", "paper", "--fast", "--inject", "spasm@3"});
  ASSERT_EQ(r.exit_code, 3) << r.err;
  const json& events = r.summary["safety_events"];
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events[0]["kind"], "load_reversal");
  EXPECT_EQ(events[0]["action"], "reverse_to_neutral");
  EXPECT_GE(events[0]["value"].get<double>(), events[0]["limit"].get<double>());
  const std::string state = r.summary["state"];
  EXPECT_TRUE(state == "aborted" || state == "stopped") << state;
}

TEST(AnkledRun, PaperPresetCompletesWithMetricsPerRepetitionAndATelemetryCsv) {
  const std::string csv = temp_path("telemetry.csv");
  const RunResult r =
      ankled_run({"--preset", "paper", "--cycles", "2", "--fast", "--telemetry-csv", csv});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json& s = r.summary;
  EXPECT_EQ(s["state"], "completed");
  EXPECT_EQ(s["cycles_done"], 2);
  EXPECT_TRUE(s["safety_events"].empty()) << s["safety_events"].dump();
  ASSERT_EQ(s["repetitions"].size(), 2u);
  for (const json& rep : s["repetitions"]) {
    EXPECT_NEAR(rep["rom_positive_deg"].get<double>(), 25.78, 0.2);
    EXPECT_NEAR(rep["rom_negative_deg"].get<double>(), 25.78, 0.2);
    EXPECT_LT(rep["peak_force_n"].get<double>(), 150.0) << "docs/safety.md: well under 150 N";
    EXPECT_GT(rep["peak_force_n"].get<double>(), 10.0);
    EXPECT_EQ(rep["sparc"].size(), 2u);
    EXPECT_EQ(rep["ldlj"].size(), 2u);
    EXPECT_LT(rep["max_tracking_error_mm"].get<double>(), 3.0);
  }
  EXPECT_LT(s["max_tracking_error_mm"].get<double>(), 3.0);
  EXPECT_EQ(s["loop"]["rate_hz"], 500.0);
  EXPECT_EQ(s["loop"]["clock"], "simulated");
  EXPECT_EQ(s["loop"]["overruns"], 0);

  std::ifstream in(csv);
  std::string header, line, last;
  std::getline(in, header);
  EXPECT_EQ(header,
            "t_s,planned_angle_deg,measured_angle_deg,measured_omega_deg_s,measured_accel_deg_s2,"
            "measured_jerk_deg_s3,d1_mm,d2_mm,d3_mm,f1_n,f2_n,f3_n,torque_nm,resistance_nm,"
            "patient_torque_nm,state");
  std::size_t rows = 0;
  double max_angle = 0.0, max_omega = 0.0;
  while (std::getline(in, line)) {
    ++rows;
    last = line;
    std::stringstream ss(line);
    std::string field;
    std::vector<std::string> f;
    while (std::getline(ss, field, ','))
      f.push_back(field);
    ASSERT_EQ(f.size(), 16u) << line;
    max_angle = std::max(max_angle, std::abs(std::stod(f[2])));
    max_omega = std::max(max_omega, std::abs(std::stod(f[3])));
  }
  EXPECT_GT(rows, 2u * 28u * 500u - 100u);
  EXPECT_NEAR(max_angle, 25.78, 0.2);
  EXPECT_NEAR(max_omega, 5.157, 0.1) << "measured ω_m";
  EXPECT_NE(last.find(",completed"), std::string::npos) << last;
  std::remove(csv.c_str());
}

TEST(AnkledRun, WarmUpAndHoldsComeFromThePlan) {
  const RunResult r = ankled_run(
      {"--preset", "paper", "--cycles", "3", "--warmup-cycles", "1", "--hold-s", "1", "--fast"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json& reps = r.summary["repetitions"];
  ASSERT_EQ(reps.size(), 3u);
  // Warm-up starts at half the amplitude; holds add 1 s at each end of both excursions.
  EXPECT_TRUE(reps[0]["warmup"].get<bool>());
  EXPECT_NEAR(reps[0]["rom_positive_deg"].get<double>(), 25.78 / 2, 0.2);
  for (std::size_t i = 1; i < 3; ++i) {
    EXPECT_FALSE(reps[i]["warmup"].get<bool>());
    EXPECT_NEAR(reps[i]["rom_positive_deg"].get<double>(), 25.78, 0.2);
    const double length = reps[i]["t_end_s"].get<double>() - reps[i]["t_start_s"].get<double>();
    EXPECT_NEAR(length, 28.0 + 2.0, 0.01);
  }
}

TEST(AnkledRun, BlendedBeatsTrapezoidOnTheSimulatedDeviceAsInThePaper) {
  auto run = [](const char* profile) {
    const RunResult r = ankled_run({"--preset", "paper", "--profile", profile, "--fast"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return r.summary["repetitions"].at(0);
  };
  const json blended = run("blended");
  const json trapezoid = run("trapezoid");
  const double cs_b = blended["constant_speed_fraction"];
  const double cs_t = trapezoid["constant_speed_fraction"];
  // docs/planning.md: ideal 0.5106 vs 0.4571 (+11.7 %); the compliant device keeps the ordering.
  EXPECT_GT(cs_b, cs_t * 1.08);
  EXPECT_NEAR(cs_b, 0.5106, 0.01);
  EXPECT_NEAR(cs_t, 0.4571, 0.01);
  // The trapezoid's jerk makes the 3 Hz servo ring: several fluctuations; blended none.
  EXPECT_EQ(blended["fluctuations"], 0);
  EXPECT_GE(trapezoid["fluctuations"].get<int>(), 3);
}

TEST(AnkledRun, RealTimeLoopRunsAShortSession) {
  const RunResult r =
      ankled_run({"--profile", "blended", "--motion", "plantarflexion_dorsiflexion",
                  "--amplitude-deg", "4", "--omega-max-deg-s", "8", "--ramp-s", "0.5"});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.summary.dump();
  const json& loop = r.summary["loop"];
  EXPECT_EQ(loop["clock"], "monotonic");
  EXPECT_GT(loop["cycles"].get<int>(), 500);  // the move to neutral + ~2 s of plan at 500 Hz
  EXPECT_GE(loop["jitter_max_us"].get<double>(), loop["jitter_p99_us"].get<double>());
  EXPECT_EQ(r.summary["cycles_done"], 1);
}

TEST(AnkledRun, RefusesAPlanOutOfTheDeviceLimitsBeforeAnythingMoves) {
  const RunResult r = ankled_run({"--preset", "table1-x", "--fast"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.summary["state"], "refused");
  ASSERT_FALSE(r.summary["violations"].empty());
}

// A geometry file's ROM is the device's ROM for the plan check (and the supervisor), not only
// for the kinematics: the paper preset's 28 degrees against a file's 10.
TEST(AnkledRun, TheGeometryFilesRomRefusesAPlanBeyondIt) {
  const std::string path =
      testing::TempDir() + "/run_geometry_" + std::to_string(::getpid()) + ".toml";
  {
    std::ofstream out(path);
    out << "[limits.rom_deg]\nplantarflexion = 10\n";
  }
  const RunResult r = ankled_run({"--preset", "paper", "--fast", "--geometry", path});
  std::remove(path.c_str());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(r.summary["state"], "refused");
  bool plantarflexion = false;
  for (const auto& v : r.summary["violations"])
    plantarflexion = plantarflexion || v["limit"] == "plantarflexion";
  EXPECT_TRUE(plantarflexion) << r.summary.dump();
}

TEST(AnkledRun, BadInputIsAClearErrorWithExitCode2) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"--preset", "paper", "--inject", "meltdown@1"},
        std::vector<std::string>{"--preset", "paper", "--inject", "bus-off:2@1"},
        std::vector<std::string>{"--preset", "nope"},
        std::vector<std::string>{"--preset", "paper", "--ramp-s", "nan"},
        std::vector<std::string>{"--preset", "paper", "--rate-hz", "5000"},
        std::vector<std::string>{"--preset", "paper", "--feedback-timeout-ms", "0.5"},
        std::vector<std::string>{"--preset", "paper", "--feedback-timeout-ms", "5000"},
        std::vector<std::string>{"--preset", "paper", "--force-missing-ms", "-1"},
        std::vector<std::string>{"--preset", "paper", "--force-missing-ms", "2000"},
        std::vector<std::string>{"--preset", "paper", "--master-heartbeat-consumer-ms", "60"},
        std::vector<std::string>{"--preset", "paper", "--can", "udp:127.0.0.1:1", "--fast"}}) {
    const RunResult r = ankled_run(args);
    EXPECT_EQ(r.exit_code, 2) << args[args.size() - 1];
    EXPECT_NE(r.err.find("ankled: error:"), std::string::npos) << r.err;
  }
  // The option the user typed, not the planner's field name (warmup_start_fraction).
  const RunResult r = ankled_run({"--preset", "paper", "--warmup-start", "2"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--warmup-start: must be in (0, 1]"), std::string::npos) << r.err;
}

}  // namespace
