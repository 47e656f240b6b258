// The CiA 306 reader (eds.hpp): the file as INI sections first, then each object section
// checked against the lists that name it, its keys, its type and access, and its DefaultValue
// against the type and the limits. Anything it does not understand is refused by name: a
// dictionary half read would answer on the bus as a device that does not exist.
#include <algorithm>
#include <cctype>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "ankle/canopen/eds.hpp"
#include "eds_detail.hpp"

namespace ankle::canopen {

namespace {

struct Key {
  std::string name, value;
  int line = 0;
};
struct Section {
  std::string name;
  int line = 0;
  std::vector<Key> keys;
};

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front())))
    s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back())))
    s.remove_suffix(1);
  return s;
}

/// The INI layer: sections with their keys, duplicates refused (CiA 306 keys are not case
/// sensitive, so neither are duplicates).
std::vector<Section> read_sections(std::string_view text, const std::string& file) {
  std::vector<Section> sections;
  std::set<std::string> seen_sections;
  std::set<std::string> seen_keys;
  int line_number = 0;
  while (!text.empty()) {
    const auto end = text.find('\n');
    std::string_view line = trim(text.substr(0, end));
    text = end == std::string_view::npos ? std::string_view{} : text.substr(end + 1);
    ++line_number;
    if (line.empty() || line.front() == ';') continue;
    if (line.front() == '[') {
      if (line.back() != ']') throw EdsError(file, line_number, std::string(line), "no closing ]");
      const std::string name(trim(line.substr(1, line.size() - 2)));
      if (name.empty()) throw EdsError(file, line_number, "[]", "empty section name");
      if (!seen_sections.insert(lower(name)).second)
        throw EdsError(file, line_number, "[" + name + "]", "section given twice");
      sections.push_back({name, line_number, {}});
      seen_keys.clear();
      continue;
    }
    const auto eq = line.find('=');
    if (eq == std::string_view::npos)
      throw EdsError(file, line_number, std::string(line), "neither [section], key=value nor ;");
    const std::string key(trim(line.substr(0, eq)));
    if (sections.empty()) throw EdsError(file, line_number, key, "key before any section");
    const std::string where = "[" + sections.back().name + "] " + key;
    if (key.empty()) throw EdsError(file, line_number, where, "empty key");
    if (!seen_keys.insert(lower(key)).second)
      throw EdsError(file, line_number, where, "key given twice");
    sections.back().keys.push_back({key, std::string(trim(line.substr(eq + 1))), line_number});
  }
  return sections;
}

const Key* key_of(const Section& s, std::string_view name) {
  const std::string wanted = lower(name);
  for (const Key& k : s.keys)
    if (lower(k.name) == wanted) return &k;
  return nullptr;
}

using detail::integer;

struct Lists {
  std::map<std::uint16_t, int> listed;  ///< index → the list line naming it
};

