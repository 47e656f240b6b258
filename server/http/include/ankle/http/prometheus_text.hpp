// The Prometheus text exposition format (GET /metrics), written in one place: a metric family
// is its HELP and TYPE lines followed by one sample per label set.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>

namespace ankle::daemon::prometheus {

/// One sample's value: counters are whole numbers, gauges may not be.
inline std::string number(double v) {
  const auto whole = static_cast<std::int64_t>(v);
  if (static_cast<double>(whole) == v) return std::to_string(whole);
  return std::to_string(v);
}

/// A family with labelled samples: {{"class=\"2xx\"", 12}, ...}.
inline void family(std::string& out, std::string_view name, std::string_view type,
                   std::string_view help,
                   std::initializer_list<std::pair<std::string_view, double>> samples) {
  out.append("# HELP ").append(name).append(" ").append(help).append("\n");
  out.append("# TYPE ").append(name).append(" ").append(type).append("\n");
  for (const auto& [labels, value] : samples) {
    out.append(name);
    if (!labels.empty()) out.append("{").append(labels).append("}");
    out.append(" ").append(number(value)).append("\n");
  }
}

inline void gauge(std::string& out, std::string_view name, std::string_view help, double v) {
  family(out, name, "gauge", help, {{"", v}});
}
inline void counter(std::string& out, std::string_view name, std::string_view help, double v) {
  family(out, name, "counter", help, {{"", v}});
}

}  // namespace ankle::daemon::prometheus
