// CiA 306 electronic data sheets (EDS) and device configuration files (DCF): a strict reader
// that refuses a malformed file by file, line and key before anything uses it, the values an
// entry's DefaultValue or ParameterValue stands for (with $NODEID), and a DCF writer. The
// simulator builds its nodes' dictionaries from the shipped EDS files (drivers/sim/eds/);
// docs/can.md, "EDS and DCF".
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "ankle/canopen/sdo.hpp"

namespace ankle::canopen {

/// The CiA 301 data types an EDS names by number (DataType=0x0007).
enum class EdsDataType : std::uint16_t {
  boolean = 0x0001,
  integer8 = 0x0002,
  integer16 = 0x0003,
  integer32 = 0x0004,
  unsigned8 = 0x0005,
  unsigned16 = 0x0006,
  unsigned32 = 0x0007,
  real32 = 0x0008,
  visible_string = 0x0009,
  octet_string = 0x000A,
  unicode_string = 0x000B,
  domain = 0x000F,
  real64 = 0x0011,
  integer64 = 0x0015,
  unsigned64 = 0x001B,
};

/// AccessType: ro, wo, rw, const, rwr (rw, read by TPDO), rww (rw, written by RPDO).
enum class EdsAccess : std::uint8_t { ro, wo, rw, constant, rwr, rww };

/// Bytes of a value of `type`; 0 for the types of any length (strings, domain).
[[nodiscard]] std::size_t size_of(EdsDataType type) noexcept;
/// Whether an SDO upload (read) or download (write) of an entry with `access` is allowed.
[[nodiscard]] bool readable(EdsAccess access) noexcept;
[[nodiscard]] bool writable(EdsAccess access) noexcept;

/// One value of the dictionary: a VAR object (sub-index 0) or one sub-index of an ARRAY/RECORD.
struct EdsEntry {
  ObjectAddress address;
  std::string name;
  EdsDataType data_type = EdsDataType::unsigned8;
  EdsAccess access = EdsAccess::ro;
  std::string default_value;  ///< as written; integers may add $NODEID
  bool pdo_mapping = false;
  std::optional<std::int64_t> low_limit, high_limit;
  std::optional<std::string> parameter_value;  ///< a DCF's configured value
  int line = 0;                                ///< of its section header
};

/// One index: a VAR (one entry) or an ARRAY (0x8) / RECORD (0x9) of sub-indices.
struct EdsObject {
  std::uint16_t index = 0;
  std::string name;
  std::uint8_t object_type = 0x7;
  std::vector<EdsEntry> entries;  ///< by sub-index
};

/// A section that is not an object ([FileInfo], [DeviceInfo], ...), kept for the DCF.
struct EdsSection {
  std::string name;
  std::vector<std::pair<std::string, std::string>> keys;
};

struct Eds {
  std::string file;  ///< the name errors and logs give
  std::vector<EdsSection> sections;
  std::vector<EdsObject> objects;       ///< by index
  std::optional<std::uint8_t> node_id;  ///< a DCF's [DeviceComissioning] NodeID

  [[nodiscard]] const EdsEntry* find(ObjectAddress a) const noexcept;
  /// Every entry, by index and sub-index.
  [[nodiscard]] std::vector<const EdsEntry*> entries() const;
  /// A key of a non-object section ("DeviceInfo", "ProductNumber"); empty when absent.
  [[nodiscard]] std::string info(std::string_view section, std::string_view key) const;
};

/// A malformed or inconsistent file: what() is "FILE:LINE: [SECTION] KEY: why".
class EdsError : public std::runtime_error {
 public:
  EdsError(const std::string& file, int line, const std::string& where, const std::string& why);
};

/// Reads an EDS or DCF from `text`; `file` names it in errors. Throws EdsError.
[[nodiscard]] Eds parse_eds(std::string_view text, const std::string& file);
/// Reads an EDS or DCF file. Throws EdsError (also when it cannot be read).
[[nodiscard]] Eds load_eds(const std::filesystem::path& path);

/// The bytes `text` (a DefaultValue or ParameterValue of `entry`) stands for on node `node_id`,
/// little-endian in the entry's type. Throws EdsError when it is not a value of that type or
/// lies outside the entry's limits.
[[nodiscard]] std::vector<std::uint8_t> eds_value(const EdsEntry& entry, std::string_view text,
                                                  std::uint8_t node_id, const std::string& file);
/// The entry's DefaultValue as bytes on node `node_id`.
[[nodiscard]] std::vector<std::uint8_t> default_value(const Eds& eds, const EdsEntry& entry,
                                                      std::uint8_t node_id);
/// `value` (bytes of the entry's type) as a DefaultValue/ParameterValue text.
[[nodiscard]] std::string eds_text(const EdsEntry& entry, std::span<const std::uint8_t> value);

/// A configured value of one entry, as the device holds it.
struct ConfiguredValue {
  ObjectAddress address;
  std::vector<std::uint8_t> value;
};
/// The DCF of node `node_id` made from `eds`: its sections, [DeviceComissioning] with the node
/// id and name, and a ParameterValue for each of `values`. Throws EdsError for a value of an
/// entry the EDS does not have, or of the wrong length for its type.
[[nodiscard]] std::string write_dcf(const Eds& eds, std::uint8_t node_id,
                                    const std::string& node_name,
                                    const std::vector<ConfiguredValue>& values);

}  // namespace ankle::canopen
