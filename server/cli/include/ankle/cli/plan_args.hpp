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
  /// The plan; a spec the planner refuses is a UsageError naming the command-line option
  /// (`--warmup-start`), not the API field (`warmup_start_fraction`).
  [[nodiscard]] core::Plan plan() const;
};

/// The command-line option of a plan field as PlanError names it ("ramp_s" → "--ramp-s").
[[nodiscard]] std::string option_of_plan_field(const std::string& field);

}  // namespace ankle::cli
