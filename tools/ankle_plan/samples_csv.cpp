#include "samples_csv.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "ankle/cli/args.hpp"
#include "ankle/core/units.hpp"

namespace ankle::tools {

using cli::parse_number;
using cli::UsageError;
namespace {
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream in(line);
  std::string field;
  while (std::getline(in, field, ','))
    out.push_back(field);
  return out;
}
}  // namespace

MeasuredAngle read_samples_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw UsageError("--samples: cannot open '" + path + "'");
  std::string line;
  if (!std::getline(in, line)) throw UsageError("--samples: '" + path + "' is empty");
  const auto header = split(line);
  long t_col = -1, angle_col = -1;
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == "t_s") t_col = static_cast<long>(i);
    if (header[i] == "angle_deg") angle_col = static_cast<long>(i);
  }
  if (t_col < 0 || angle_col < 0)
    throw UsageError("--samples: " + path + ":1: needs columns t_s and angle_deg");

  std::vector<double> t;
  MeasuredAngle out;
  for (int number = 2; std::getline(in, line); ++number) {
    if (line.empty()) continue;
    const auto fields = split(line);
    const std::string where = "--samples: " + path + ":" + std::to_string(number);
    if (static_cast<long>(fields.size()) <= std::max(t_col, angle_col))
      throw UsageError(where + ": too few columns");
    t.push_back(parse_number(fields[static_cast<std::size_t>(t_col)], where + ": t_s"));
    out.angle_rad.push_back(core::deg_to_rad(
        parse_number(fields[static_cast<std::size_t>(angle_col)], where + ": angle_deg")));
  }
  if (t.size() < 8) throw UsageError("--samples: " + path + ": need at least 8 samples");
  const double dt = (t.back() - t.front()) / static_cast<double>(t.size() - 1);
  if (!(dt > 0.0)) throw UsageError("--samples: " + path + ": t_s must increase");
  for (std::size_t k = 1; k < t.size(); ++k) {
    if (std::abs((t[k] - t[k - 1]) - dt) > 0.01 * dt)
      throw UsageError("--samples: " + path + ":" + std::to_string(k + 2) +
                       ": samples must be uniformly spaced");
  }
  out.t0_s = t.front();
  out.rate_hz = 1.0 / dt;
  return out;
}

}  // namespace ankle::tools
