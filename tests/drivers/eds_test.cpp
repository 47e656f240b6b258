// The CiA 306 reader and writer (ankle/canopen/eds.hpp): every shipped EDS parses and is the one
// compiled into the simulator, malformed files are refused by file, line and key, values with
// $NODEID, and a DCF read back. The simulator's dictionaries against the files: eds_sim_test.cpp.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "ankle/canopen/eds.hpp"
#include "ankle/sim/shipped_eds.hpp"

namespace ankle {
namespace {

using canopen::EdsError;
using canopen::parse_eds;

std::string file_text(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The tests run in the source tree (ankle_unit_test's WORKING_DIRECTORY).
constexpr const char* kDrivePath = "drivers/sim/eds/ankle-sim-drive.eds";
constexpr const char* kIoPath = "drivers/sim/eds/ankle-sim-io.eds";

TEST(ShippedEds, EveryFileParsesAndIsTheOneTheSimulatorHas) {
  for (const char* path : {kDrivePath, kIoPath}) {
    const canopen::Eds eds = canopen::load_eds(path);
    EXPECT_GT(eds.entries().size(), 100u) << path;
    for (const std::uint16_t index : {0x1000, 0x1001, 0x1018, 0x1017, 0x1400, 0x1A03})
      EXPECT_NE(eds.find({index, 0}), nullptr) << path << " " << index;
  }
  EXPECT_EQ(sim::drive_eds_text(), file_text(kDrivePath)) << "rebuild: the compiled-in EDS is old";
  EXPECT_EQ(sim::io_eds_text(), file_text(kIoPath));
  EXPECT_EQ(sim::drive_eds().info("DeviceInfo", "ProductNumber"), "0x00000192");
  EXPECT_EQ(sim::io_eds().info("DeviceInfo", "ProductNumber"), "0x00000191");
}

TEST(ShippedEds, TheDriveDescribesWhatTheMasterUses) {
  const canopen::Eds& eds = sim::drive_eds();
  const canopen::EdsEntry* force = eds.find({0x2100, 0});
  ASSERT_NE(force, nullptr);
  EXPECT_EQ(force->data_type, canopen::EdsDataType::integer16);
  EXPECT_TRUE(force->pdo_mapping);
  EXPECT_EQ(force->access, canopen::EdsAccess::ro);
  const canopen::EdsEntry* mode = eds.find({0x6060, 0});
  ASSERT_NE(mode, nullptr);
  EXPECT_EQ(mode->data_type, canopen::EdsDataType::integer8);
  // TPDO1's COB-ID is the predefined connection set's for the node it sits on.
  const auto cob = canopen::default_value(eds, *eds.find({0x1800, 1}), 3);
  EXPECT_EQ(cob, (std::vector<std::uint8_t>{0x83, 0x01, 0x00, 0x00}));
  const auto invalid = canopen::default_value(sim::io_eds(), *sim::io_eds().find({0x1801, 1}), 10);
  EXPECT_EQ(invalid, (std::vector<std::uint8_t>{0x8A, 0x02, 0x00, 0x80}));
}

// A small valid file; each malformed variant below changes one thing in it.
const std::string kMinimal = R"([FileInfo]
FileName=t.eds
EDSVersion=4.0

[DeviceInfo]
VendorNumber=0x1

[MandatoryObjects]
SupportedObjects=3
1=0x1000
2=0x1001
3=0x1018

[OptionalObjects]
SupportedObjects=1
1=0x6007

[1000]
ParameterName=Device type
ObjectType=0x7
DataType=0x0007
AccessType=ro
DefaultValue=0x00020192
PDOMapping=0

[1001]
ParameterName=Error register
DataType=0x0005
AccessType=ro
DefaultValue=0

[1018]
ParameterName=Identity
ObjectType=0x9
SubNumber=2

[1018sub0]
ParameterName=Highest sub-index
DataType=0x0005
AccessType=ro
DefaultValue=1

[1018sub1]
ParameterName=Serial
DataType=0x0007
AccessType=ro
DefaultValue=$NODEID+0x100

[6007]
ParameterName=Abort connection option code
DataType=0x0003
AccessType=rw
DefaultValue=1
LowLimit=0
HighLimit=3
)";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

TEST(EdsReader, TheMinimalFileParses) {
  const canopen::Eds eds = parse_eds(kMinimal, "t.eds");
  ASSERT_EQ(eds.objects.size(), 4u);
  EXPECT_EQ(canopen::default_value(eds, *eds.find({0x1018, 1}), 5),
            (std::vector<std::uint8_t>{0x05, 0x01, 0, 0}));
  EXPECT_EQ(eds.find({0x6007, 0})->low_limit, 0);
  EXPECT_EQ(eds.find({0x6007, 0})->high_limit, 3);
  EXPECT_FALSE(eds.node_id.has_value());
}

struct Malformed {
  const char* what;
  std::string from, to;
  const char* message;  ///< what the error must say: file, line, section and key, why
};

class RefusedByName : public ::testing::TestWithParam<Malformed> {};

TEST_P(RefusedByName, NamesFileLineAndKey) {
  const Malformed& m = GetParam();
  const std::string text = replaced(kMinimal, m.from, m.to);
  try {
    (void)parse_eds(text, "t.eds");
    FAIL() << m.what << ": accepted";
  } catch (const EdsError& e) {
    EXPECT_NE(std::string(e.what()).find(m.message), std::string::npos)
        << m.what << ": " << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Eds, RefusedByName,
    ::testing::Values(
        Malformed{"no DataType", "DataType=0x0007\nAccessType=ro\nDefaultValue=0x00020192",
                  "AccessType=ro\nDefaultValue=0x00020192", "t.eds:18: [1000] DataType: missing"},
        Malformed{"unknown DataType", "DataType=0x0007\nAccessType=ro\nDefaultValue=0x0002",
                  "DataType=0x0042\nAccessType=ro\nDefaultValue=0x0002",
                  "t.eds:21: [1000] DataType: not a CiA 301 data type: 0x0042"},
        Malformed{"unknown AccessType", "AccessType=rw\nDefaultValue=1",
                  "AccessType=rx\nDefaultValue=1",
                  "[6007] AccessType: not ro, wo, rw, rwr, rww or const: rx"},
        Malformed{"value too large", "DataType=0x0005\nAccessType=ro\nDefaultValue=0\n",
                  "DataType=0x0005\nAccessType=ro\nDefaultValue=256\n",
                  "t.eds:30: [1001] DefaultValue: 256 does not fit type 0x0005"},
        Malformed{"value beyond HighLimit", "DefaultValue=1\nLowLimit", "DefaultValue=4\nLowLimit",
                  "[6007] DefaultValue: 4 outside LowLimit..HighLimit"},
        Malformed{"not a number", "DefaultValue=$NODEID+0x100", "DefaultValue=$NODEID+0x1G0",
                  "[1018sub1] DefaultValue"},
        Malformed{"object not listed", "1=0x6007", "1=0x6008",
                  "t.eds:49: [6007]: object not in any object list"},
        Malformed{"listed without section", "SupportedObjects=1\n1=0x6007",
                  "SupportedObjects=2\n1=0x6007\n2=0x6040",
                  "t.eds:17: [6040]: listed but no section"},
        Malformed{"list count wrong", "SupportedObjects=1", "SupportedObjects=2",
                  "t.eds:15: [OptionalObjects] SupportedObjects: says 2, the section lists 1"},
        Malformed{"SubNumber wrong", "SubNumber=2", "SubNumber=3",
                  "t.eds:35: [1018] SubNumber: says 3, the file has 2 sub-index sections"},
        Malformed{"no sub-index 0", "[1018sub0]", "[1018sub2]", "[1018]: no sub-index 0"},
        Malformed{"key twice", "PDOMapping=0\n", "PDOMapping=0\npdomapping=1\n",
                  "t.eds:25: [1000] pdomapping: key given twice"},
        Malformed{"section twice", "[1001]", "[1000]", "t.eds:26: [1000]: section given twice"},
        Malformed{"misspelt key", "DefaultValue=0\n\n[1018]", "DefaultVaule=0\n\n[1018]",
                  "t.eds:30: [1001] DefaultVaule: unknown key"},
        Malformed{"garbage line", "EDSVersion=4.0", "EDSVersion 4.0",
                  "t.eds:3: EDSVersion 4.0: neither [section], key=value nor ;"},
        Malformed{"unclosed section", "[DeviceInfo]", "[DeviceInfo",
                  "t.eds:5: [DeviceInfo: no closing ]"},
        Malformed{"mandatory object missing", "SupportedObjects=3\n1=0x1000\n2=0x1001\n3=0x1018",
                  "SupportedObjects=2\n1=0x1000\n2=0x1001",
                  "t.eds:8: [MandatoryObjects]: does not list 0x1018"},
        Malformed{"PDOMapping not 0/1", "PDOMapping=0", "PDOMapping=yes",
                  "[1000] PDOMapping: not 0 or 1: yes"},
        Malformed{"ObjectType unknown", "ObjectType=0x9", "ObjectType=0x5",
                  "[1018] ObjectType: not 0x7 (VAR), 0x8 (ARRAY) or 0x9 (RECORD): 0x5"},
        Malformed{"sub-index of a VAR", "[1018sub1]", "[1001sub1]",
                  "[1001sub1]: sub-index of a VAR"},
        Malformed{"DCF node id out of range", "[DeviceInfo]",
                  "[DeviceComissioning]\nNodeID=200\n\n[DeviceInfo]",
                  "t.eds:6: [DeviceComissioning] NodeID: not 1..127: 200"}));

TEST(EdsReader, AFileThatCannotBeReadIsNamed) {
  try {
    (void)canopen::load_eds("/nonexistent/x.eds");
    FAIL() << "accepted";
  } catch (const EdsError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/x.eds:0: file: cannot be read");
  }
}

TEST(EdsValues, IntegersInEveryNotationAndType) {
  canopen::EdsEntry e;
  e.data_type = canopen::EdsDataType::integer8;
  EXPECT_EQ(canopen::eds_value(e, "-3", 1, "t"), (std::vector<std::uint8_t>{0xFD}));
  EXPECT_THROW((void)canopen::eds_value(e, "128", 1, "t"), EdsError);
  e.data_type = canopen::EdsDataType::unsigned16;
  EXPECT_EQ(canopen::eds_value(e, "0x1234", 1, "t"), (std::vector<std::uint8_t>{0x34, 0x12}));
  EXPECT_EQ(canopen::eds_value(e, "010", 1, "t"), (std::vector<std::uint8_t>{8, 0}));  // octal
  EXPECT_EQ(canopen::eds_value(e, "0x580+$NODEID", 0x22, "t"),
            (std::vector<std::uint8_t>{0xA2, 0x05}));
  EXPECT_THROW((void)canopen::eds_value(e, "-1", 1, "t"), EdsError);
  e.data_type = canopen::EdsDataType::visible_string;
  EXPECT_EQ(canopen::eds_value(e, "ab", 1, "t"), (std::vector<std::uint8_t>{'a', 'b'}));
  e.data_type = canopen::EdsDataType::integer16;
  const std::vector<std::uint8_t> minus_two{0xFE, 0xFF};
  EXPECT_EQ(canopen::eds_text(e, minus_two), "-2");
  e.data_type = canopen::EdsDataType::unsigned32;
  const std::vector<std::uint8_t> cob{0x81, 0x01, 0, 0x80};
  EXPECT_EQ(canopen::eds_text(e, cob), "0x80000181");
}

TEST(Dcf, WrittenForANodeReadsBackWithItsConfiguredValues) {
  const canopen::Eds& eds = sim::drive_eds();
  const std::vector<canopen::ConfiguredValue> values{
      {{0x1017, 0}, {100, 0}},                  // heartbeat 100 ms
      {{0x1800, 1}, {0x82, 0x01, 0x00, 0x80}},  // TPDO1 off
      {{0x6060, 0}, {8}},                       // CSP
      {{0x6007, 0}, {3, 0}}};
  const std::string text = canopen::write_dcf(eds, 2, "ankle-sim drive", values);
  const canopen::Eds dcf = parse_eds(text, "node-2.dcf");
  EXPECT_EQ(dcf.node_id, 2);
  EXPECT_EQ(dcf.info("DeviceComissioning", "NodeName"), "ankle-sim drive");
  EXPECT_EQ(dcf.entries().size(), eds.entries().size());
  for (const canopen::ConfiguredValue& v : values) {
    const canopen::EdsEntry* e = dcf.find(v.address);
    ASSERT_NE(e, nullptr);
    ASSERT_TRUE(e->parameter_value.has_value()) << canopen::to_string(v.address);
    EXPECT_EQ(canopen::eds_value(*e, *e->parameter_value, 2, dcf.file), v.value)
        << canopen::to_string(v.address);
  }
  // Everything else is the EDS's, unconfigured.
  EXPECT_FALSE(dcf.find({0x1400, 1})->parameter_value.has_value());
  EXPECT_EQ(dcf.find({0x1400, 1})->default_value, "$NODEID+0x200");
}

TEST(Dcf, AValueOfTheWrongLengthOrObjectIsRefused) {
  const canopen::Eds& eds = sim::drive_eds();
  EXPECT_THROW((void)canopen::write_dcf(eds, 1, "d", {{{0x1017, 0}, {100}}}), EdsError);
  EXPECT_THROW((void)canopen::write_dcf(eds, 1, "d", {{{0x7777, 0}, {1}}}), EdsError);
}

}  // namespace
}  // namespace ankle
