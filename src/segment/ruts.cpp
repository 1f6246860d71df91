// Rut segmentation (structured-light paper §2.3): the reference surface's depths rasterised, the
// candidates below it clustered by DBSCAN (§2.3.2), each cluster measured and filtered by rutting
// depth, width and continuity, the rest kept as potholes, cracks or noise, every point labelled.
#include "pave/rut.hpp"

#include "core/outline.hpp"
#include "pave/surface.hpp"

#include <Eigen/Eigenvalues>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numeric>
#include <random>
#include <string>

namespace pave {

namespace {

using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point from) { return std::chrono::duration<double>(Clock::now() - from).count(); }

[[noreturn]] void fail(const std::string& message) { throw Error("ruts", {}, {}, message); }

// The depth raster kept for the whole section: cell (ix, iy) covers [x0 + ix·cell, …) × [y0 + iy·cell, …).
struct DepthGrid {
  double x0 = 0, y0 = 0, cell = 0;
  std::int64_t nx = 0, ny = 0;
  std::vector<float> mean;     // m, mean depth of the cell's points, NaN when empty
  std::vector<float> filtered; // m, median of the non-empty means within the filter window

  std::size_t cells() const { return mean.size(); }
  // The cell of a point, recomputed where needed rather than stored (8 MB per 2 M points saved).
  std::size_t cellOf(double x, double y) const {
    const auto ix = std::min<std::int64_t>(static_cast<std::int64_t>((x - x0) / cell), nx - 1);
    const auto iy = std::min<std::int64_t>(static_cast<std::int64_t>((y - y0) / cell), ny - 1);
    return static_cast<std::size_t>(iy * nx + ix);
  }
  Eigen::Vector2d corner(double ix, double iy) const { return {x0 + ix * cell, y0 + iy * cell}; }
};

// Cells beyond this are refused (≈ 1.2 GB of raster); a larger cloud is tiled first.
constexpr double kMaxCells = 1e8;

// The median of nine values by a network of 19 exchanges (Paeth, Graphics Gems, 1990; Devillard's
// opt_med9).
float median9(float* p) {
  const auto sort2 = [p](int a, int b) { // branch-free: min/max instructions
    const float lo = std::min(p[a], p[b]), hi = std::max(p[a], p[b]);
    p[a] = lo, p[b] = hi;
  };
  sort2(1, 2), sort2(4, 5), sort2(7, 8), sort2(0, 1), sort2(3, 4), sort2(6, 7), sort2(1, 2), sort2(4, 5);
  sort2(7, 8), sort2(0, 3), sort2(5, 8), sort2(4, 7), sort2(3, 6), sort2(1, 4), sort2(2, 5), sort2(4, 7);
  sort2(4, 2), sort2(6, 4), sort2(4, 2);
  return p[4];
}

DepthGrid depthGrid(const PointsView& p, const std::vector<float>& depth, double cell, int radius) {
  const std::size_t n = p.size();
  struct Box {
    double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  };
  const Box box = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, n, 65536), Box{},
      [&](const tbb::blocked_range<std::size_t>& r, Box b) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          b.x0 = std::min(b.x0, p.x[i]), b.x1 = std::max(b.x1, p.x[i]);
          b.y0 = std::min(b.y0, p.y[i]), b.y1 = std::max(b.y1, p.y[i]);
        }
        return b;
      },
      [](Box a, const Box& b) {
        a.x0 = std::min(a.x0, b.x0), a.x1 = std::max(a.x1, b.x1);
        a.y0 = std::min(a.y0, b.y0), a.y1 = std::max(a.y1, b.y1);
        return a;
      });
  DepthGrid g;
  g.cell = cell;
  g.x0 = box.x0;
  g.y0 = box.y0;
  g.nx = static_cast<std::int64_t>(std::floor((box.x1 - box.x0) / cell)) + 1;
  g.ny = static_cast<std::int64_t>(std::floor((box.y1 - box.y0) / cell)) + 1;
  if (static_cast<double>(g.nx) * static_cast<double>(g.ny) > kMaxCells)
    fail("the depth raster would have " + std::to_string(g.nx) + " x " + std::to_string(g.ny) + " cells of " +
         std::to_string(cell) + " m: choose a larger cell or tile the cloud");
  const std::size_t cells = static_cast<std::size_t>(g.nx * g.ny);

  // One sequential pass in input order (a random access per point, cheaper than atomics); the
  // means are summed in place, in float (a cell holds tens of points: sums exact to 0.1 µm).
  g.mean.assign(cells, 0.0f);
  std::vector<std::uint32_t> count(cells, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t k = g.cellOf(p.x[i], p.y[i]);
    g.mean[k] += depth[i];
    ++count[k];
  }
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cells, 8192), [&](const auto& r) {
    for (std::size_t k = r.begin(); k != r.end(); ++k)
      g.mean[k] =
          count[k] ? g.mean[k] / static_cast<float>(count[k]) : std::numeric_limits<float>::quiet_NaN();
  });
  if (radius == 0) {
    g.filtered = g.mean;
    return g;
  }
  g.filtered.assign(cells, std::numeric_limits<float>::quiet_NaN());
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, g.ny, 16), [&](const auto& r) {
    std::vector<float> window(static_cast<std::size_t>((2 * radius + 1) * (2 * radius + 1)));
    for (std::int64_t iy = r.begin(); iy != r.end(); ++iy)
      for (std::int64_t ix = 0; ix < g.nx; ++ix) {
        const std::size_t k = static_cast<std::size_t>(iy * g.nx + ix);
        if (std::isnan(g.mean[k])) continue;
        std::size_t m = 0;
        for (std::int64_t jy = std::max<std::int64_t>(iy - radius, 0); jy <= std::min(iy + radius, g.ny - 1);
             ++jy)
          for (std::int64_t jx = std::max<std::int64_t>(ix - radius, 0);
               jx <= std::min(ix + radius, g.nx - 1); ++jx) {
            const float v = g.mean[static_cast<std::size_t>(jy * g.nx + jx)];
            if (!std::isnan(v)) window[m++] = v;
          }
        if (m == 9) {
          g.filtered[k] = median9(window.data());
          continue;
        }
        const auto mid = window.begin() + static_cast<std::ptrdiff_t>(m / 2);
        std::nth_element(window.begin(), mid, window.begin() + static_cast<std::ptrdiff_t>(m));
        g.filtered[k] = *mid;
      }
  });
  return g;
}

