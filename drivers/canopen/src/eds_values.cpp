// EDS values (eds.hpp): what a DefaultValue or ParameterValue stands for in its entry's type,
// $NODEID included, back to text, and the DCF writer.
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <sstream>

#include "ankle/canopen/eds.hpp"
#include "eds_detail.hpp"

namespace ankle::canopen {

namespace {

bool is_signed(EdsDataType t) {
  return t == EdsDataType::integer8 || t == EdsDataType::integer16 || t == EdsDataType::integer32 ||
         t == EdsDataType::integer64;
}
bool is_integer(EdsDataType t) {
  return is_signed(t) || t == EdsDataType::boolean || t == EdsDataType::unsigned8 ||
         t == EdsDataType::unsigned16 || t == EdsDataType::unsigned32 ||
         t == EdsDataType::unsigned64;
}

/// "$NODEID+0x180", "0x180+$NODEID", "$NODEID", "-3", ...
bool integer_expression(std::string_view text, std::uint8_t node_id, std::int64_t& out) {
  out = 0;
  std::string rest(text);
  for (;;) {
    const auto plus = rest.find('+', 1);
    std::string part = rest.substr(0, plus);
    std::string key = part;
    key.erase(0, key.find_first_not_of(" \t"));
    key.erase(key.find_last_not_of(" \t") + 1);
    std::int64_t value = 0;
    for (char& c : key)
      c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    if (key == "$NODEID")
      value = node_id;
    else if (const auto v = detail::integer(part))
      value = *v;
    else
      return false;
    out += value;
    if (plus == std::string::npos) return true;
    rest = rest.substr(plus + 1);
  }
}

std::pair<std::int64_t, std::int64_t> range_of(EdsDataType t) {
  switch (t) {
    case EdsDataType::boolean:
      return {0, 1};
    case EdsDataType::integer8:
      return {-128, 127};
    case EdsDataType::integer16:
      return {-32768, 32767};
    case EdsDataType::integer32:
      return {std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max()};
    case EdsDataType::unsigned8:
      return {0, 0xFF};
    case EdsDataType::unsigned16:
      return {0, 0xFFFF};
    case EdsDataType::unsigned32:
      return {0, 0xFFFFFFFFLL};
    case EdsDataType::unsigned64:
      return {0, std::numeric_limits<std::int64_t>::max()};
    default:
      return {std::numeric_limits<std::int64_t>::min(), std::numeric_limits<std::int64_t>::max()};
  }
}

std::string type_name(EdsDataType t) {
  char buffer[16];
  std::snprintf(buffer, sizeof buffer, "0x%04X", static_cast<unsigned>(t));
  return buffer;
}

}  // namespace

std::size_t size_of(EdsDataType type) noexcept {
  switch (type) {
    case EdsDataType::boolean:
    case EdsDataType::integer8:
    case EdsDataType::unsigned8:
      return 1;
    case EdsDataType::integer16:
    case EdsDataType::unsigned16:
      return 2;
    case EdsDataType::integer32:
    case EdsDataType::unsigned32:
    case EdsDataType::real32:
      return 4;
    case EdsDataType::real64:
    case EdsDataType::integer64:
    case EdsDataType::unsigned64:
      return 8;
    default:
      return 0;
  }
}

bool readable(EdsAccess access) noexcept {
  return access != EdsAccess::wo;
}
bool writable(EdsAccess access) noexcept {
  return access == EdsAccess::wo || access == EdsAccess::rw || access == EdsAccess::rwr ||
         access == EdsAccess::rww;
}

namespace detail {
std::optional<std::int64_t> integer(std::string_view text) {
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.front())))
    text.remove_prefix(1);
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back())))
    text.remove_suffix(1);
  const bool negative = !text.empty() && text.front() == '-';
  if (negative) text.remove_prefix(1);
  int base = 10;
  if (text.size() > 2 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X')) {
    base = 16;
    text.remove_prefix(2);
  } else if (text.size() > 1 && text[0] == '0') {
    base = 8;
    text.remove_prefix(1);
  }
  if (text.empty()) return std::nullopt;
  std::uint64_t value = 0;
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    const int digit = std::isdigit(u)    ? c - '0'
                      : std::isxdigit(u) ? std::tolower(u) - 'a' + 10
                                         : 99;
    if (digit >= base || value > (std::uint64_t{1} << 58)) return std::nullopt;
    value = value * static_cast<unsigned>(base) + static_cast<unsigned>(digit);
  }
  const auto v = static_cast<std::int64_t>(value);
  return negative ? -v : v;
}

