// The simulated device on its own for the simulator's tests (tests/drivers/sim_*_test.cpp),
// talked to with the frames a master sends (SDO, NMT, RPDO, SYNC and the master's heartbeat)
// on a clock stepped by hand: every frame it sends is kept with its time, every reaction it
// reports too.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "ankle/canopen/cia402.hpp"
#include "ankle/canopen/sdo.hpp"
#include "ankle/canopen/services.hpp"
#include "ankle/sim/faults.hpp"
#include "ankle/sim/servo_model.hpp"
#include "ankle/sim/sim_device.hpp"

namespace ankle::sim {

using canopen::NmtState;
using canopen::PowerState;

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

  /// An upload of any length (expedited or segmented); fails the test on an abort.
  std::vector<std::uint8_t> read_bytes(std::uint8_t node, ObjectAddress a) {
    canopen::SdoMessage m = exchange(node, canopen::sdo_upload_initiate(node, a));
    if (m.kind == canopen::SdoMessage::Kind::upload_expedited)
      return {m.data.begin(), m.data.begin() + m.length};
    EXPECT_EQ(m.kind, canopen::SdoMessage::Kind::upload_initiate_ok) << canopen::to_string(a);
    std::vector<std::uint8_t> bytes;
    for (bool toggle = false, last = false; !last; toggle = !toggle) {
      m = exchange(node, canopen::sdo_upload_segment(node, toggle));
      if (m.kind != canopen::SdoMessage::Kind::upload_segment_data) {
        ADD_FAILURE() << canopen::to_string(a) << ": no segment";
        break;
      }
      bytes.insert(bytes.end(), m.data.begin(), m.data.begin() + m.length);
      last = m.last;
    }
    return bytes;
  }
  /// The abort code an upload gets (0: none).
  std::uint32_t read_abort(std::uint8_t node, ObjectAddress a) {
    return abort_code(exchange(node, canopen::sdo_upload_initiate(node, a)));
  }
  /// The abort code a download gets (0: none).
  std::uint32_t write_abort(std::uint8_t node, ObjectAddress a, std::uint32_t value,
                            std::size_t size) {
    return abort_code(write(node, a, value, size));
  }

  /// Maps a PDO as CiA 301 says (and the master does): made invalid, mapping cleared,
  /// entries, count, transmission type, valid again with `cob_id`.
  void map_pdo(std::uint8_t node, std::uint16_t comm, std::uint32_t cob_id,
               const std::vector<std::uint32_t>& entries, std::uint8_t transmission_type = 1) {
    const auto map = static_cast<std::uint16_t>(comm + 0x200);
    expect_ok(write(node, {comm, 1}, cob_id | 0x80000000U, 4));
    expect_ok(write(node, {map, 0}, 0, 1));
    std::uint8_t sub = 1;
    for (const std::uint32_t e : entries)
      expect_ok(write(node, {map, sub++}, e, 4));
    expect_ok(write(node, {map, 0}, static_cast<std::uint32_t>(entries.size()), 1));
    expect_ok(write(node, {comm, 2}, transmission_type, 1));
    expect_ok(write(node, {comm, 1}, cob_id, 4));
  }
  /// Makes a PDO invalid (bit 31 of its COB-ID).
  void disable_pdo(std::uint8_t node, std::uint16_t comm) {
    expect_ok(write(node, {comm, 1}, read(node, {comm, 1}) | 0x80000000U, 4));
  }

  /// What canopen::Master::boot() writes (docs/can.md): the PDOs (the drive's own RPDO2,
  /// TPDO3 and TPDO4 left as they ship), the mode, the watch on the master; then NMT start.
  void configure(bool watch_master = true) {
    for (std::uint8_t node : {1, 2, 3}) {
      map_pdo(node, 0x1400, 0x200U + node, {0x60400010, 0x607A0020});
      map_pdo(node, 0x1800, 0x180U + node, {0x60410010, 0x60640020});
      map_pdo(node, 0x1801, 0x280U + node, {0x21000010, 0x606C0020});
      expect_ok(write(node, {0x6060, 0}, 8, 1));
      expect_ok(write(node, {0x6007, 0}, 3, 2));
      expect_ok(write(node, {0x605A, 0}, 2, 2));
    }
    map_pdo(10, 0x1400, 0x20A, {0x62000108});
    map_pdo(10, 0x1800, 0x18A, {0x60000108});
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

  static void expect_ok(const canopen::SdoMessage& m) {
    EXPECT_EQ(m.kind, canopen::SdoMessage::Kind::download_initiate_ok)
        << canopen::to_string(m.address) << " abort " << std::hex << m.value;
  }
  /// The abort code of an answer (0 when it is none).
  static std::uint32_t abort_code(const canopen::SdoMessage& m) {
    return m.kind == canopen::SdoMessage::Kind::abort ? m.value : 0;
  }
  /// The request's answer from `node`; none (and a failure) when it does not answer.
  canopen::SdoMessage exchange(std::uint8_t node, const can::Frame& request) {
    const std::size_t first = frames.size();
    handle(request);
    for (std::size_t k = first; k < frames.size(); ++k)
      if (frames[k].second.id == canopen::kSdoResponseBase + node)
        return canopen::decode_sdo_response(frames[k].second);
    ADD_FAILURE() << "no SDO answer from node " << int(node);
    return {};
  }

 private:
  void keep() {
    for (const auto& f : out_)
      frames.emplace_back(t_, f);
    out_.clear();
  }
  double t_ = 0.0;
  std::vector<can::Frame> out_;
};

}  // namespace ankle::sim
