// The simulator's dictionaries are the shipped EDS files: every entry of each file is in the
// node after power-on with its default, access and length, nothing else is, and a download of
// the wrong length or outside the file's limits aborts as a real drive does.
#include <gtest/gtest.h>

#include "ankle/canopen/eds.hpp"
#include "ankle/sim/boot_dcf.hpp"
#include "ankle/sim/sim_device.hpp"
#include "ankle/sim/sim_node.hpp"

namespace ankle {
namespace {

using canopen::ObjectAddress;

class PoweredDevice : public ::testing::Test {
 protected:
  void SetUp() override { device.power_on(out); }
  /// The abort code of an expedited download to `node`, 0 when it succeeded.
  std::uint32_t download(std::uint8_t node, ObjectAddress a, std::vector<std::uint8_t> data) {
    out.clear();
    device.handle(canopen::sdo_download_expedited(node, a, data), out);
    for (const can::Frame& f : out) {
      if (f.id != canopen::kSdoResponseBase + node) continue;
      const canopen::SdoMessage m = canopen::decode_sdo_response(f);
      return m.kind == canopen::SdoMessage::Kind::abort ? m.value : 0;
    }
    ADD_FAILURE() << "no SDO answer";
    return 1;
  }
  sim::SimDevice device;
  std::vector<can::Frame> out;
};

TEST_F(PoweredDevice, EveryNodeHoldsExactlyItsEdsEntriesWithTheirDefaults) {
  for (int slot = 0; slot < 4; ++slot) {
    const sim::SimNode& node = device.node(slot);
    const canopen::Eds& eds = sim::eds_of_slot(slot);
    const auto& od = node.od();
    EXPECT_EQ(od.size(), eds.entries().size()) << eds.file;
    for (const canopen::EdsEntry* e : eds.entries()) {
      const std::string where = eds.file + " " + canopen::to_string(e->address);
      const auto* value = od.value(e->address);
      ASSERT_NE(value, nullptr) << where;
      EXPECT_EQ(*value, canopen::default_value(eds, *e, node.id())) << where;
      const std::size_t size = canopen::size_of(e->data_type);
      const auto ec = od.check_write(e->address, size == 0 ? value->size() : size);
      if (canopen::writable(e->access))
        EXPECT_FALSE(ec) << where << ": " << ec.message();
      else
        EXPECT_EQ(ec, canopen::SdoAbort::read_only) << where;
      if (size != 0 && canopen::writable(e->access))
        EXPECT_EQ(od.check_write(e->address, size + 1), canopen::SdoAbort::length_mismatch)
            << where;
      const bool transmit =
          od.mappable_bits(e->address, sim::ObjectDictionary::Direction::transmit) != 0;
      EXPECT_EQ(transmit, e->pdo_mapping && canopen::readable(e->access)) << where;
    }
  }
}

TEST_F(PoweredDevice, ADownloadOfTheWrongLengthOrBeyondTheLimitsAborts) {
  // 0x1017 is UNSIGNED16 in the EDS: one byte or three are refused, two are taken.
  EXPECT_EQ(download(1, {0x1017, 0}, {100}), 0x06070010U);
  EXPECT_EQ(download(1, {0x1017, 0}, {100, 0, 0}), 0x06070010U);
  EXPECT_EQ(download(1, {0x1017, 0}, {100, 0}), 0U);
  // 0x6007 has LowLimit 0, HighLimit 3 in the EDS; 0x60C2:02 -6..0.
  EXPECT_EQ(download(2, {0x6007, 0}, {4, 0}), 0x06090030U);
  EXPECT_EQ(download(2, {0x6007, 0}, {3, 0}), 0U);
  EXPECT_EQ(download(2, {0x60C2, 2}, {1}), 0x06090030U);
  EXPECT_EQ(download(2, {0x60C2, 2}, {0xFD}), 0U);
  EXPECT_EQ(download(3, {0x6085, 0}, {0, 0, 0, 0}), 0x06090030U);   // LowLimit 1
  EXPECT_EQ(download(10, {0x1000, 0}, {0, 0, 0, 0}), 0x06010002U);  // ro
}

TEST(DownloadMismatch, NamesTheObjectAndWhy) {
  const canopen::Eds& eds = sim::eds_of_slot(0);
  EXPECT_EQ(sim::download_mismatch(eds, {0x1017, 0}, 2), "");
  EXPECT_EQ(sim::download_mismatch(eds, {0x1017, 0}, 4),
            "0x1017:00 of ankle-sim-drive.eds (Producer heartbeat time): 4 bytes written, its "
            "DataType 0x0006 has 2");
  EXPECT_NE(sim::download_mismatch(eds, {0x1000, 0}, 4).find("not writable"), std::string::npos);
  EXPECT_NE(sim::download_mismatch(eds, {0x7777, 0}, 4).find("not in the EDS"), std::string::npos);
}

}  // namespace
}  // namespace ankle
