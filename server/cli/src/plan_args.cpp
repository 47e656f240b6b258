#include "ankle/cli/plan_args.hpp"

#include "ankle/cli/args.hpp"
#include "ankle/core/units.hpp"

namespace ankle::cli {

std::string option_of_plan_field(const std::string& field) {
  // Where the option is not the field's name with dashes (add_to() below).
  if (field == "warmup_start_fraction") return "--warmup-start";
  std::string option = "--" + field;
  for (char& c : option)
    c = c == '_' ? '-' : c;
  return option;
}

void PlanArgs::add_to(CLI::App& app) {
  std::string presets;
  for (const auto name : core::preset_names())
    presets += (presets.empty() ? "" : ", ") + std::string(name);
  app.add_option("--preset", preset, "a preset plan: " + presets);
  app.add_option("--profile", profile, "trapezoid, blended, sine, scurve or minjerk");
  app.add_option("--motion", motion,
                 "plantarflexion_dorsiflexion, inversion_eversion or adduction_abduction");
  app.add_option("--amplitude-deg", amplitude_deg, "amplitude in the positive direction (deg)");
  app.add_option(
      "--amplitude-neg-deg", amplitude_neg_deg,
      "amplitude in the negative direction (deg; default: --amplitude-deg; 0: one-sided)");
  app.add_option("--omega-max-deg-s", omega_max_deg_s, "peak angular speed (deg/s)");
  app.add_option("--ramp-s", ramp_s, "ramp time T1 (s)");
  app.add_option("--cycles", cycles, "cycles (default 1)");
  app.add_option("--hold-s", hold_s, "hold at each end (s, default 0)");
  app.add_option("--warmup-cycles", warmup_cycles, "first cycles that widen the ROM (default 0)");
  app.add_option("--warmup-start", warmup_start_fraction,
                 "fraction of the amplitude the warm-up starts at (default 0.5)");
}

core::PlanSpec PlanArgs::spec() const {
  core::PlanSpec s;
  const bool from_preset = !preset.empty();
  if (from_preset) {
    const auto p = core::preset(preset);
    if (!p) throw UsageError("--preset: unknown preset '" + preset + "'");
    s = *p;
  }
  auto need = [&](const std::string& value, const char* option) {
    if (!from_preset && value.empty())
      throw UsageError(std::string(option) + " is required without --preset");
    return !value.empty();
  };
  if (need(profile, "--profile")) {
    const auto k = core::profile_from_string(profile);
    if (!k) throw UsageError("--profile: unknown profile '" + profile + "'");
    s.profile = *k;
  }
  if (need(motion, "--motion")) {
    const auto m = core::motion_from_string(motion);
    if (!m) throw UsageError("--motion: unknown motion '" + motion + "'");
    s.motion = *m;
  }
  if (need(amplitude_deg, "--amplitude-deg"))
    s.amplitude_rad = core::deg_to_rad(parse_number(amplitude_deg, "--amplitude-deg"));
  if (!amplitude_neg_deg.empty())
    s.amplitude_neg_rad = core::deg_to_rad(parse_number(amplitude_neg_deg, "--amplitude-neg-deg"));
  if (need(omega_max_deg_s, "--omega-max-deg-s"))
    s.omega_max_rad_s = core::deg_to_rad(parse_number(omega_max_deg_s, "--omega-max-deg-s"));
  if (!ramp_s.empty()) {
    s.ramp_s = parse_number(ramp_s, "--ramp-s");
  } else if (s.profile != core::ProfileKind::sine && !(from_preset && s.ramp_s > 0.0)) {
    throw UsageError("--ramp-s is required for the " + std::string(core::to_string(s.profile)) +
                     " profile");
  }
  if (!cycles.empty()) s.cycles = parse_integer(cycles, "--cycles");
  if (!hold_s.empty()) s.hold_s = parse_number(hold_s, "--hold-s");
  if (!warmup_cycles.empty()) s.warmup_cycles = parse_integer(warmup_cycles, "--warmup-cycles");
  if (!warmup_start_fraction.empty())
    s.warmup_start_fraction = parse_number(warmup_start_fraction, "--warmup-start");
  return s;
}

core::Plan PlanArgs::plan() const {
  const core::PlanSpec s = spec();
  try {
    return core::Plan(s);
  } catch (const core::PlanError& e) {
    throw UsageError(option_of_plan_field(e.field()) +
                     std::string(e.what()).substr(e.field().size()));
  }
}

}  // namespace ankle::cli