// ---------------------------------------------------------------------------------------------
// Outlines

// A cluster's footprint: occupied cells of the global grid in the box [ix0, ix0 + w) × [iy0, iy0 + h).
struct Footprint {
  std::int64_t ix0 = 0, iy0 = 0;
  int w = 0, h = 0;
  std::vector<std::uint8_t> occupied;
  bool at(int x, int y) const {
    return x >= 0 && y >= 0 && x < w && y < h && occupied[std::size_t(y) * w + x];
  }
};

using Ring = detail::CellRing;

// The footprint's outline (detail::traceCellBoundary) in metres.
std::vector<Ring> traceOutline(const Footprint& f, const DepthGrid& g) {
  std::vector<Ring> rings = detail::traceCellBoundary(f.occupied, f.w, f.h);
  for (Ring& r : rings) {
    for (Eigen::Vector2d& q : r.points)
      q = g.corner(static_cast<double>(f.ix0) + q.x(), static_cast<double>(f.iy0) + q.y());
    r.area *= g.cell * g.cell;
  }
  return rings;
}

double distanceToSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

void douglasPeucker(const std::vector<Eigen::Vector2d>& pts, std::size_t i, std::size_t j, double tol,
                    std::vector<std::uint8_t>& keep) {
  // Iterative, so that a long ring cannot overflow the stack.
  std::vector<std::pair<std::size_t, std::size_t>> todo{{i, j}};
  while (!todo.empty()) {
    const auto [a, b] = todo.back();
    todo.pop_back();
    double worst = -1;
    std::size_t at = a;
    for (std::size_t k = a + 1; k < b; ++k) {
      const double d = distanceToSegment(pts[k], pts[a], pts[b]);
      if (d > worst) worst = d, at = k;
    }
    if (worst > tol) {
      keep[at] = 1;
      todo.emplace_back(a, at);
      todo.emplace_back(at, b);
    }
  }
}

