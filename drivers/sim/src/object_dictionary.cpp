#include "ankle/sim/object_dictionary.hpp"

#include <algorithm>

namespace ankle::sim {

using canopen::SdoAbort;

void ObjectDictionary::add(ObjectAddress a, Access access, std::vector<std::uint8_t> initial,
                           bool variable, bool mappable) {
  entries_[key(a)] = Entry{access, std::move(initial), variable, mappable};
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

std::uint8_t* ObjectDictionary::data(ObjectAddress a) {
  Entry* e = find(a);
  return e == nullptr ? nullptr : e->value.data();
}
const std::uint8_t* ObjectDictionary::data(ObjectAddress a) const {
  const Entry* e = find(a);
  return e == nullptr ? nullptr : e->value.data();
}

}  // namespace ankle::sim