std::optional<std::vector<std::uint8_t>> parse_value(const EdsEntry& entry, std::string_view text,
                                                     std::uint8_t node_id, std::string& why) {
  const EdsDataType t = entry.data_type;
  if (is_integer(t)) {
    std::int64_t v = 0;
    if (text.empty()) text = "0";  // CiA 306: an absent value is 0
    if (!integer_expression(text, node_id, v)) {
      why = "not an integer of type " + type_name(t) + ": " + std::string(text);
      return std::nullopt;
    }
    const auto [low, high] = range_of(t);
    if (v < low || v > high) {
      why = std::string(text) + " does not fit type " + type_name(t);
      return std::nullopt;
    }
    if ((entry.low_limit && v < *entry.low_limit) || (entry.high_limit && v > *entry.high_limit)) {
      why = std::string(text) + " outside LowLimit..HighLimit";
      return std::nullopt;
    }
    std::vector<std::uint8_t> bytes(size_of(t));
    const auto u = static_cast<std::uint64_t>(v);
    for (std::size_t i = 0; i < bytes.size(); ++i)
      bytes[i] = static_cast<std::uint8_t>(u >> (8 * i));
    return bytes;
  }
  if (t == EdsDataType::real32 || t == EdsDataType::real64) {
    const std::string s(text.empty() ? "0" : text);
    char* end = nullptr;
    const double d = std::strtod(s.c_str(), &end);
    if (*end != '\0') {
      why = "not a number: " + s;
      return std::nullopt;
    }
    std::vector<std::uint8_t> bytes(size_of(t));
    if (t == EdsDataType::real32) {
      const auto f = static_cast<float>(d);
      std::memcpy(bytes.data(), &f, 4);
    } else {
      std::memcpy(bytes.data(), &d, 8);
    }
    return bytes;
  }
  if (t == EdsDataType::visible_string) return std::vector<std::uint8_t>(text.begin(), text.end());
  // OCTET_STRING, UNICODE_STRING, DOMAIN: hexadecimal bytes ("01A2FF").
  if (text.size() % 2 != 0) {
    why = "not hexadecimal bytes: " + std::string(text);
    return std::nullopt;
  }
  std::vector<std::uint8_t> bytes;
  for (std::size_t i = 0; i < text.size(); i += 2) {
    const auto b = detail::integer("0x" + std::string(text.substr(i, 2)));
    if (!b) {
      why = "not hexadecimal bytes: " + std::string(text);
      return std::nullopt;
    }
    bytes.push_back(static_cast<std::uint8_t>(*b));
  }
  return bytes;
}
}  // namespace detail

std::vector<std::uint8_t> eds_value(const EdsEntry& entry, std::string_view text,
                                    std::uint8_t node_id, const std::string& file) {
  std::string why;
  auto bytes = detail::parse_value(entry, text, node_id, why);
  if (!bytes) throw EdsError(file, entry.line, to_string(entry.address), why);
  return std::move(*bytes);
}

std::vector<std::uint8_t> default_value(const Eds& eds, const EdsEntry& entry,
                                        std::uint8_t node_id) {
  return eds_value(entry, entry.default_value, node_id, eds.file);
}

