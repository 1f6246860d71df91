// Robust planes: the bisquare (IRLS) plane (UAV paper §3.3, refs. [68, 69]), and the RANSAC plane
// (Fischler & Bolles 1981) with the band of its fit–reject–refit, and the upper median they take σ from.
#include "pave/geometry.hpp"

#include "pave/core.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace pave {

double upperMedian(std::vector<double>& v) {
  if (v.empty()) return 0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

namespace {

// Eq. (1) of the plane through a with normal n (n_z ≠ 0).
Eigen::Vector3d heightCoefficients(const Eigen::Vector3d& a, const Eigen::Vector3d& n) {
  return {a.z() + (n.x() * a.x() + n.y() * a.y()) / n.z(), -n.x() / n.z(), -n.y() / n.z()};
}

// The plane of one triple, as `distance` scores it; false when the triple is not tried.
bool planeOfTriple(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                   const RansacPlaneParams& p, RansacPlane& h) {
  Eigen::Vector3d n = (b - a).cross(c - a);
  if (p.distance == PlaneDistance::Vertical) {
    if (std::abs(n.z()) < 1e-12 || std::abs(n.z()) < p.minNormalZ * n.norm())
      return false; // not a height function
    h.coefficients = heightCoefficients(a, n);
  } else {
    if (n.norm() <= 1e-12) return false;
    n.normalize();
    if (std::abs(n.z()) < p.minNormalZ) return false;
  }
  h.normal = n; // unit once the best is chosen
  h.point = a;
  return true;
}

} // namespace

double RansacPlane::distanceTo(const Eigen::Vector3d& q) const {
  if (distance == PlaneDistance::Vertical)
    return std::abs(q.z() - (coefficients[0] + coefficients[1] * q.x() + coefficients[2] * q.y()));
  return std::abs(normal.dot(q - point));
}

RansacPlane ransacPlane(std::span<const Eigen::Vector3d> pts, const RansacPlaneParams& p) {
  RansacPlane best;
  best.distance = p.distance;
  if (!pts.empty()) best.point = pts[0];
  if (pts.size() < 3 || p.iterations <= 0) return best;
  const std::size_t stride = std::max<std::size_t>(1, p.scoreStride);
  std::mt19937_64 rng(p.seed);
  std::uniform_int_distribution<std::size_t> pick(0, pts.size() - 1);
  RansacPlane h = best;
  for (int it = 0; it < p.iterations; ++it) {
    const Eigen::Vector3d &a = pts[pick(rng)], &b = pts[pick(rng)], &c = pts[pick(rng)];
    if (!planeOfTriple(a, b, c, p, h)) continue;
    std::size_t count = 0;
    for (std::size_t i = 0; i < pts.size(); i += stride) count += h.distanceTo(pts[i]) <= p.threshold;
    if (count > best.inliers) {
      best = h;
      best.inliers = count;
    }
  }
  if (best.inliers == 0) return best;
  if (p.distance == PlaneDistance::Vertical) {
    best.normal.normalize(); // the triple's cross product, scored by its coefficients
  } else if (best.normal.z() != 0) {
    best.coefficients = heightCoefficients(best.point, best.normal);
  }
  return best;
}

double rejectionBand(std::vector<double>& absResiduals, double rejectSigma, double minDistance) {
  const double sigma = 1.4826 * upperMedian(absResiduals);
  return std::max(rejectSigma * sigma, minDistance);
}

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
  bool have = false, scaled = true;
  // The robust σ of the residuals of the fit `coef` (the median of their absolute values).
  const auto takeScale = [&] {
    for (std::size_t i = 0; i < n; ++i) scratch[i] = std::abs(residual[i]);
    out.scale = std::max(1.4826 * upperMedian(scratch), p.minScale);
    scaled = true;
  };
  for (int it = 0; it <= p.maxIterations; ++it) {
    // The normal equations of the weighted fit to (1, dx, dy): the lower triangle LDLT reads, each
    // sum as (w·r_j)·r_k.
    double s00 = 0, s10 = 0, s20 = 0, s11 = 0, s21 = 0, s22 = 0, b0 = 0, b1 = 0, b2 = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double wi = w[i] * prior(i);
      if (wi <= 0) continue;
      const double dx = x[i] - out.centre.x(), dy = y[i] - out.centre.y();
      const double wx = wi * dx, wy = wi * dy, wz = wi * z[i];
      s00 += wi, s10 += wx, s20 += wy, s11 += wx * dx, s21 += wy * dx, s22 += wy * dy;
      b0 += wz, b1 += wz * dx, b2 += wz * dy;
    }
    Eigen::Matrix3d A;
    A << s00, s10, s20, s10, s11, s21, s20, s21, s22;
    const Eigen::Vector3d b(b0, b1, b2);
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
    scaled = false;
    if (converged) break;
    if (it < p.l1Iterations) { // least absolute deviations first: a start the outliers do not pull
      for (std::size_t i = 0; i < n; ++i) w[i] = 1 / std::max(std::abs(residual[i]), p.minScale);
      continue; // no σ: only the bisquare weighs by it, and the fit returned reports it
    }
    takeScale();
    const double cut = p.tuning * out.scale;
    for (std::size_t i = 0; i < n; ++i) {
      const double u = residual[i] / cut;
      w[i] = std::abs(u) < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
    }
  }
  if (!scaled) takeScale();
  out.coefficients = coef;
  out.valid = have;
  return out;
}

} // namespace pave
