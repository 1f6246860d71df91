// The bisquare (IRLS) robust plane, outline measures and ASTM D6433 pothole severity (UAV paper §3.3).
#include "pave/measure.hpp"

#include "pave/core.hpp"
#include "pave/surface.hpp"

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

Severity potholeSeverityAstm(double d, double diameter) {
  if (d < 0.013 || diameter < 0.1) return Severity::None;
  if (diameter > 0.75) return d <= 0.025 ? Severity::Moderate : Severity::High;
  const int row = d <= 0.025 ? 0 : d <= 0.05 ? 1 : 2;
  const int col = diameter <= 0.2 ? 0 : diameter <= 0.45 ? 1 : 2;
  static constexpr Severity table[3][3] = {{Severity::Low, Severity::Low, Severity::Moderate},
                                           {Severity::Low, Severity::Moderate, Severity::High},
                                           {Severity::Moderate, Severity::Moderate, Severity::High}};
  return table[row][col];
}

double polygonArea(std::span<const Eigen::Vector2d> q) {
  double a = 0;
  for (std::size_t i = 0, n = q.size(); i < n; ++i) {
    const Eigen::Vector2d& u = q[i];
    const Eigen::Vector2d& v = q[(i + 1) % n];
    a += u.x() * v.y() - v.x() * u.y();
  }
  return a / 2;
}

double polygonPerimeter(std::span<const Eigen::Vector2d> q) {
  double s = 0;
  for (std::size_t i = 0, n = q.size(); i < n; ++i) s += (q[(i + 1) % n] - q[i]).norm();
  return q.size() < 2 ? 0.0 : s;
}

double feretDiameter(std::span<const Eigen::Vector2d> points) {
  const std::vector<Eigen::Vector2d> h = convexHull({points.begin(), points.end()});
  double best = 0;
  for (std::size_t i = 0; i < h.size(); ++i)
    for (std::size_t j = i + 1; j < h.size(); ++j) best = std::max(best, (h[i] - h[j]).squaredNorm());
  return std::sqrt(best);
}

double minimumWidth(std::span<const Eigen::Vector2d> points, Eigen::Vector2d* across) {
  const std::vector<Eigen::Vector2d> h = convexHull({points.begin(), points.end()});
  if (h.size() < 3) {
    if (across) *across = Eigen::Vector2d(1, 0);
    return 0;
  }
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < h.size(); ++i) {
    const Eigen::Vector2d e = (h[(i + 1) % h.size()] - h[i]).normalized();
    const Eigen::Vector2d nrm(-e.y(), e.x());
    double far = 0;
    for (const auto& v : h) far = std::max(far, nrm.dot(v - h[i]));
    if (far < best) {
      best = far;
      if (across) *across = nrm;
    }
  }
  return best;
}

namespace {

void douglasPeucker(const std::vector<Eigen::Vector2d>& q, std::size_t a, std::size_t b, double tol,
                    std::vector<std::uint8_t>& keep) {
  if (b <= a + 1) return;
  const Eigen::Vector2d d = q[b] - q[a];
  const double len = d.norm();
  double worst = -1;
  std::size_t at = a;
  for (std::size_t i = a + 1; i < b; ++i) {
    const Eigen::Vector2d v = q[i] - q[a];
    const double dist = len > 0 ? std::abs(d.x() * v.y() - d.y() * v.x()) / len : v.norm();
    if (dist > worst) worst = dist, at = i;
  }
  if (worst <= tol) return;
  keep[at] = 1;
  douglasPeucker(q, a, at, tol, keep);
  douglasPeucker(q, at, b, tol, keep);
}

} // namespace

std::vector<Eigen::Vector2d> smoothRing(const std::vector<Eigen::Vector2d>& ring, double sigma) {
  const double length = polygonPerimeter(ring);
  if (ring.size() < 3 || !(sigma > 0) || !(length > 8 * sigma)) return ring;
  const double step = sigma / 4;
  const auto n = static_cast<std::size_t>(std::ceil(length / step));
  std::vector<Eigen::Vector2d> even(n);
  std::size_t edge = 0;
  double edgeStart = 0, edgeLength = (ring[1] - ring[0]).norm();
  for (std::size_t k = 0; k < n; ++k) {
    const double s = static_cast<double>(k) * length / static_cast<double>(n);
    while (s > edgeStart + edgeLength && edge + 1 < ring.size()) {
      edgeStart += edgeLength;
      ++edge;
      edgeLength = (ring[(edge + 1) % ring.size()] - ring[edge]).norm();
    }
    const double f = edgeLength > 0 ? std::clamp((s - edgeStart) / edgeLength, 0.0, 1.0) : 0.0;
    even[k] = ring[edge] + f * (ring[(edge + 1) % ring.size()] - ring[edge]);
  }
  const int half = 12; // ±3 σ in steps of σ / 4
  std::vector<double> w(2 * half + 1);
  double total = 0;
  for (int j = -half; j <= half; ++j)
    total += w[static_cast<std::size_t>(j + half)] = std::exp(-0.5 * (j / 4.0) * (j / 4.0));
  std::vector<Eigen::Vector2d> out(n, Eigen::Vector2d::Zero());
  for (std::size_t k = 0; k < n; ++k) {
    for (int j = -half; j <= half; ++j) {
      const auto idx = static_cast<std::size_t>((static_cast<long>(k) + j + 2 * static_cast<long>(n)) %
                                                static_cast<long>(n));
      out[k] += w[static_cast<std::size_t>(j + half)] * even[idx];
    }
    out[k] /= total;
  }
  return out;
}

std::vector<Eigen::Vector2d> simplifyRing(const std::vector<Eigen::Vector2d>& ring, double tolerance) {
  if (ring.size() < 4 || !(tolerance > 0)) return ring;
  // Split the ring at its vertex farthest from the first, and simplify both halves.
  std::size_t far = 0;
  for (std::size_t i = 1; i < ring.size(); ++i)
    if ((ring[i] - ring[0]).squaredNorm() > (ring[far] - ring[0]).squaredNorm()) far = i;
  std::vector<Eigen::Vector2d> closed(ring);
  closed.push_back(ring[0]);
  std::vector<std::uint8_t> keep(closed.size(), 0);
  keep[0] = keep[far] = keep.back() = 1;
  douglasPeucker(closed, 0, far, tolerance, keep);
  douglasPeucker(closed, far, closed.size() - 1, tolerance, keep);
  std::vector<Eigen::Vector2d> out;
  for (std::size_t i = 0; i + 1 < closed.size(); ++i)
    if (keep[i]) out.push_back(closed[i]);
  return out;
}

} // namespace pave