/// [MandatoryObjects], [OptionalObjects], [ManufacturerObjects]: SupportedObjects=N, 1..N.
Lists read_lists(const std::vector<Section>& sections, const std::string& file) {
  Lists lists;
  bool mandatory = false;
  int mandatory_line = 0;
  for (const Section& s : sections) {
    const std::string name = lower(s.name);
    if (name != "mandatoryobjects" && name != "optionalobjects" && name != "manufacturerobjects")
      continue;
    if (name == "mandatoryobjects") {
      mandatory = true;
      mandatory_line = s.line;
    }
    const Key* count_key = key_of(s, "SupportedObjects");
    if (count_key == nullptr)
      throw EdsError(file, s.line, "[" + s.name + "] SupportedObjects", "missing");
    const auto count = integer(count_key->value);
    if (!count || *count < 0 || *count > 0xFFFF)
      throw EdsError(file, count_key->line, "[" + s.name + "] SupportedObjects",
                     "not a count: " + count_key->value);
    if (s.keys.size() != static_cast<std::size_t>(*count) + 1)
      throw EdsError(file, count_key->line, "[" + s.name + "] SupportedObjects",
                     "says " + std::to_string(*count) + ", the section lists " +
                         std::to_string(s.keys.size() - 1));
    for (const Key& k : s.keys) {
      if (&k == count_key) continue;
      const std::string where = "[" + s.name + "] " + k.name;
      const auto n = integer(k.name);
      if (!n || *n < 1 || *n > *count)
        throw EdsError(file, k.line, where, "not 1..SupportedObjects");
      const auto index = integer(k.value);
      if (!index || *index < 0x1000 || *index > 0xFFFF)
        throw EdsError(file, k.line, where, "not an object index: " + k.value);
      if (!lists.listed.emplace(static_cast<std::uint16_t>(*index), k.line).second)
        throw EdsError(file, k.line, where, "index listed twice: " + k.value);
    }
  }
  if (!mandatory) throw EdsError(file, 0, "[MandatoryObjects]", "missing");
  for (const std::uint16_t index : {0x1000, 0x1001, 0x1018})
    if (!lists.listed.contains(index))
      throw EdsError(file, mandatory_line, "[MandatoryObjects]",
                     "does not list 0x" + std::string(index == 0x1000   ? "1000"
                                                      : index == 0x1001 ? "1001"
                                                                        : "1018"));
  return lists;
}

bool known_type(std::int64_t t) {
  switch (t) {
    case 0x01:
    case 0x02:
    case 0x03:
    case 0x04:
    case 0x05:
    case 0x06:
    case 0x07:
    case 0x08:
    case 0x09:
    case 0x0A:
    case 0x0B:
    case 0x0F:
    case 0x11:
    case 0x15:
    case 0x1B:
      return true;
    default:
      return false;
  }
}

std::optional<EdsAccess> access_of(const std::string& text) {
  const std::string a = lower(text);
  if (a == "ro") return EdsAccess::ro;
  if (a == "wo") return EdsAccess::wo;
  if (a == "rw") return EdsAccess::rw;
  if (a == "const") return EdsAccess::constant;
  if (a == "rwr") return EdsAccess::rwr;
  if (a == "rww") return EdsAccess::rww;
  return std::nullopt;
}

/// The keys an object section may have; CompactSubObj is CiA 306 but not read here, so it is
/// refused rather than silently ignored.
bool known_object_key(const std::string& key) {
  static const std::set<std::string> kKnown = {
      "parametername", "objecttype",     "datatype",   "accesstype",  "defaultvalue",
      "pdomapping",    "lowlimit",       "highlimit",  "subnumber",   "objflags",
      "denotation",    "parametervalue", "uploadfile", "downloadfile"};
  return kKnown.contains(lower(key));
}

