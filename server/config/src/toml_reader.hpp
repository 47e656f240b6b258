// The configuration file's reader (private to server/config): typed look-ups by dotted key
// ("bus.node[1].units.inverted"), each error naming SOURCE:LINE:COL and the key, and the refusal
// of unknown keys, for every table the file has.
#pragma once

#include <toml++/toml.h>

#include <array>
#include <cmath>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "ankle/config/geometry_toml.hpp"
#include "ankle/core/geometry.hpp"

namespace ankle::config {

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

  bool string(const std::string& key, std::string& out) const {
    const toml::node* node = root_.at_path(key).node();
    if (node == nullptr) return false;
    if (!node->is_string()) fail(node, key, "expected a string");
    out = *node->value<std::string>();
    return true;
  }

  bool boolean(const std::string& key, bool& out) const {
    const toml::node* node = root_.at_path(key).node();
    if (node == nullptr) return false;
    if (!node->is_boolean()) fail(node, key, "expected true or false");
    out = *node->value<bool>();
    return true;
  }

  bool strings(const std::string& key, std::vector<std::string>& out) const {
    const toml::node* node = root_.at_path(key).node();
    if (node == nullptr) return false;
    const toml::array* a = node->as_array();
    if (a == nullptr) fail(node, key, "expected an array of strings");
    out.clear();
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::node& e = *a->get(i);
      if (!e.is_string()) fail(&e, key + "[" + std::to_string(i) + "]", "expected a string");
      out.push_back(*e.value<std::string>());
    }
    return true;
  }

  /// A number within [lo, hi].
  bool bounded(const std::string& key, double& out, double lo, double hi) const {
    if (!number(key, out)) return false;
    if (out < lo || out > hi) {
      std::ostringstream m;
      m << "must lie in " << lo << ".." << hi;
      fail(node(key), key, m.str());
    }
    return true;
  }

  const toml::node* node(const std::string& key) const { return root_.at_path(key).node(); }

 private:
  const toml::table& root_;
  std::string source_;
};

}  // namespace ankle::config
