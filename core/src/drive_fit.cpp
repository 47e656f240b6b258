#include "ankle/core/drive_fit.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ankle::core {
namespace {

double horner(const std::vector<double>& c, double x) noexcept {
  double v = 0.0;
  for (auto it = c.rbegin(); it != c.rend(); ++it)
    v = v * x + *it;
  return v;
}

double binomial(int n, int k) {
  double r = 1.0;
  for (int i = 1; i <= k; ++i)
    r = r * (n - k + i) / i;
  return r;
}

// Σ c_k ((t − t0)/h)^k rewritten as Σ g_j t^j.
std::vector<double> to_global(const std::vector<double>& local, double t0, double h) {
  const int p = static_cast<int>(local.size()) - 1;
  std::vector<double> g(local.size(), 0.0);
  for (int k = 0; k <= p; ++k) {
    const double ck = local[k] / std::pow(h, k);
    for (int j = 0; j <= k; ++j)
      g[j] += ck * binomial(k, j) * std::pow(-t0, k - j);
  }
  return g;
}

std::size_t segment_of(double t, double t_begin, double h, int segments) {
  const auto s = static_cast<long>(std::floor((t - t_begin) / h));
  return static_cast<std::size_t>(std::clamp<long>(s, 0, segments - 1));
}

}  // namespace

double PolySegment::evaluate(double t_s) const noexcept {
  return horner(local, (t_s - t0_s) / (t1_s - t0_s));
}

double ActuatorFit::evaluate(double t_s) const noexcept {
  if (segments.empty()) return 0.0;
  auto it = std::upper_bound(segments.begin(), segments.end(), t_s,
                             [](double v, const PolySegment& s) { return v < s.t0_s; });
  if (it != segments.begin()) --it;
  return it->evaluate(t_s);
}

DriveFit fit_drive_functions(const Plan& plan, const Kinematics& kinematics,
                             const FitOptions& options) {
  const int segments = options.segments;
  const int degree = options.degree;
  if (segments < 1 || segments > 200) throw std::invalid_argument("segments: must be in [1, 200]");
  if (degree < 1 || degree > 7) throw std::invalid_argument("degree: must be in [1, 7]");
  if (options.continuity == Continuity::c1 && degree < 2 && segments > 1)
    throw std::invalid_argument("degree: C1 continuity needs degree 2 or more");
  if (!(options.fit_rate_hz > 0 && options.check_rate_hz > 0))
    throw std::invalid_argument("rate_hz: must be positive");

  DriveFit fit;
  fit.t_begin_s = options.t_begin_s;
  fit.t_end_s =
      options.t_end_s > options.t_begin_s ? options.t_end_s : plan.excursions().front().t1_s();
  if (!(fit.t_begin_s >= 0.0 && fit.t_end_s <= plan.duration_s() + 1e-9))
    throw std::invalid_argument("span: must lie within the plan [0, " +
                                std::to_string(plan.duration_s()) + "] s");
  const double span = fit.t_end_s - fit.t_begin_s;
  const double h = span / segments;
  const Eigen::Index terms = degree + 1;
  const Eigen::Index segment_count = segments;
  const auto samples = static_cast<std::size_t>(std::floor(span * options.fit_rate_hz)) + 1;
  if (h * options.fit_rate_hz < terms)
    throw std::invalid_argument("segments: too many for the span at the fit rate (" +
                                std::to_string(samples) + " samples)");

  // Exact IK on the fit grid.
  std::vector<double> times(samples);
  Eigen::MatrixXd targets(static_cast<Eigen::Index>(samples), kLegCount);
  for (std::size_t k = 0; k < samples; ++k) {
    times[k] = std::min(fit.t_end_s, fit.t_begin_s + static_cast<double>(k) / options.fit_rate_hz);
    const Vec3 d = sample_trajectory(plan, kinematics, times[k]).ik.displacement_m;
    for (int leg = 0; leg < kLegCount; ++leg)
      targets(static_cast<Eigen::Index>(k), leg) = d[leg];
  }

  // Design matrix in local coordinates: block-diagonal, one block per segment.
  const Eigen::Index unknowns = segment_count * terms;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(samples), unknowns);
  for (std::size_t k = 0; k < samples; ++k) {
    const std::size_t s = segment_of(times[k], fit.t_begin_s, h, segments);
    const double u = (times[k] - (fit.t_begin_s + static_cast<double>(s) * h)) / h;
    double power = 1.0;
    for (Eigen::Index j = 0; j < terms; ++j, power *= u)
      a(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(s) * terms + j) = power;
  }

  // C1: value and slope of segment s at u = 1 equal those of segment s+1 at u = 0. The
  // constrained least squares is solved in the null space of the constraints.
  Eigen::MatrixXd basis = Eigen::MatrixXd::Identity(unknowns, unknowns);
  if (options.continuity == Continuity::c1 && segments > 1) {
    Eigen::MatrixXd c = Eigen::MatrixXd::Zero(2 * (segment_count - 1), unknowns);
    for (Eigen::Index s = 0; s + 1 < segment_count; ++s) {
      for (Eigen::Index j = 0; j < terms; ++j) {
        c(2 * s, s * terms + j) = 1.0;
        c(2 * s + 1, s * terms + j) = j / h;
      }
      c(2 * s, (s + 1) * terms) = -1.0;
      c(2 * s + 1, (s + 1) * terms + 1) = -1.0 / h;
    }
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(c.transpose());
    const Eigen::MatrixXd q = qr.householderQ();
    basis = q.rightCols(unknowns - c.rows());
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> solver(a * basis);

  for (int leg = 0; leg < kLegCount; ++leg) {
    const Eigen::VectorXd x = basis * solver.solve(targets.col(leg));
    ActuatorFit& out = fit.actuators[leg];
    for (Eigen::Index s = 0; s < segment_count; ++s) {
      PolySegment seg;
      seg.t0_s = fit.t_begin_s + static_cast<double>(s) * h;
      seg.t1_s = s + 1 == segment_count ? fit.t_end_s : seg.t0_s + h;
      seg.local.assign(x.data() + s * terms, x.data() + (s + 1) * terms);
      seg.coeffs = to_global(seg.local, seg.t0_s, h);
      out.segments.push_back(std::move(seg));
    }
    for (int s = 0; s + 1 < segments; ++s) {
      const double jump =
          std::abs(horner(out.segments[s].local, 1.0) - out.segments[s + 1].local[0]);
      out.jumps_m.push_back(jump);
      out.max_jump_m = std::max(out.max_jump_m, jump);
    }
  }

  // Errors on a finer grid than the fit used.
  const auto checks = static_cast<std::size_t>(std::floor(span * options.check_rate_hz)) + 1;
  std::array<double, kLegCount> sum_sq{};
  for (std::size_t k = 0; k < checks; ++k) {
    const double t =
        std::min(fit.t_end_s, fit.t_begin_s + static_cast<double>(k) / options.check_rate_hz);
    const Vec3 d = sample_trajectory(plan, kinematics, t).ik.displacement_m;
    for (int leg = 0; leg < kLegCount; ++leg) {
      const double e = std::abs(fit.actuators[leg].evaluate(t) - d[leg]);
      fit.actuators[leg].max_error_m = std::max(fit.actuators[leg].max_error_m, e);
      sum_sq[leg] += e * e;
    }
  }
  for (int leg = 0; leg < kLegCount; ++leg)
    fit.actuators[leg].rms_error_m = std::sqrt(sum_sq[leg] / static_cast<double>(checks));
  return fit;
}

}  // namespace ankle::core
