// Polygon measures, ring smoothing and simplification, and convex hulls.
#include "pave/geometry.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>

namespace pave {

namespace {

double cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

} // namespace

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

std::vector<Eigen::Vector2d> convexHull(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(),
            [](const auto& a, const auto& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return p;
  std::vector<Eigen::Vector2d> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  h.resize(k - 1);
  return h;
}

std::vector<Eigen::Vector2d> offsetConvex(const std::vector<Eigen::Vector2d>& hull, double d) {
  const std::size_t n = hull.size();
  if (n < 3 || d == 0) return hull;
  std::vector<Eigen::Vector2d> out;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = hull[(i + n - 1) % n];
    const Eigen::Vector2d& b = hull[i];
    const Eigen::Vector2d& c = hull[(i + 1) % n];
    const Eigen::Vector2d e1 = (b - a).normalized(), e2 = (c - b).normalized();
    const Eigen::Vector2d n1(e1.y(), -e1.x()), n2(e2.y(), -e2.x()); // outward for counter-clockwise
    const Eigen::Vector2d bis = (n1 + n2).normalized();
    const double cosHalf = bis.dot(n1);
    if (cosHalf > 0.5) {
      out.push_back(b + bis * (d / cosHalf)); // mitre within 2·d
    } else {
      out.push_back(b + n1 * d);
      out.push_back(b + bis * d * 2);
      out.push_back(b + n2 * d);
    }
  }
  return convexHull(out);
}

bool insideConvex(const std::vector<Eigen::Vector2d>& h, const Eigen::Vector2d& p) {
  const std::size_t n = h.size();
  if (n < 3) return false;
  if (cross(h[0], h[1], p) < 0 || cross(h[0], h[n - 1], p) > 0) return false;
  std::size_t lo = 1, hi = n - 1; // the wedge h[0], h[lo], h[lo + 1] holding p
  while (hi - lo > 1) {
    const std::size_t mid = (lo + hi) / 2;
    (cross(h[0], h[mid], p) >= 0 ? lo : hi) = mid;
  }
  return cross(h[lo], h[lo + 1], p) >= 0;
}

} // namespace pave