/// One VAR section (an object or a sub-index) as an entry, every key checked.
EdsEntry read_entry(const Section& s, ObjectAddress address, const std::string& file) {
  auto where = [&](std::string_view key) { return "[" + s.name + "] " + std::string(key); };
  for (const Key& k : s.keys)
    if (!known_object_key(k.name)) throw EdsError(file, k.line, where(k.name), "unknown key");
  auto required = [&](std::string_view key) -> const Key& {
    const Key* k = key_of(s, key);
    if (k == nullptr) throw EdsError(file, s.line, where(key), "missing");
    return *k;
  };
  EdsEntry e;
  e.address = address;
  e.line = s.line;
  e.name = required("ParameterName").value;
  const Key& type = required("DataType");
  const auto t = integer(type.value);
  if (!t || !known_type(*t))
    throw EdsError(file, type.line, where("DataType"), "not a CiA 301 data type: " + type.value);
  e.data_type = static_cast<EdsDataType>(*t);
  const Key& access = required("AccessType");
  const auto a = access_of(access.value);
  if (!a)
    throw EdsError(file, access.line, where("AccessType"),
                   "not ro, wo, rw, rwr, rww or const: " + access.value);
  e.access = *a;
  if (const Key* mapping = key_of(s, "PDOMapping")) {
    if (mapping->value != "0" && mapping->value != "1")
      throw EdsError(file, mapping->line, where("PDOMapping"), "not 0 or 1: " + mapping->value);
    e.pdo_mapping = mapping->value == "1";
  }
  for (const auto& [name, limit] :
       {std::pair{"LowLimit", &e.low_limit}, std::pair{"HighLimit", &e.high_limit}}) {
    const Key* k = key_of(s, name);
    if (k == nullptr || k->value.empty()) continue;
    *limit = integer(k->value);
    if (!*limit) throw EdsError(file, k->line, where(name), "not an integer: " + k->value);
  }
  if (e.low_limit && e.high_limit && *e.low_limit > *e.high_limit)
    throw EdsError(file, s.line, where("LowLimit"), "above HighLimit");
  // Node 1 stands for any: a $NODEID value must be one of the type's on the first node.
  for (const char* name : {"DefaultValue", "ParameterValue"}) {
    const Key* value = key_of(s, name);
    if (value == nullptr) continue;
    std::string why;
    if (!detail::parse_value(e, value->value, 1, why))
      throw EdsError(file, value->line, where(name), why);
    if (name[0] == 'D')
      e.default_value = value->value;
    else
      e.parameter_value = value->value;
  }
  return e;
}

/// "1018" → 0x1018; "1018sub2" → (0x1018, 2); nullopt for a section that is no object.
std::optional<ObjectAddress> object_section(const std::string& name, bool& is_sub) {
  const std::string n = lower(name);
  const auto sub = n.find("sub");
  const std::string index_text = n.substr(0, sub);
  if (index_text.size() != 4 || !std::all_of(index_text.begin(), index_text.end(),
                                             [](unsigned char c) { return std::isxdigit(c); }))
    return std::nullopt;
  ObjectAddress a{static_cast<std::uint16_t>(std::stoul(index_text, nullptr, 16)), 0};
  is_sub = sub != std::string::npos;
  if (is_sub) {
    const auto s = integer("0x" + n.substr(sub + 3));
    if (!s || *s > 0xFF) return std::nullopt;
    a.subindex = static_cast<std::uint8_t>(*s);
  }
  return a;
}

}  // namespace

EdsError::EdsError(const std::string& file, int line, const std::string& where,
                   const std::string& why)
    : std::runtime_error(file + ":" + std::to_string(line) + ": " + where + ": " + why) {}

