#include "ankle/cli/args.hpp"

#include <charconv>
#include <cmath>
#include <string>

namespace ankle::cli {

double parse_number(std::string_view text, std::string_view option) {
  double value = 0.0;
  const char* first = text.data();
  const char* last = text.data() + text.size();
  if (first != last && *first == '+') ++first;  // from_chars refuses a leading '+'
  const auto [end, ec] = std::from_chars(first, last, value);
  if (text.empty() || ec != std::errc{} || end != last) {
    throw UsageError(std::string(option) + ": '" + std::string(text) + "' is not a number");
  }
  if (!std::isfinite(value)) {
    throw UsageError(std::string(option) + ": '" + std::string(text) + "' is not finite");
  }
  return value;
}

int parse_integer(std::string_view text, std::string_view option) {
  int value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc{} || end != text.data() + text.size()) {
    throw UsageError(std::string(option) + ": '" + std::string(text) + "' is not a whole number");
  }
  return value;
}

core::Vec3 parse_triple(std::string_view text, std::string_view option) {
  core::Vec3 out;
  std::size_t start = 0;
  for (int i = 0; i < 3; ++i) {
    const std::size_t comma = text.find(',', start);
    const bool last = (i == 2);
    if (last != (comma == std::string_view::npos)) {
      throw UsageError(std::string(option) + ": expected three comma-separated numbers, got '" +
                       std::string(text) + "'");
    }
    out[i] =
        parse_number(text.substr(start, last ? std::string_view::npos : comma - start), option);
    start = comma + 1;
  }
  return out;
}

}  // namespace ankle::cli
