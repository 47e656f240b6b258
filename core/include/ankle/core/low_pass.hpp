// A second-order Butterworth low-pass filter, discretised by the bilinear transform with the
// cut-off pre-warped, so that its −3 dB point lies exactly at the cut-off at the loop's rate. It
// smooths the load cells' torque for the active modes (docs/training-modes.md): 15 Hz at 500 Hz
// delays a step by about 10 ms (its 50 % point) and overshoots by 4.3 %, as the analogue
// Butterworth does. Built once (throws on a cut-off it cannot have); step() is noexcept and
// allocation-free.
#pragma once

namespace ankle::core {

/// The lowest and highest cut-off a low-pass may have, as a share of the sampling rate: below
/// 1 % its coefficients lose precision, above 40 % the pre-warping (tan) runs away near Nyquist.
inline constexpr double kMinCutoffShare = 0.001;
inline constexpr double kMaxCutoffShare = 0.4;

class LowPass2 {
 public:
  /// A pass-through (no filtering).
  LowPass2() = default;
  /// Throws std::invalid_argument naming `cutoff_hz` when it is not within
  /// [kMinCutoffShare, kMaxCutoffShare] of `sample_hz`.
  LowPass2(double cutoff_hz, double sample_hz);

  /// Starts at rest at `value`: the output is `value` until the input moves.
  void reset(double value) noexcept;
  /// One sample in, one filtered sample out (direct form II transposed).
  [[nodiscard]] double step(double x) noexcept {
    const double y = b0_ * x + z1_;
    z1_ = b1_ * x - a1_ * y + z2_;
    z2_ = b2_ * x - a2_ * y;
    return y;
  }
  [[nodiscard]] double cutoff_hz() const noexcept { return cutoff_hz_; }

 private:
  double b0_ = 1.0, b1_ = 0.0, b2_ = 0.0, a1_ = 0.0, a2_ = 0.0;
  double z1_ = 0.0, z2_ = 0.0;
  double cutoff_hz_ = 0.0;
};

}  // namespace ankle::core
