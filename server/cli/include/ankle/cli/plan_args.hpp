// The plan options shared by `ankle-plan trajectory/metrics/fit` and `ankled run`: a preset,
// explicit values, or a preset with some values overridden (`--preset paper --profile
// trapezoid`).
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "ankle/core/plan.hpp"

namespace ankle::cli {

struct PlanArgs {
  std::string preset, profile, motion;
  std::string amplitude_deg, amplitude_neg_deg, omega_max_deg_s, ramp_s, hold_s;
  std::string warmup_start_fraction, cycles, warmup_cycles;

  void add_to(CLI::App& app);
  /// The plan spec; throws UsageError naming the missing or bad option.
  [[nodiscard]] core::PlanSpec spec() const;
};

}  // namespace ankle::cli
