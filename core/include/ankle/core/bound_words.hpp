// A refused setting's bound in words (active_program.cpp, admittance.cpp): the bound shown to a
// few significant digits, rounded the way that keeps the shown value allowed (a lower bound up,
// an upper bound down). Rounded to the nearest, "must be at least 0.222 kg·m²" refused 0.222
// (the bound is 0.2222…): a therapist typing the number the refusal gave was refused again.
#pragma once

#include <cmath>
#include <sstream>
#include <string>
#include <string_view>

namespace ankle::core {

/// `bound` to `digits` significant digits, rounded up for a lower bound, down for an upper one.
[[nodiscard]] inline double shown_bound(double bound, bool lower, int digits = 4) {
  if (bound == 0.0 || !std::isfinite(bound)) return bound;
  const double scale = std::pow(10.0, digits - 1 - std::floor(std::log10(std::abs(bound))));
  // The tolerance keeps an exact bound (19.5, 5) from rounding past itself on x·scale's last bit.
  const double scaled = bound * scale;
  return (lower ? std::ceil(scaled - 1e-6) : std::floor(scaled + 1e-6)) / scale;
}

/// "must lie between lo and hi<unit>", each shown in `scale` (180/π for degrees) so that both
/// shown ends are allowed.
[[nodiscard]] inline std::string between_words(double lo, double hi, std::string_view unit,
                                               double scale = 1.0) {
  std::ostringstream s;
  s.precision(4);
  s << "must lie between " << shown_bound(lo * scale, true) << " and "
    << shown_bound(hi * scale, false) << unit;
  return s.str();
}

}  // namespace ankle::core
