// A node's object dictionary for the simulated device: typed entries with access rights and
// value limits, made from the node's EDS (drivers/sim/eds/), so SDO transfers succeed and abort
// exactly as they would on hardware and as the shipped EDS says.
#pragma once

#include <cstdint>
#include <cstring>
#include <map>
#include <optional>
#include <span>
#include <system_error>
#include <vector>

#include "ankle/canopen/eds.hpp"
#include "ankle/canopen/sdo.hpp"

namespace ankle::sim {

using canopen::ObjectAddress;

class ObjectDictionary {
 public:
  enum class Access : std::uint8_t { read_only, read_write, write_only };
  /// Which way a PDO carries an object: a TPDO reads it, an RPDO writes it.
  enum class Direction : std::uint8_t { transmit, receive };

  /// Every entry of `eds` with its DefaultValue on node `node_id`: access, PDO mapping, length
  /// (fixed by the DataType, any for strings and domains) and LowLimit/HighLimit.
  void load(const canopen::Eds& eds, std::uint8_t node_id);
  /// SDO access: abort codes as std::error_code (no object, no subindex, access, length, and
  /// for a write a value outside the entry's limits).
  [[nodiscard]] std::error_code read(ObjectAddress a, std::vector<std::uint8_t>& out) const;
  [[nodiscard]] std::error_code write(ObjectAddress a, std::span<const std::uint8_t> data);
  /// What write() would answer on the object, its access and (when given) the length, without
  /// writing.
  [[nodiscard]] std::error_code check_write(ObjectAddress a, std::optional<std::size_t> size) const;

  /// Device-internal access, ignoring access rights.
  template <typename T>
  [[nodiscard]] T get(ObjectAddress a) const {
    T v{};
    const auto* e = find(a);
    if (e != nullptr) std::memcpy(&v, e->value.data(), std::min(sizeof(T), e->value.size()));
    return v;
  }
  template <typename T>
  void set(ObjectAddress a, T v) {
    if (auto* e = find(a)) std::memcpy(e->value.data(), &v, std::min(sizeof(T), e->value.size()));
  }
  /// Size in bits of a mappable entry; 0 when it does not exist or cannot be mapped that way
  /// (an RPDO needs write access, a TPDO read access).
  [[nodiscard]] int mappable_bits(ObjectAddress a, Direction direction) const;
  /// How many entries (index and sub-index) there are.
  [[nodiscard]] std::size_t size() const noexcept { return entries_.size(); }
  /// The entry's value, whatever its access; nullptr when it does not exist.
  [[nodiscard]] const std::vector<std::uint8_t>* value(ObjectAddress a) const;
  [[nodiscard]] std::uint8_t* data(ObjectAddress a);
  [[nodiscard]] const std::uint8_t* data(ObjectAddress a) const;

 private:
  struct Entry {
    Access access = Access::read_only;
    std::vector<std::uint8_t> value;
    bool variable = false;
    bool mappable = false;
    bool is_signed = false;  ///< how the limits read the value
    std::optional<std::int64_t> low, high;
  };
  /// value_range when `data` lies outside the entry's limits.
  [[nodiscard]] static std::error_code check_limits(const Entry& e,
                                                    std::span<const std::uint8_t> data);
  static std::uint32_t key(ObjectAddress a) {
    return static_cast<std::uint32_t>(a.index) << 8 | a.subindex;
  }
  const Entry* find(ObjectAddress a) const;
  Entry* find(ObjectAddress a);
  /// no_subindex when the index exists, else no_object.
  [[nodiscard]] std::error_code absent(ObjectAddress a) const;
  std::map<std::uint32_t, Entry> entries_;
};

}  // namespace ankle::sim
