// LowPass2's coefficients (low_pass.hpp): the analogue prototype ω²/(s² + √2·ω·s + ω²) with
// ω = 2·fs·tan(π·fc/fs) (pre-warped), mapped by s = 2·fs·(1 − z⁻¹)/(1 + z⁻¹).
#include "ankle/core/low_pass.hpp"

#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace ankle::core {

LowPass2::LowPass2(double cutoff_hz, double sample_hz) : cutoff_hz_(cutoff_hz) {
  if (!(sample_hz > 0.0) || !(cutoff_hz >= kMinCutoffShare * sample_hz) ||
      !(cutoff_hz <= kMaxCutoffShare * sample_hz)) {
    std::ostringstream s;
    s << "cutoff_hz: the low-pass cut-off must lie between " << kMinCutoffShare * sample_hz
      << " and " << kMaxCutoffShare * sample_hz << " Hz at a loop rate of " << sample_hz
      << " Hz (got " << cutoff_hz << ")";
    throw std::invalid_argument(s.str());
  }
  // K = tan(π fc / fs) is ω/(2 fs): the bilinear map of the pre-warped prototype.
  const double k = std::tan(std::numbers::pi * cutoff_hz / sample_hz);
  const double k2 = k * k;
  const double norm = 1.0 / (1.0 + std::numbers::sqrt2 * k + k2);
  b0_ = k2 * norm;
  b1_ = 2.0 * b0_;
  b2_ = b0_;
  a1_ = 2.0 * (k2 - 1.0) * norm;
  a2_ = (1.0 - std::numbers::sqrt2 * k + k2) * norm;
}

void LowPass2::reset(double value) noexcept {
  // The state of a filter whose input and output have both been `value` for ever.
  z1_ = value - b0_ * value;
  z2_ = b2_ * value - a2_ * value;
}

}  // namespace ankle::core