// A closed ring simplified within `tol` (m), split at its first point and the point farthest from it.
std::vector<Eigen::Vector2d> simplifyRing(const std::vector<Eigen::Vector2d>& ring, double tol) {
  const std::size_t m = ring.size();
  if (m <= 4 || !(tol > 0)) return ring;
  std::size_t far = 0;
  for (std::size_t k = 1; k < m; ++k)
    if ((ring[k] - ring[0]).squaredNorm() > (ring[far] - ring[0]).squaredNorm()) far = k;
  std::vector<Eigen::Vector2d> closed(ring);
  closed.push_back(ring[0]);
  std::vector<std::uint8_t> keep(m + 1, 0);
  keep[0] = keep[far] = keep[m] = 1;
  douglasPeucker(closed, 0, far, tol, keep);
  douglasPeucker(closed, far, m, tol, keep);
  std::vector<Eigen::Vector2d> out;
  for (std::size_t k = 0; k < m; ++k)
    if (keep[k]) out.push_back(ring[k]);
  return out;
}

// The largest distance between two hull points, and the least width between parallel support lines.
std::pair<double, double> diameterAndCaliper(const std::vector<Eigen::Vector2d>& hull) {
  double diameter = 0, caliper = std::numeric_limits<double>::infinity();
  const std::size_t h = hull.size();
  for (std::size_t i = 0; i < h; ++i)
    for (std::size_t j = i + 1; j < h; ++j) diameter = std::max(diameter, (hull[i] - hull[j]).norm());
  if (h < 3) return {diameter, 0.0};
  for (std::size_t i = 0; i < h; ++i) {
    const Eigen::Vector2d e = hull[(i + 1) % h] - hull[i];
    const double len = e.norm();
    if (!(len > 0)) continue;
    const Eigen::Vector2d normal(-e.y() / len, e.x() / len);
    double width = 0;
    for (std::size_t j = 0; j < h; ++j) width = std::max(width, std::abs(normal.dot(hull[j] - hull[i])));
    caliper = std::min(caliper, width);
  }
  return {diameter, std::isfinite(caliper) ? caliper : 0.0};
}

// The section's extent along `axis` where it lies across [lo, hi] (`across`·xy): of the occupied
// cells whose centres fall in that strip, plus a cell. A stitched section's frames overhang one
// another, so its extent over the whole width is longer than over any one strip of it, and a rut
// that runs the section's length where it lies falls short of the whole.
double spanAt(const DepthGrid& g, const Eigen::Vector2d& axis, const Eigen::Vector2d& across, double lo,
              double hi) {
  double tLo = std::numeric_limits<double>::infinity(), tHi = -tLo;
  for (std::int64_t iy = 0; iy < g.ny; ++iy)
    for (std::int64_t ix = 0; ix < g.nx; ++ix) {
      if (std::isnan(g.mean[static_cast<std::size_t>(iy * g.nx + ix)])) continue;
      const Eigen::Vector2d c = g.corner(double(ix) + 0.5, double(iy) + 0.5);
      const double a = across.dot(c);
      if (a < lo || a > hi) continue;
      const double t = axis.dot(c);
      tLo = std::min(tLo, t), tHi = std::max(tHi, t);
    }
  return tHi >= tLo ? tHi - tLo + g.cell : 0.0;
}

