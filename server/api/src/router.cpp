// The REST dispatcher's pattern table (router.hpp).
#include "router.hpp"

#include <algorithm>
#include <stdexcept>
#include <utility>

namespace ankle::daemon::routes {
namespace {

bool matches(const std::vector<std::string>& pattern, const std::vector<std::string>& segments) {
  if (pattern.size() != segments.size()) return false;
  for (std::size_t i = 0; i < pattern.size(); ++i)
    if (pattern[i] != "*" && pattern[i] != segments[i]) return false;
  return true;
}

/// Whether `a` is more specific than `b` (same length, both matching one path).
bool more_specific(const std::vector<std::string>& a, const std::vector<std::string>& b) {
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) {
    const bool wild_a = a[i] == "*", wild_b = b[i] == "*";
    if (wild_a != wild_b) return wild_b;
  }
  return false;
}

}  // namespace

void Router::add(std::string_view method, std::initializer_list<std::string_view> pattern,
                 Lane lane, Handler handler, Access access) {
  const std::vector<std::string> segments(pattern.begin(), pattern.end());
  auto it = std::find_if(patterns_.begin(), patterns_.end(),
                         [&](const Pattern& p) { return p.segments == segments; });
  if (it == patterns_.end()) {
    patterns_.push_back({segments, access, {}, {}});
    it = std::prev(patterns_.end());
  }
  std::string where = std::string(method) + " ";
  for (const std::string& s : segments)
    where += "/" + s;
  if (it->access != access)
    throw std::logic_error("route " + where + ": open and token routes on one pattern");
  if (std::any_of(it->routes.begin(), it->routes.end(),
                  [&](const Route& r) { return r.method == method; }))
    throw std::logic_error("route " + where + " registered twice");
  it->routes.push_back({std::string(method), lane, std::move(handler)});
  std::vector<std::string> methods;
  for (const Route& r : it->routes)
    if (r.method != kAnyMethod) methods.push_back(r.method);
  std::sort(methods.begin(), methods.end());
  it->allowed.clear();
  for (std::size_t i = 0; i < methods.size(); ++i)
    it->allowed += (i == 0 ? "" : i + 1 == methods.size() ? " or " : ", ") + methods[i];
}

Router::Match Router::find(std::string_view method,
                           const std::vector<std::string>& segments) const {
  Match m;
  for (const Pattern& p : patterns_)
    if (matches(p.segments, segments) &&
        (m.pattern == nullptr || more_specific(p.segments, m.pattern->segments)))
      m.pattern = &p;
  if (m.pattern == nullptr) return m;
  for (const Route& r : m.pattern->routes)
    if (r.method == method) m.route = &r;
  if (m.route == nullptr)
    for (const Route& r : m.pattern->routes)
      if (r.method == kAnyMethod) m.route = &r;
  return m;
}

std::vector<std::string> split_path(std::string_view path) {
  std::vector<std::string> parts;
  std::string cur;
  for (const char c : path) {
    if (c == '/') {
      if (!cur.empty()) parts.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  if (!cur.empty()) parts.push_back(cur);
  return parts;
}

std::optional<std::vector<std::string>> v1_segments(std::string_view path) {
  std::vector<std::string> parts = split_path(path);
  if (parts.size() < 2 || parts[0] != "api" || parts[1] != "v1") return std::nullopt;
  parts.erase(parts.begin(), parts.begin() + 2);
  return parts;
}

bool is_api_path(std::string_view path) noexcept {
  return path.rfind("/api/", 0) == 0 || path == "/api";
}

}  // namespace ankle::daemon::routes
