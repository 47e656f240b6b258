#include "ankle/sim/object_dictionary.hpp"

#include <algorithm>

namespace ankle::sim {

using canopen::SdoAbort;

void ObjectDictionary::load(const canopen::Eds& eds, std::uint8_t node_id) {
  using canopen::EdsAccess;
  using canopen::EdsDataType;
  entries_.clear();
  for (const canopen::EdsEntry* e : eds.entries()) {
    const Access access = e->access == EdsAccess::wo ? Access::write_only
                          : e->access == EdsAccess::ro || e->access == EdsAccess::constant
                              ? Access::read_only
                              : Access::read_write;
    const bool is_signed =
        e->data_type == EdsDataType::integer8 || e->data_type == EdsDataType::integer16 ||
        e->data_type == EdsDataType::integer32 || e->data_type == EdsDataType::integer64;
    entries_[key(e->address)] = Entry{access,
                                      canopen::default_value(eds, *e, node_id),
                                      canopen::size_of(e->data_type) == 0,
                                      e->pdo_mapping,
                                      is_signed,
                                      e->low_limit,
                                      e->high_limit};
  }
}

std::error_code ObjectDictionary::check_limits(const Entry& e, std::span<const std::uint8_t> data) {
  if ((!e.low && !e.high) || e.variable || data.empty() || data.size() > 8) return {};
  std::uint64_t u = 0;
  for (std::size_t i = 0; i < data.size(); ++i)
    u |= static_cast<std::uint64_t>(data[i]) << (8 * i);
  const auto bits = static_cast<unsigned>(data.size() * 8);
  std::int64_t v = static_cast<std::int64_t>(u);
  if (e.is_signed && bits < 64 && (u >> (bits - 1)) != 0) v -= std::int64_t{1} << bits;
  const bool outside = (e.low && v < *e.low) || (e.high && v > *e.high);
  return outside ? SdoAbort::value_range : std::error_code{};
}

const ObjectDictionary::Entry* ObjectDictionary::find(ObjectAddress a) const {
  const auto it = entries_.find(key(a));
  return it == entries_.end() ? nullptr : &it->second;
}
ObjectDictionary::Entry* ObjectDictionary::find(ObjectAddress a) {
  const auto it = entries_.find(key(a));
  return it == entries_.end() ? nullptr : &it->second;
}

std::error_code ObjectDictionary::absent(ObjectAddress a) const {
  const auto any = entries_.lower_bound(key({a.index, 0}));
  const bool index_exists = any != entries_.end() && (any->first >> 8) == a.index;
  return index_exists ? SdoAbort::no_subindex : SdoAbort::no_object;
}

std::error_code ObjectDictionary::read(ObjectAddress a, std::vector<std::uint8_t>& out) const {
  const Entry* e = find(a);
  if (e == nullptr) return absent(a);
  if (e->access == Access::write_only) return SdoAbort::write_only;
  out = e->value;
  return {};
}

std::error_code ObjectDictionary::check_write(ObjectAddress a,
                                              std::optional<std::size_t> size) const {
  const Entry* e = find(a);
  if (e == nullptr) return absent(a);
  if (e->access == Access::read_only) return SdoAbort::read_only;
  if (size && !e->variable && *size != e->value.size()) return SdoAbort::length_mismatch;
  return {};
}

std::error_code ObjectDictionary::write(ObjectAddress a, std::span<const std::uint8_t> data) {
  if (const auto ec = check_write(a, data.size())) return ec;
  Entry* e = find(a);
  if (const auto ec = check_limits(*e, data)) return ec;
  if (e->variable) {
    e->value.assign(data.begin(), data.end());
    return {};
  }
  std::copy(data.begin(), data.end(), e->value.begin());
  return {};
}

int ObjectDictionary::mappable_bits(ObjectAddress a, Direction direction) const {
  const Entry* e = find(a);
  if (e == nullptr || !e->mappable) return 0;
  const bool allowed = direction == Direction::transmit ? e->access != Access::write_only
                                                        : e->access != Access::read_only;
  return allowed ? static_cast<int>(e->value.size() * 8) : 0;
}

const std::vector<std::uint8_t>* ObjectDictionary::value(ObjectAddress a) const {
  const Entry* e = find(a);
  return e == nullptr ? nullptr : &e->value;
}

std::uint8_t* ObjectDictionary::data(ObjectAddress a) {
  Entry* e = find(a);
  return e == nullptr ? nullptr : e->value.data();
}
const std::uint8_t* ObjectDictionary::data(ObjectAddress a) const {
  const Entry* e = find(a);
  return e == nullptr ? nullptr : e->value.data();
}

}  // namespace ankle::sim
