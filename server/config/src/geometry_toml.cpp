#include "ankle/config/geometry_toml.hpp"

#include <toml++/toml.h>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "ankle/core/units.hpp"

namespace ankle::config {
namespace {

using core::Vec3;

class Reader {
 public:
  Reader(const toml::table& root, std::string_view source) : root_(root), source_(source) {}

  [[noreturn]] void fail(const toml::node* node, const std::string& key,
                         const std::string& why) const {
    std::ostringstream out;
    out << source_;
    if (node != nullptr && node->source().begin) {
      out << ':' << node->source().begin.line << ':' << node->source().begin.column;
    }
    out << ": " << key << ": " << why;
    throw ConfigError(out.str());
  }

  const toml::table* table(const std::string& key) const {
    const toml::node* node = root_.at_path(key).node();
    if (node == nullptr) return nullptr;
    if (!node->is_table()) fail(node, key, "expected a table");
    return node->as_table();
  }

  // Refuses keys of `key`'s table that are not in `allowed`.
  void only(const std::string& key, const std::set<std::string>& allowed) const {
    const toml::table* t = key.empty() ? &root_ : table(key);
    if (t == nullptr) return;
    for (const auto& [name, node] : *t) {
      const std::string full =
          key.empty() ? std::string(name.str()) : key + "." + std::string(name.str());
      if (allowed.count(std::string(name.str())) == 0) fail(&node, full, "unknown key");
    }
  }

  bool number(const std::string& key, double& out) const {
    const toml::node* node = root_.at_path(key).node();
    if (node == nullptr) return false;
    const auto value = node->value<double>();  // accepts integers too
    if (!value || !(node->is_integer() || node->is_floating_point()))
      fail(node, key, "expected a number");
    if (!std::isfinite(*value)) fail(node, key, "must be finite");
    out = *value;
    return true;
  }

  bool point(const std::string& key, Vec3& out) const {
    const toml::node* node = root_.at_path(key).node();
    if (node == nullptr) return false;
    const toml::array* a = node->as_array();
    if (a == nullptr || a->size() != 3) fail(node, key, "expected an array of 3 numbers [x, y, z]");
    for (std::size_t i = 0; i < 3; ++i) {
      const toml::node& e = *a->get(i);
      const auto v = e.value<double>();
      if (!v || !(e.is_integer() || e.is_floating_point()) || !std::isfinite(*v))
        fail(&e, key + "[" + std::to_string(i) + "]", "expected a finite number");
      out[static_cast<Eigen::Index>(i)] = *v;
    }
    return true;
  }

  bool points(const std::string& key, std::array<Vec3, core::kLegCount>& out) const {
    const toml::node* node = root_.at_path(key).node();
    if (node == nullptr) return false;
    const toml::array* a = node->as_array();
    if (a == nullptr || a->size() != core::kLegCount)
      fail(node, key, "expected an array of 3 points [[x, y, z], ...]");
    for (std::size_t i = 0; i < core::kLegCount; ++i) {
      if (!point(key + "[" + std::to_string(i) + "]", out[i]))
        fail(node, key, "expected an array of 3 points");
    }
    return true;
  }

  const toml::node* node(const std::string& key) const { return root_.at_path(key).node(); }