Eds parse_eds(std::string_view text, const std::string& file) {
  const std::vector<Section> sections = read_sections(text, file);
  const Lists lists = read_lists(sections, file);
  Eds eds;
  eds.file = file;
  std::map<std::uint16_t, const Section*> parents;
  std::map<std::uint16_t, std::vector<std::pair<std::uint8_t, const Section*>>> subs;
  for (const Section& s : sections) {
    bool is_sub = false;
    const auto a = object_section(s.name, is_sub);
    if (!a) {
      eds.sections.push_back({s.name, {}});
      for (const Key& k : s.keys)
        eds.sections.back().keys.emplace_back(k.name, k.value);
      if (lower(s.name) == "devicecomissioning")
        if (const Key* id = key_of(s, "NodeID")) {
          const auto n = integer(id->value);
          if (!n || *n < 1 || *n > 127)
            throw EdsError(file, id->line, "[" + s.name + "] NodeID", "not 1..127: " + id->value);
          eds.node_id = static_cast<std::uint8_t>(*n);
        }
      continue;
    }
    if (!lists.listed.contains(a->index))
      throw EdsError(file, s.line, "[" + s.name + "]", "object not in any object list");
    if (is_sub)
      subs[a->index].emplace_back(a->subindex, &s);
    else
      parents[a->index] = &s;
  }
  for (const auto& [index, list_line] : lists.listed) {
    const auto parent = parents.find(index);
    char name[8];
    std::snprintf(name, sizeof name, "%04X", index);
    if (parent == parents.end())
      throw EdsError(file, list_line, std::string("[") + name + "]", "listed but no section");
    const Section& s = *parent->second;
    EdsObject object;
    object.index = index;
    const Key* parameter_name = key_of(s, "ParameterName");
    if (parameter_name == nullptr)
      throw EdsError(file, s.line, "[" + s.name + "] ParameterName", "missing");
    object.name = parameter_name->value;
    if (const Key* type = key_of(s, "ObjectType")) {
      const auto t = integer(type->value);
      if (!t || (*t != 0x7 && *t != 0x8 && *t != 0x9))
        throw EdsError(file, type->line, "[" + s.name + "] ObjectType",
                       "not 0x7 (VAR), 0x8 (ARRAY) or 0x9 (RECORD): " + type->value);
      object.object_type = static_cast<std::uint8_t>(*t);
    }
    auto& own = subs[index];
    if (object.object_type == 0x7) {
      if (!own.empty())
        throw EdsError(file, own.front().second->line, "[" + own.front().second->name + "]",
                       "sub-index of a VAR");
      object.entries.push_back(read_entry(s, {index, 0}, file));
    } else {
      if (key_of(s, "CompactSubObj") != nullptr)
        throw EdsError(file, s.line, "[" + s.name + "] CompactSubObj", "not supported");
      const Key* count = key_of(s, "SubNumber");
      if (count == nullptr) throw EdsError(file, s.line, "[" + s.name + "] SubNumber", "missing");
      const auto n = integer(count->value);
      if (!n || *n != static_cast<std::int64_t>(own.size()))
        throw EdsError(file, count->line, "[" + s.name + "] SubNumber",
                       "says " + count->value + ", the file has " + std::to_string(own.size()) +
                           " sub-index sections");
      std::sort(own.begin(), own.end(),
                [](const auto& x, const auto& y) { return x.first < y.first; });
      if (own.empty() || own.front().first != 0)
        throw EdsError(file, s.line, "[" + s.name + "]", "no sub-index 0");
      for (const auto& [sub, section] : own)
        object.entries.push_back(read_entry(*section, {index, sub}, file));
      if (object.entries.front().data_type != EdsDataType::unsigned8)
        throw EdsError(file, own.front().second->line, "[" + own.front().second->name + "]",
                       "sub-index 0 is not UNSIGNED8");
    }
    eds.objects.push_back(std::move(object));
  }
  for (const auto& [index, own] : subs)
    if (!own.empty() && !parents.contains(index))
      throw EdsError(file, own.front().second->line, "[" + own.front().second->name + "]",
                     "sub-index without its object's section");
  return eds;
}

Eds load_eds(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw EdsError(path.string(), 0, "file", "cannot be read");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_eds(text.str(), path.string());
}

const EdsEntry* Eds::find(ObjectAddress a) const noexcept {
  const auto object =
      std::lower_bound(objects.begin(), objects.end(), a.index,
                       [](const EdsObject& o, std::uint16_t index) { return o.index < index; });
  if (object == objects.end() || object->index != a.index) return nullptr;
  for (const EdsEntry& e : object->entries)
    if (e.address.subindex == a.subindex) return &e;
  return nullptr;
}

std::vector<const EdsEntry*> Eds::entries() const {
  std::vector<const EdsEntry*> out;
  for (const EdsObject& o : objects)
    for (const EdsEntry& e : o.entries)
      out.push_back(&e);
  return out;
}

std::string Eds::info(std::string_view section, std::string_view key) const {
  for (const EdsSection& s : sections) {
    if (lower(s.name) != lower(section)) continue;
    for (const auto& [k, v] : s.keys)
      if (lower(k) == lower(key)) return v;
  }
  return {};
}

}  // namespace ankle::canopen