float quantile(std::vector<float>& v, double q) {
  const auto k = static_cast<std::size_t>(std::lround(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// ---------------------------------------------------------------------------------------------
// Measuring and classifying one cluster

struct ClusterInput {
  const PointsView& points;
  const DepthGrid& grid;
  const RutParams& params;
};

Distress measure(const ClusterInput& in, const std::uint32_t* members, std::size_t count, int label) {
  const PointsView& p = in.points;
  const DepthGrid& g = in.grid;
  const RutParams& P = in.params;
  Distress d;
  d.cluster = label;
  d.points = count;

  // Centroid and principal axis.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t j = 0; j < count; ++j)
    sum += Eigen::Vector3d(p.x[members[j]], p.y[members[j]], p.z[members[j]]);
  d.centroid = sum / static_cast<double>(count);
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (std::size_t j = 0; j < count; ++j) {
    const Eigen::Vector2d q(p.x[members[j]] - d.centroid.x(), p.y[members[j]] - d.centroid.y());
    cov += q * q.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  Eigen::Vector2d major = eig.eigenvectors().col(1);
  if (major.y() < 0 || (major.y() == 0 && major.x() < 0)) major = -major;
  d.principalAxis = major.normalized();
  d.axis = P.laneAxis ? P.laneAxis->normalized() : d.principalAxis;
  const Eigen::Vector2d across(-d.axis.y(), d.axis.x());

  std::vector<float> s(count); // m, across, from the centroid (float: µm at metres)
  double tLo = std::numeric_limits<double>::infinity(), tHi = -tLo;
  for (std::size_t j = 0; j < count; ++j) {
    const Eigen::Vector2d q(p.x[members[j]], p.y[members[j]]);
    const double t = d.axis.dot(q);
    tLo = std::min(tLo, t), tHi = std::max(tHi, t);
    s[j] = static_cast<float>(across.dot(q - d.centroid.head<2>()));
  }
  d.extentAlong = tHi - tLo;
  const double sLo = count > 1 ? quantile(s, 0.02) : 0.0, sHi = count > 1 ? quantile(s, 0.98) : 0.0;
  d.extentAcross = sHi - sLo;

  // Footprint cells.
  std::int64_t ixLo = g.nx, ixHi = -1, iyLo = g.ny, iyHi = -1;
  for (std::size_t j = 0; j < count; ++j) {
    const auto k = static_cast<std::int64_t>(g.cellOf(p.x[members[j]], p.y[members[j]]));
    const std::int64_t ix = k % g.nx, iy = k / g.nx;
    ixLo = std::min(ixLo, ix), ixHi = std::max(ixHi, ix), iyLo = std::min(iyLo, iy),
    iyHi = std::max(iyHi, iy);
  }
  Footprint f;
  f.ix0 = ixLo, f.iy0 = iyLo;
  f.w = static_cast<int>(ixHi - ixLo + 1), f.h = static_cast<int>(iyHi - iyLo + 1);
  f.occupied.assign(std::size_t(f.w) * f.h, 0);
  for (std::size_t j = 0; j < count; ++j) {
    const auto k = static_cast<std::int64_t>(g.cellOf(p.x[members[j]], p.y[members[j]]));
    f.occupied[std::size_t(k / g.nx - iyLo) * f.w + std::size_t(k % g.nx - ixLo)] = 1;
  }
  // Cells with no point at all between two of the footprint's (left and right, or below and
  // above) are the footprint's too: where the point spacing is near the cell, whole rows of cells
  // fall between the points, and the outline would break up into cell-sized rings.
  const auto emptyCell = [&](int x, int y) {
    return std::isnan(g.mean[std::size_t((f.iy0 + y) * g.nx + f.ix0 + x)]);
  };
  std::vector<std::uint8_t> bridged(f.occupied.size(), 0);
  for (int y = 0; y < f.h; ++y)
    for (int x = 0; x < f.w; ++x)
      bridged[std::size_t(y) * f.w + x] =
          !f.at(x, y) && emptyCell(x, y) &&
          ((f.at(x - 1, y) && f.at(x + 1, y)) || (f.at(x, y - 1) && f.at(x, y + 1)));
  for (std::size_t k = 0; k < bridged.size(); ++k) f.occupied[k] |= bridged[k];
  const double cellArea = g.cell * g.cell;
  const double bin = P.rut.continuityBin;
  const auto bins = static_cast<std::size_t>(std::floor(d.extentAlong / bin)) + 1;
  std::vector<double> binArea(bins, 0.0);
  double volume = 0, maxDepth = 0, maxCellDepth = 0;
  std::size_t cells = 0, measured = 0; // footprint cells; those with points
  // The transverse shape: depth summed over the middle and the outer thirds of the width.
  const double centreAcross = across.dot(d.centroid.head<2>());
  const double third = (sHi - sLo) / 3;
  double middleDepth = 0, outerDepth = 0;
  std::size_t middleCells = 0, outerCells = 0;
  for (int y = 0; y < f.h; ++y)
    for (int x = 0; x < f.w; ++x) {
      if (!f.at(x, y)) continue;
      const std::size_t k = std::size_t((f.iy0 + y) * g.nx + f.ix0 + x);
      ++cells;
      const double depth = g.mean[k];
      if (!std::isnan(depth)) { // a bridged empty cell counts for the area only
        ++measured;
        volume += cellArea * std::max(0.0, depth);
        maxDepth = std::max(maxDepth, double(g.filtered[k]));
        maxCellDepth = std::max(maxCellDepth, depth);
      }
      const Eigen::Vector2d c = g.corner(double(f.ix0 + x) + 0.5, double(f.iy0 + y) + 0.5);
      const double t = d.axis.dot(c);
      const auto b = static_cast<std::size_t>(std::clamp((t - tLo) / bin, 0.0, double(bins - 1)));
      binArea[b] += cellArea;
      const double a = across.dot(c) - centreAcross;
      if (a >= sLo + third && a <= sHi - third) {
        middleDepth += std::max(0.0, depth), ++middleCells;
      } else {
        outerDepth += std::max(0.0, depth), ++outerCells;
      }
    }
  d.bowl = middleCells && outerDepth > 0
               ? (middleDepth / double(middleCells)) / (outerDepth / double(outerCells))
               : std::numeric_limits<double>::infinity();
  d.area = static_cast<double>(cells) * cellArea;
  // Bridged cells take the mean depth of the measured ones.
  d.volume = measured ? volume * static_cast<double>(cells) / static_cast<double>(measured) : 0.0;
  d.maxDepth = maxDepth;
  d.maxCellDepth = maxCellDepth;
  d.meanDepth = d.area > 0 ? d.volume / d.area : 0.0;

  // Continuity: the longest run of bins narrower than the rut width, between wide-enough bins.
  {
    std::size_t first = bins, last = 0;
    for (std::size_t b = 0; b < bins; ++b)
      if (binArea[b] / bin >= P.rut.minWidth) first = std::min(first, b), last = b;
    if (first == bins) {
      d.maxGap = d.extentAlong;
    } else {
      std::size_t run = 0, longest = 0;
      for (std::size_t b = first; b <= last; ++b) {
        run = binArea[b] / bin < P.rut.minWidth ? run + 1 : 0;
        longest = std::max(longest, run);
      }
      d.maxGap = static_cast<double>(longest) * bin;
    }
  }

  // Outline, diameter, caliper width.
  const std::vector<Ring> rings = traceOutline(f, g);
  std::vector<Eigen::Vector2d> outer;
  const Ring* largest = nullptr;
  for (const Ring& r : rings)
    if (r.area > 0) {
      // Measured on the simplified ring: the cell staircase, even through its edge midpoints, is
      // ≈ 6 % longer than the smooth outline it samples (a disc: 4–8 % by orientation).
      std::vector<Eigen::Vector2d> simple = simplifyRing(r.points, P.outlineTolerance);
      for (std::size_t i = 0; i < simple.size(); ++i)
        d.perimeter += (simple[(i + 1) % simple.size()] - simple[i]).norm();
      outer.insert(outer.end(), r.points.begin(), r.points.end());
      if (!largest || r.area > largest->area) {
        largest = &r;
        d.polygon = std::move(simple);
      }
    } else {
      d.holes -= r.area;
    }
  const auto [diameter, caliper] = diameterAndCaliper(convexHull(outer));
  d.diameter = diameter;
  d.caliperWidth = caliper;
  d.elongation = caliper > 0 ? diameter / caliper : std::numeric_limits<double>::infinity();

  // The filter (§2.3): a rut first, else the cluster's own class, else noise.
  const RutFilter& R = P.rut;
  const PotholeFilter& H = P.pothole;
  const CrackFilter& C = P.crack;
  const double fill = d.maxDepth > 0 ? d.meanDepth / d.maxDepth : 0.0;
  const double crackWidth = d.perimeter > 0 ? 2 * d.area / d.perimeter : 0.0;
  const double crackLength = d.perimeter / 2;
  const double crackFill = d.maxCellDepth > 0 ? d.meanDepth / d.maxCellDepth : 0.0; // of its own max depth
  const bool rutShaped = d.extentAcross >= R.minWidth && d.extentAcross <= R.maxWidth &&
                         d.maxDepth >= R.minDepth && d.maxGap <= R.maxGap && fill >= R.minFill;
  const bool elongated = d.extentAlong >= R.minLength && d.extentAlong >= R.minElongation * d.extentAcross;
  if (rutShaped && !elongated) { // the span is looked at only where it decides (a scan of the raster)
    const double centre = across.dot(d.centroid.head<2>());
    d.sectionSpan = spanAt(g, d.axis, across, centre + sLo, centre + sHi);
  }
  // Long only because the section is short, a cluster must also look like a rut across: a bowl.
  const bool spans = d.extentAlong >= R.minSpan * d.sectionSpan && d.bowl >= R.minBowl;
  if (rutShaped && (elongated || spans)) {
    d.cls = DistressClass::Rut;
    d.length = d.extentAlong;
    d.width = d.length > 0 ? d.area / d.length : 0.0;
  } else if (d.diameter >= H.minDiameter && d.diameter <= H.maxDiameter && d.maxDepth >= H.minDepth &&
             d.elongation <= H.maxElongation && fill >= H.minFill && d.holes <= H.maxHoles * d.area) {
    d.cls = DistressClass::Pothole;
    d.length = d.diameter;
    d.width = d.caliperWidth;
  } else if (crackWidth <= C.maxWidth && crackLength >= C.minLength &&
             crackLength >= C.minElongation * crackWidth && d.holes <= C.maxHoles * d.area &&
             crackFill >= C.minFill) {
    d.cls = DistressClass::Crack;
    d.length = crackLength;
    d.width = crackWidth;
    d.maxDepth = d.maxCellDepth; // narrower than the median filter, which would flatten it
  } else {
    d.cls = DistressClass::Intact;
    d.length = d.extentAlong;
    d.width = d.extentAcross;
  }
  return d;
}

void check(const PointCloud& cloud, const RutParams& p) {
  if (!(p.cell > 0) || !std::isfinite(p.cell)) fail("cell must be positive");
  if (p.smoothing < 0 || p.smoothing > 16) fail("smoothing must be between 0 and 16 cells");
  if (!(p.strongDepth >= 0)) fail("strongDepth must be non-negative");
  if (p.dbscanSample < 2) fail("dbscanSample must be at least 2");
  if (p.fallbackMinPts < 1) fail("fallbackMinPts must be at least 1");
  if (p.laneAxis && (!(p.laneAxis->norm() > 0) || !p.laneAxis->allFinite()))
    fail("laneAxis must be a non-zero direction");
  if (!(p.rut.continuityBin > 0)) fail("rut.continuityBin must be positive");
  if (!(p.outlineTolerance >= 0)) fail("outlineTolerance must be non-negative");
  if (cloud.y.size() != cloud.size() || cloud.z.size() != cloud.size())
    fail("x, y and z have different lengths");
  if (cloud.size() >= std::numeric_limits<std::uint32_t>::max()) fail("more points than 32-bit indices hold");
}

} // namespace

RutSegmentation segmentRuts(const PointCloud& cloud, const RutParams& params) {
  const auto started = Clock::now();
  check(cloud, params);
  const PointsView points = pointsView(cloud);
  const std::size_t n = points.size();
  RutSegmentation out;
  out.pointClass.assign(n, DistressClass::Intact);
  out.pointDistress.assign(n, 0);

  // 1. Reference surface and depths (§2.3.1).
  auto t = Clock::now();
  out.reference = fitReferenceSurface(points, params.reference);
  out.timings.reference = seconds(t);

  // Candidates: deeper than candidateDepth on the filtered raster (or deep in their own cell).
  t = Clock::now();
  const DepthGrid grid = depthGrid(points, out.reference.depth, params.cell, params.smoothing);
  std::vector<std::uint8_t> candidateCell(grid.cells());
  const float threshold = static_cast<float>(params.reference.candidateDepth);
  const float strong = static_cast<float>(params.strongDepth);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, grid.cells(), 16384), [&](const auto& r) {
    for (std::size_t k = r.begin(); k != r.end(); ++k)
      candidateCell[k] = grid.filtered[k] > threshold || grid.mean[k] > strong;
  });
  // The candidates in input order: counted per block, then written from each block's offset.
  constexpr std::size_t kBlock = 65536;
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<std::size_t> offset(blocks + 1, 0);
  tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
    for (std::size_t i = b * kBlock; i < std::min(n, (b + 1) * kBlock); ++i)
      offset[b + 1] += candidateCell[grid.cellOf(points.x[i], points.y[i])];
  });
  for (std::size_t b = 0; b < blocks; ++b) offset[b + 1] += offset[b];
  const std::size_t nc = offset[blocks];
  out.candidates = nc;
  std::vector<std::uint32_t> candidates(nc);
  std::vector<double> cx(nc), cy(nc);
  tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
    std::size_t j = offset[b];
    for (std::size_t i = b * kBlock; i < std::min(n, (b + 1) * kBlock); ++i)
      if (candidateCell[grid.cellOf(points.x[i], points.y[i])]) {
        candidates[j] = static_cast<std::uint32_t>(i);
        cx[j] = points.x[i];
        cy[j] = points.y[i];
        ++j;
      }
  });
  const PointsView candidateView{cx, cy, {}};
  out.timings.candidates = seconds(t);

  // 2. DBSCAN on the candidates' footprint (§2.3.2).
  t = Clock::now();
  Clusters clusters;
  if (nc > 0) {
    if (params.dbscan) {
      out.dbscan = *params.dbscan;
    } else {
      // A seeded sample without replacement, in input order.
      std::vector<std::uint32_t> pick(nc);
      std::iota(pick.begin(), pick.end(), 0u);
      const std::size_t m = std::min(params.dbscanSample, nc);
      if (m < nc) {
        std::mt19937_64 rng(params.seed);
        for (std::size_t j = 0; j < m; ++j) std::swap(pick[j], pick[j + rng() % (nc - j)]);
        pick.resize(m);
        std::sort(pick.begin(), pick.end());
      }
      std::vector<double> sx(m), sy(m);
      for (std::size_t j = 0; j < m; ++j) sx[j] = cx[pick[j]], sy[j] = cy[pick[j]];
      const PointsView sample{sx, sy, {}};
      // The sample is the candidates at m / nc of their density: the same expected neighbour count
      // at Eps·√(m / nc) on all of them.
      const double scale = std::sqrt(static_cast<double>(m) / static_cast<double>(nc));
      out.dbscanChoice = chooseDbscanParams(sample, params.dbscanSearch);
      if (out.dbscanChoice.found()) {
        out.dbscan = {out.dbscanChoice.best.eps * scale, out.dbscanChoice.best.minPts};
        out.silhouette = out.dbscanChoice.silhouette;
      } else {
        const EpsSuggestion e = suggestEps(sample, EpsParams{.minPts = params.fallbackMinPts});
        out.dbscan = {e.densityEps * scale, params.fallbackMinPts};
      }
    }
    out.timings.choice = seconds(t);
    t = Clock::now();
    if (std::isfinite(out.dbscan.eps) && out.dbscan.eps > 0)
      clusters = dbscan(candidateView, out.dbscan);
    else
      clusters.labels.assign(nc, kNoise);
  }
  out.clusters = clusters.count;
  out.timings.dbscan = seconds(t);

  // 3–4. Measure, filter and label.
  t = Clock::now();
  const auto k = static_cast<std::size_t>(clusters.count);
  std::vector<std::uint32_t> start(k + 1, 0), members(nc);
  for (std::size_t j = 0; j < nc; ++j)
    if (clusters.labels[j] >= 0) ++start[static_cast<std::size_t>(clusters.labels[j]) + 1];
  for (std::size_t c = 0; c < k; ++c) start[c + 1] += start[c];
  {
    std::vector<std::uint32_t> next(start.begin(), start.end() - 1);
    for (std::size_t j = 0; j < nc; ++j)
      if (clusters.labels[j] >= 0)
        members[next[static_cast<std::size_t>(clusters.labels[j])]++] = candidates[j];
  }
  const ClusterInput input{points, grid, params};
  std::vector<Distress> measured(k);
  tbb::parallel_for(std::size_t{0}, k, [&](std::size_t c) {
    measured[c] = measure(input, members.data() + start[c], start[c + 1] - start[c], static_cast<int>(c));
  });
  int id = 0;
  for (std::size_t c = 0; c < k; ++c) {
    Distress& d = measured[c];
    if (d.cls == DistressClass::Intact) {
      out.rejected.push_back(std::move(d));
      continue;
    }
    d.id = ++id;
    for (std::uint32_t s = start[c]; s != start[c + 1]; ++s) {
      out.pointClass[members[s]] = d.cls;
      out.pointDistress[members[s]] = d.id;
    }
    out.distresses.push_back(std::move(d));
  }
  out.timings.measure = seconds(t);
  out.timings.total = seconds(started);
  return out;
}

} // namespace pave