 private:
  const toml::table& root_;
  std::string source_;
};

core::Geometry read(const toml::table& root, std::string_view source) {
  const Reader r(root, source);
  r.only("", {"geometry", "limits"});
  r.only("geometry",
         {"base_radius_mm", "platform_radius_mm", "platform_twist_deg", "s_joint_height_mm",
          "base_joints_mm", "platform_joints_mm", "s_joint_center_mm", "ankle_center_mm"});
  r.only("limits", {"stroke_min_mm", "stroke_max_mm", "rom_deg"});
  r.only("limits.rom_deg",
         {"plantarflexion", "dorsiflexion", "inversion", "eversion", "adduction", "abduction"});

  double base_radius_mm = 200.0, platform_radius_mm = 160.0, twist_deg = -60.0, height_mm = 353.0;
  r.number("geometry.base_radius_mm", base_radius_mm);
  r.number("geometry.platform_radius_mm", platform_radius_mm);
  r.number("geometry.platform_twist_deg", twist_deg);
  r.number("geometry.s_joint_height_mm", height_mm);
  core::Geometry g =
      core::Geometry::from_radii(core::mm_to_m(base_radius_mm), core::mm_to_m(platform_radius_mm),
                                 core::deg_to_rad(twist_deg), core::mm_to_m(height_mm));

  auto scale_points = [](std::array<Vec3, core::kLegCount>& pts) {
    for (auto& p : pts)
      p *= 1e-3;
  };
  if (r.points("geometry.base_joints_mm", g.base_joints_m)) scale_points(g.base_joints_m);
  if (r.points("geometry.platform_joints_mm", g.platform_joints_m))
    scale_points(g.platform_joints_m);
  if (r.point("geometry.s_joint_center_mm", g.s_joint_center_m)) g.s_joint_center_m *= 1e-3;
  if (r.node("geometry.s_joint_center_mm") != nullptr &&
      r.node("geometry.s_joint_height_mm") != nullptr)
    r.fail(r.node("geometry.s_joint_center_mm"), "geometry.s_joint_center_mm",
           "give either s_joint_center_mm or s_joint_height_mm, not both");
  if (r.point("geometry.ankle_center_mm", g.ankle_center_platform_m))
    g.ankle_center_platform_m *= 1e-3;

  double stroke_min_mm = -100.0, stroke_max_mm = 100.0;
  r.number("limits.stroke_min_mm", stroke_min_mm);
  r.number("limits.stroke_max_mm", stroke_max_mm);
  g.stroke = {core::mm_to_m(stroke_min_mm), core::mm_to_m(stroke_max_mm)};

  struct RomKey {
    const char* name;
    double core::RomLimits::*field;
  };
  const RomKey rom_keys[] = {{"plantarflexion", &core::RomLimits::plantarflexion_rad},
                             {"dorsiflexion", &core::RomLimits::dorsiflexion_rad},
                             {"inversion", &core::RomLimits::inversion_rad},
                             {"eversion", &core::RomLimits::eversion_rad},
                             {"adduction", &core::RomLimits::adduction_rad},
                             {"abduction", &core::RomLimits::abduction_rad}};
  for (const auto& k : rom_keys) {
    double deg = core::rad_to_deg(g.rom.*k.field);
    if (r.number(std::string("limits.rom_deg.") + k.name, deg))
      g.rom.*k.field = core::deg_to_rad(deg);
  }

  try {
    core::validate(g);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(std::string(source) + ": " + e.what());
  }
  return g;
}

}  // namespace

core::Geometry parse_geometry(std::string_view toml_text, std::string_view source) {
  toml::table root;
  try {
    root = toml::parse(toml_text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream out;
    out << source << ':' << e.source().begin.line << ':' << e.source().begin.column << ": "
        << e.description();
    throw ConfigError(out.str());
  }
  return read(root, source);
}

core::Geometry load_geometry_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path.string() + ": cannot open file");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_geometry(text.str(), path.string());
}

std::string default_geometry_toml() {
  return R"(# Mechanism geometry (SPEC §2). Millimetres and degrees.
[geometry]
base_radius_mm = 200.0        # R: base joints A_i = R[cos a_i, sin a_i, 0], a_i = (i-1)*120 deg
platform_radius_mm = 160.0    # r: platform joints B_i = r[cos(a_i+phi), sin(a_i+phi), 0]
platform_twist_deg = -60.0    # phi
s_joint_height_mm = 353.0     # H: S-joint centre P = (0, 0, H)
ankle_center_mm = [0.0, -45.0, 75.0]   # virtual ankle centre in the platform frame
# base_joints_mm / platform_joints_mm = [[x, y, z], [x, y, z], [x, y, z]] override the circles.

[limits]
stroke_min_mm = -100.0        # actuator displacement from home
stroke_max_mm = 100.0

[limits.rom_deg]              # device ROM; a patient's limits can only narrow these
plantarflexion = 28.0
dorsiflexion = 28.0
inversion = 20.0
eversion = 15.0
adduction = 30.0
abduction = 35.0
)";
}

}  // namespace ankle::config
