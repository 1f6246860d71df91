// A cast cover's rim as a landmark: the deep, narrow gap between a manhole cover and its frame,
// found as trench cells and fitted by a circle (RANSAC, then Gauss–Newton on the inliers).
#include "pave/registration.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>

namespace pave {
namespace {

// Cells lower by at least p.trenchDepth than both cells one of p.trenchReaches away along the row or
// along the column: a gap up to twice the widest reach across (the cells either side of a gap wider
// than twice a reach are in the gap too), not a cover pattern's flats between raised lines, wider
// still, nor the asphalt's texture or a concrete's tining, shallower.
std::vector<Eigen::Vector2d> trenchCells(const HeightGrid& g, const CoverRimParams& p) {
  std::vector<Eigen::Vector2d> out;
  std::vector<int> reaches;
  for (double reach : p.trenchReaches)
    reaches.push_back(std::max(1, static_cast<int>(std::lround(reach / g.cell))));
  const double depth = p.trenchDepth;
  // Row by row, each reach's test over the whole row at once (an empty cell, NaN, fails every test).
  std::vector<unsigned char> gap(static_cast<std::size_t>(g.cols));
  for (int r = 0; r < g.rows; ++r) {
    const float* row = g.z.data() + static_cast<std::size_t>(r) * g.cols;
    std::fill(gap.begin(), gap.end(), 0);
    for (int w : reaches) {
      for (int c = w; c + w < g.cols; ++c) {
        const double z = row[c];
        gap[static_cast<std::size_t>(c)] |= (z <= row[c - w] - depth) & (z <= row[c + w] - depth);
      }
      if (r < w || r + w >= g.rows) continue;
      const float *up = row - static_cast<std::ptrdiff_t>(w) * g.cols,
                  *down = row + static_cast<std::ptrdiff_t>(w) * g.cols;
      for (int c = 0; c < g.cols; ++c) {
        const double z = row[c];
        gap[static_cast<std::size_t>(c)] |= (z <= up[c] - depth) & (z <= down[c] - depth);
      }
    }
    for (int c = 0; c < g.cols; ++c)
      if (gap[static_cast<std::size_t>(c)]) out.push_back(g.cellCentre(r, c));
  }
  return out;
}

// The circle through three points; false when they are (nearly) on a line.
bool circleThrough(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                   Eigen::Vector2d& centre, double& radius) {
  const Eigen::Vector2d u = b - a, v = c - a;
  const double d = 2 * (u.x() * v.y() - u.y() * v.x());
  if (std::abs(d) < 1e-9) return false;
  const double uu = u.squaredNorm(), vv = v.squaredNorm();
  centre = a + Eigen::Vector2d(v.y() * uu - u.y() * vv, u.x() * vv - v.x() * uu) / d;
  radius = (a - centre).norm();
  return true;
}

bool onCircle(const Eigen::Vector2d& q, const Eigen::Vector2d& centre, double radius, double tolerance) {
  return std::abs((q - centre).norm() - radius) <= tolerance;
}

std::vector<int> inliersOf(const std::vector<Eigen::Vector2d>& pts, const Eigen::Vector2d& centre,
                           double radius, double tolerance) {
  std::vector<int> in;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (onCircle(pts[i], centre, radius, tolerance)) in.push_back(static_cast<int>(i));
  return in;
}

// Geometric least squares (Gauss–Newton on the distances to the circle) from a start.
void refineCircle(const std::vector<Eigen::Vector2d>& pts, const std::vector<int>& in,
                  Eigen::Vector2d& centre, double& radius) {
  for (int it = 0; it < 10; ++it) {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (int i : in) {
      const Eigen::Vector2d d = pts[static_cast<std::size_t>(i)] - centre;
      const double n = d.norm();
      if (n <= 0) continue;
      const Eigen::Vector3d J(-d.x() / n, -d.y() / n, -1.0); // ∂(n − radius)/∂(cx, cy, radius)
      A += J * J.transpose();
      b -= J * (n - radius);
    }
    const Eigen::Vector3d step = A.ldlt().solve(b);
    if (!step.allFinite()) return;
    centre += step.head<2>();
    radius += step.z();
    if (step.norm() < 1e-7) return;
  }
}

} // namespace

std::optional<CoverRim> findCoverRim(const HeightGrid& grid, const CoverRimParams& p) {
  std::vector<Eigen::Vector2d> pts = trenchCells(grid, p);
  if (pts.size() < 3) return std::nullopt;
  std::mt19937_64 rng(p.seed);
  std::uniform_int_distribution<std::size_t> pick(0, pts.size() - 1);
  // Hypotheses scored on a sample of the cells, the best re-scored and refined on all of them.
  std::vector<Eigen::Vector2d> sample = pts;
  if (sample.size() > 4000) {
    std::shuffle(sample.begin(), sample.end(), rng);
    sample.resize(4000);
  }
  std::size_t bestCount = 0;
  Eigen::Vector2d bestCentre;
  double bestRadius = 0;
  for (int it = 0; it < p.iterations; ++it) {
    const Eigen::Vector2d &a = pts[pick(rng)], &b = pts[pick(rng)], &c = pts[pick(rng)];
    const double spread = std::min({(a - b).norm(), (b - c).norm(), (a - c).norm()});
    Eigen::Vector2d centre;
    double radius = 0;
    if (spread < p.minRadius / 2 || !circleThrough(a, b, c, centre, radius)) continue;
    if (radius < p.minRadius || radius > p.maxRadius) continue;
    const auto n =
        static_cast<std::size_t>(std::count_if(sample.begin(), sample.end(), [&](const Eigen::Vector2d& q) {
          return onCircle(q, centre, radius, p.tolerance);
        }));
    if (n > bestCount) {
      bestCount = n;
      bestCentre = centre;
      bestRadius = radius;
    }
  }
  if (bestCount == 0) return std::nullopt;
  // Refined on the cells of the whole gap first: over a partial arc, circles that cross a gap wider
  // than the tolerance's band obliquely hold as many cells as the one along its middle.
  std::vector<int> in = inliersOf(
      pts, bestCentre, bestRadius,
      p.trenchReaches.empty()
          ? p.tolerance
          : std::max(p.tolerance, *std::max_element(p.trenchReaches.begin(), p.trenchReaches.end())));
  refineCircle(pts, in, bestCentre, bestRadius);
  in = inliersOf(pts, bestCentre, bestRadius, p.tolerance);
  refineCircle(pts, in, bestCentre, bestRadius);
  in = inliersOf(pts, bestCentre, bestRadius, p.tolerance);
  if (bestRadius < p.minRadius || bestRadius > p.maxRadius) return std::nullopt;
  // The arc must be long and continuous enough not to be a crack or a row of pores: count the
  // 5° sectors it covers.
  constexpr int kSectors = 72;
  std::array<int, kSectors> perSector{};
  for (int i : in) {
    const Eigen::Vector2d d = pts[static_cast<std::size_t>(i)] - bestCentre;
    const double a = std::atan2(d.y(), d.x()) + std::numbers::pi;
    ++perSector[static_cast<std::size_t>(
        std::min(kSectors - 1, static_cast<int>(a / (2 * std::numbers::pi) * kSectors)))];
  }
  // A sector is covered where a tenth of its arc length (r · 5°) is in gap cells, and 3 at least:
  // much of a narrow gap is hidden from the camera.
  const double sectorCells = std::max(3.0, 0.1 * bestRadius * 2 * std::numbers::pi / kSectors / grid.cell);
  CoverRim rim;
  rim.centre = bestCentre;
  rim.radius = bestRadius;
  rim.support = in.size();
  rim.arc = 2 * std::numbers::pi / kSectors *
            static_cast<double>(
                std::count_if(perSector.begin(), perSector.end(), [&](int n) { return n >= sectorCells; }));
  if (rim.arc < p.minArc) return std::nullopt;
  return rim;
}

} // namespace pave