std::string eds_text(const EdsEntry& entry, std::span<const std::uint8_t> value) {
  const EdsDataType t = entry.data_type;
  if (t == EdsDataType::visible_string) return {value.begin(), value.end()};
  char buffer[32];
  if (is_integer(t)) {
    std::uint64_t u = 0;
    for (std::size_t i = 0; i < value.size() && i < 8; ++i)
      u |= static_cast<std::uint64_t>(value[i]) << (8 * i);
    if (is_signed(t)) {
      const unsigned bits = static_cast<unsigned>(value.size() * 8);
      const auto v = bits < 64 && (u >> (bits - 1)) != 0
                         ? static_cast<std::int64_t>(u) - (std::int64_t{1} << bits)
                         : static_cast<std::int64_t>(u);
      std::snprintf(buffer, sizeof buffer, "%lld", static_cast<long long>(v));
    } else {
      std::snprintf(buffer, sizeof buffer, "0x%0*llX", static_cast<int>(value.size() * 2),
                    static_cast<unsigned long long>(u));
    }
    return buffer;
  }
  if (t == EdsDataType::real32 && value.size() == 4) {
    float f = 0;
    std::memcpy(&f, value.data(), 4);
    std::snprintf(buffer, sizeof buffer, "%.9g", static_cast<double>(f));
    return buffer;
  }
  if (t == EdsDataType::real64 && value.size() == 8) {
    double d = 0;
    std::memcpy(&d, value.data(), 8);
    std::snprintf(buffer, sizeof buffer, "%.17g", d);
    return buffer;
  }
  std::string out;
  for (const std::uint8_t b : value) {
    std::snprintf(buffer, sizeof buffer, "%02X", b);
    out += buffer;
  }
  return out;
}

std::string write_dcf(const Eds& eds, std::uint8_t node_id, const std::string& node_name,
                      const std::vector<ConfiguredValue>& values) {
  std::ostringstream out;
  out << "; DCF of node " << static_cast<int>(node_id) << " (" << node_name << "), made from "
      << eds.file << ": ParameterValue is what the master configured at boot\n\n";
  for (const EdsSection& s : eds.sections) {
    if (s.name == "DeviceComissioning") continue;  // written below for this node
    out << '[' << s.name << "]\n";
    for (const auto& [key, value] : s.keys)
      out << key << '=' << value << '\n';
    out << '\n';
  }
  char id[8];
  std::snprintf(id, sizeof id, "0x%02X", node_id);
  out << "[DeviceComissioning]\nNodeID=" << id << "\nNodeName=" << node_name << "\n\n";
  std::vector<const ConfiguredValue*> pending;
  for (const ConfiguredValue& v : values) {
    const EdsEntry* e = eds.find(v.address);
    if (e == nullptr)
      throw EdsError(eds.file, 0, to_string(v.address), "configured but not in the EDS");
    if (size_of(e->data_type) != 0 && size_of(e->data_type) != v.value.size())
      throw EdsError(eds.file, e->line, to_string(v.address),
                     "configured with " + std::to_string(v.value.size()) + " bytes, type " +
                         type_name(e->data_type) + " has " + std::to_string(size_of(e->data_type)));
    pending.push_back(&v);
  }
  auto entry_keys = [&](const EdsEntry& e) {
    out << "ParameterName=" << e.name << "\nObjectType=0x7\nDataType=" << type_name(e.data_type)
        << "\nAccessType="
        << (e.access == EdsAccess::ro         ? "ro"
            : e.access == EdsAccess::wo       ? "wo"
            : e.access == EdsAccess::rw       ? "rw"
            : e.access == EdsAccess::constant ? "const"
            : e.access == EdsAccess::rwr      ? "rwr"
                                              : "rww")
        << "\nDefaultValue=" << e.default_value << "\nPDOMapping=" << (e.pdo_mapping ? 1 : 0)
        << '\n';
    if (e.low_limit) out << "LowLimit=" << *e.low_limit << '\n';
    if (e.high_limit) out << "HighLimit=" << *e.high_limit << '\n';
    for (const ConfiguredValue* v : pending)
      if (v->address == e.address) out << "ParameterValue=" << eds_text(e, v->value) << '\n';
    out << '\n';
  };
  for (const EdsObject& o : eds.objects) {
    char index[8];
    std::snprintf(index, sizeof index, "%04X", o.index);
    if (o.object_type == 0x7) {
      out << '[' << index << "]\n";
      entry_keys(o.entries.front());
      continue;
    }
    out << '[' << index << "]\nParameterName=" << o.name << "\nObjectType=0x" << std::hex
        << static_cast<int>(o.object_type) << std::dec << "\nSubNumber=" << o.entries.size()
        << "\n\n";
    for (const EdsEntry& e : o.entries) {
      std::snprintf(index, sizeof index, "%04X", o.index);
      out << '[' << index << "sub" << std::hex << std::uppercase
          << static_cast<int>(e.address.subindex) << std::dec << std::nouppercase << "]\n";
      entry_keys(e);
    }
  }
  return out.str();
}

}  // namespace ankle::canopen
