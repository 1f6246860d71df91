// The bisquare (IRLS) robust plane (UAV paper §3.3, refs. [68, 69]).
#include "pave/geometry.hpp"

#include "pave/core.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>

namespace pave {

namespace {

double median(std::vector<double>& v) {
  if (v.empty()) return 0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

} // namespace

RobustPlane fitBisquarePlane(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                             const BisquareParams& p, std::span<const double> weights) {
  const std::size_t n = x.size();
  if (y.size() != n || z.size() != n || (!weights.empty() && weights.size() != n))
    throw Error("measure", {}, {}, "bisquare plane: x, y, z and weights hold different numbers of points");
  RobustPlane out;
  out.points = n;
  if (n < 3) return out;
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < n; ++i) c += Eigen::Vector2d(x[i], y[i]);
  out.centre = c / static_cast<double>(n);
  std::vector<double> w(n, 1.0), residual(n), scratch(n);
  const auto prior = [&](std::size_t i) { return weights.empty() ? 1.0 : weights[i]; };
  Eigen::Vector3d coef = Eigen::Vector3d::Zero();
  bool have = false;
  for (int it = 0; it <= p.maxIterations; ++it) {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      const double wi = w[i] * prior(i);
      if (wi <= 0) continue;
      const Eigen::Vector3d r(1, x[i] - out.centre.x(), y[i] - out.centre.y());
      A.noalias() += wi * r * r.transpose();
      b += wi * z[i] * r;
    }
    Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
    if (ldlt.info() != Eigen::Success || std::abs(ldlt.vectorD().minCoeff()) < 1e-12 * A.trace()) break;
    const Eigen::Vector3d next = ldlt.solve(b);
    if (!next.allFinite()) break;
    const bool converged = have && it > p.l1Iterations && (next - coef).cwiseAbs().maxCoeff() < p.tolerance;
    coef = next;
    have = true;
    out.iterations = it;
    for (std::size_t i = 0; i < n; ++i)
      residual[i] = z[i] - (coef[0] + coef[1] * (x[i] - out.centre.x()) + coef[2] * (y[i] - out.centre.y()));
    for (std::size_t i = 0; i < n; ++i) scratch[i] = std::abs(residual[i]);
    out.scale = std::max(1.4826 * median(scratch), p.minScale);
    if (converged) break;
    if (it < p.l1Iterations) { // least absolute deviations first: a start the outliers do not pull
      for (std::size_t i = 0; i < n; ++i) w[i] = 1 / std::max(std::abs(residual[i]), p.minScale);
      continue;
    }
    const double cut = p.tuning * out.scale;
    for (std::size_t i = 0; i < n; ++i) {
      const double u = residual[i] / cut;
      w[i] = std::abs(u) < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
    }
  }
  out.coefficients = coef;
  out.valid = have;
  return out;
}

} // namespace pave
