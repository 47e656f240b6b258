// The load cells' plausibility (docs/safety.md, load_cell_stuck): a live strain gauge's reading
// changes whenever the force it carries does, by at least its resolution, so a reading that
// stays bit-identical while something independent of the cell says the force changed is a cell
// that froze. Two independent witnesses: the leg's motion (a leg that moves 2 mm under a
// patient's foot changes its load), and, standing still (an isometric hold, where the legs do
// not move), the leg's drive's own effort (torque actual 0x6077, which the drive measures in
// its current loop whatever the cell says). The effort rule compares changes only, never the
// effort with the reading: a drive's N per ‰ and its friction make its absolute force uncertain
// by tens of newtons, its change much less so. noexcept, allocation-free.
#include <algorithm>
#include <cmath>

#include "ankle/safety/supervisor.hpp"

namespace ankle::safety {

void Supervisor::check_stuck(Verdict& v, const Measurements& m, int leg, double f) noexcept {
  const auto s = static_cast<std::size_t>(leg);
  StuckWatch& st = stuck_[s];
  const double x = m.actual_displacement_m[leg];
  const bool effort_known = m.effort_known[s];
  const double effort = m.drive_effort_n[s];
  if (!st.has_value || f != st.value) {
    st = {f, m.t_s, x, x, effort, 0, true, effort_known, false};
    return;
  }
  st.min_m = std::min(st.min_m, x);
  st.max_m = std::max(st.max_m, x);
  if (m.t_s - st.since_t >= limits_.stuck_window_s &&
      st.max_m - st.min_m >= limits_.stuck_motion_m) {
    st.stuck = true;
    raise(v, m, Hazard::load_cell_stuck, st.max_m - st.min_m, limits_.stuck_motion_m,
          Action::quick_stop, leg);
  }
  if (!effort_known) {  // nothing to compare (a drive not enabled holds no effort)
    st.effort_away_cycles = 0;
    st.has_effort = false;  // its next effort is a new start: an enable steps it
    return;
  }
  if (!st.has_effort) {  // the drive's first effort since the reading last changed
    st.effort_n = effort;
    st.has_effort = true;
    return;
  }
  const double moved_n = std::abs(effort - st.effort_n);
  // NaN fails closed: an effort nobody can read does not vouch for a reading that stands still.
  st.effort_away_cycles = moved_n <= limits_.stuck_effort_n ? 0 : st.effort_away_cycles + 1;
  if (st.effort_away_cycles >= kStuckEffortCycles) {
    st.stuck = true;
    raise(v, m, Hazard::load_cell_stuck, moved_n, limits_.stuck_effort_n, Action::quick_stop, leg,
          0, Quantity::force_n);
  }
}

}  // namespace ankle::safety
