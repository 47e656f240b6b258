// Sizing the pause/resume ramp (private to session_engine.cpp): pausing slows the plan's
// time with a cosine ramp, which adds acceleration of its own; the ramp is lengthened until
// the worst case stays within the budget.
#pragma once

namespace ankle::control {

/// The shortest ramp length from `start_len_s`, growing by 20 %, whose worst acceleration on
/// a plan of peak acceleration `alpha` (rad/s²) and peak speed `omega` (rad/s) stays within
/// `budget` (rad/s²); at most `max_len_s`. No trigonometry: a table filled at start-up.
[[nodiscard]] double pause_ramp_length_s(double alpha, double omega, double budget,
                                         double start_len_s, double max_len_s) noexcept;

}  // namespace ankle::control
