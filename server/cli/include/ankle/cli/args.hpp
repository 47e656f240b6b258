// Strict parsing of numeric command-line values: a bad value is an error naming the
// option, never a silent zero, NaN or infinity.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

#include "ankle/core/geometry.hpp"

namespace ankle::cli {

/// Bad command-line input; main prints what() on one line and exits 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A finite number, the whole of `text`.
double parse_number(std::string_view text, std::string_view option);

/// A whole number, the whole of `text`.
int parse_integer(std::string_view text, std::string_view option);

/// Exactly three finite numbers separated by commas: "A,B,G".
core::Vec3 parse_triple(std::string_view text, std::string_view option);

}  // namespace ankle::cli
