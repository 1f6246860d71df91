// The depth raster of a road below its reference surface, and the intact surface's noise and
// texture measured on it (see segment.hpp).
#include "pave/segment.hpp"

#include "core/cell_grid.hpp"
#include "pave/geometry.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace pave {

namespace {

[[noreturn]] void fail(const std::string& message) { throw Error("depth raster", {}, {}, message); }

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Cells beyond this are refused (≈ 1.2 GB of raster); a larger cloud is tiled first.
constexpr double kMaxCells = 4e8;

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

// Robust σ (MAD · 1.4826) and the median of the values (reordered).
std::pair<double, double> spread(std::vector<float>& v) {
  if (v.empty()) return {0.0, 0.0};
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  const float median = *mid;
  std::vector<float> dev(v.size());
  for (std::size_t k = 0; k < v.size(); ++k) dev[k] = std::abs(v[k] - median);
  const auto dmid = dev.begin() + static_cast<std::ptrdiff_t>(dev.size() / 2);
  std::nth_element(dev.begin(), dmid, dev.end());
  return {1.4826 * *dmid, median};
}

} // namespace

std::uint32_t DepthRaster::cellAt(double x, double y) const {
  const Eigen::Vector2d q(x, y);
  const auto i = static_cast<std::int64_t>(std::floor((across.dot(q) - a0) / cell));
  const auto j = static_cast<std::int64_t>(std::floor((along.dot(q) - b0) / cell));
  if (i < 0 || j < 0 || i >= cols || j >= rows) return DepthRaster::kNoCell;
  return static_cast<std::uint32_t>(j * cols + i);
}

namespace {

constexpr std::uint32_t kNoCell = DepthRaster::kNoCell;

void check(std::size_t n, std::span<const float> depth, std::span<const std::uint8_t> use,
           const DepthRasterParams& params) {
  if (depth.size() != n || (!use.empty() && use.size() != n)) fail("depths or flags of another length");
  if (!(params.cell > 0) || !std::isfinite(params.cell)) fail("the cell must be positive");
  if (params.filterRadius < 0 || params.filterRadius > 16) fail("the filter radius must be 0–16 cells");
  if (n >= DepthRaster::kNoCell) fail("more points than 32-bit indices hold");
}

// The raster's frame turned to the road, and its cells over the box of the used points in it;
// false when no point is used.
bool placeCells(DepthRaster& g, const PointsView& p, std::span<const std::uint8_t> use,
                const DepthRasterParams& params) {
  g.cell = params.cell;
  g.along = params.along.value_or(Eigen::Vector2d::UnitY()).normalized();
  if (!g.along.allFinite()) fail("the along direction must be non-zero");
  g.across = Eigen::Vector2d(g.along.y(), -g.along.x());
  struct Box {
    double a0 = std::numeric_limits<double>::infinity(), b0 = a0, a1 = -a0, b1 = -a0;
  };
  const Box box = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, p.size(), 65536), Box{},
      [&](const tbb::blocked_range<std::size_t>& r, Box b) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          if (!use.empty() && !use[i]) continue;
          const Eigen::Vector2d q(p.x[i], p.y[i]);
          const double a = g.across.dot(q), c = g.along.dot(q);
          b.a0 = std::min(b.a0, a), b.a1 = std::max(b.a1, a), b.b0 = std::min(b.b0, c),
          b.b1 = std::max(b.b1, c);
        }
        return b;
      },
      [](Box a, const Box& b) {
        a.a0 = std::min(a.a0, b.a0), a.a1 = std::max(a.a1, b.a1);
        a.b0 = std::min(a.b0, b.b0), a.b1 = std::max(a.b1, b.b1);
        return a;
      });
  g.cellOf.assign(p.size(), kNoCell);
  if (!(box.a0 <= box.a1)) return false;
  g.a0 = box.a0, g.b0 = box.b0;
  g.cols = static_cast<std::int64_t>(std::floor((box.a1 - box.a0) / g.cell)) + 1;
  g.rows = static_cast<std::int64_t>(std::floor((box.b1 - box.b0) / g.cell)) + 1;
  if (static_cast<double>(g.cols) * static_cast<double>(g.rows) > kMaxCells)
    fail("the depth raster would have " + std::to_string(g.cols) + " x " + std::to_string(g.rows) +
         " cells of " + std::to_string(g.cell) + " m: choose a larger cell or tile the cloud");
  return true;
}

// Cells of the used points; every point marks its cell occupied (the cloud is there).
std::vector<std::uint8_t> assignCells(DepthRaster& g, const PointsView& p,
                                      std::span<const std::uint8_t> use) {
  const std::size_t n = p.size();
  std::vector<std::uint8_t> occupied(static_cast<std::size_t>(g.cols * g.rows), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 65536), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const std::uint32_t k = g.cellAt(p.x[i], p.y[i]);
      if (k == kNoCell) continue;
      if (use.empty() || use[i]) g.cellOf[i] = k;
    }
  });
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t k = g.cellOf[i] != kNoCell ? g.cellOf[i] : g.cellAt(p.x[i], p.y[i]);
    if (k != kNoCell) occupied[k] = 1;
  }
  return occupied;
}

// The used points by cell (a counting sort, input order within a cell) and the cell means.
void cellMeans(DepthRaster& g, std::span<const float> depth) {
  const std::size_t n = g.cellOf.size(), cells = static_cast<std::size_t>(g.cols * g.rows);
  g.cellStart.assign(cells + 1, 0);
  for (std::size_t i = 0; i < n; ++i)
    if (g.cellOf[i] != kNoCell) ++g.cellStart[g.cellOf[i] + 1];
  for (std::size_t k = 0; k < cells; ++k) g.cellStart[k + 1] += g.cellStart[k];
  g.order.resize(g.cellStart.back());
  {
    std::vector<std::uint32_t> at(g.cellStart.begin(), g.cellStart.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      if (g.cellOf[i] != kNoCell) g.order[at[g.cellOf[i]]++] = static_cast<std::uint32_t>(i);
  }
  g.mean.assign(cells, kNaN);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cells, 8192), [&](const auto& r) {
    for (std::size_t k = r.begin(); k != r.end(); ++k) {
      const std::uint32_t s = g.cellStart[k], e = g.cellStart[k + 1];
      if (s == e) continue;
      double sum = 0;
      for (std::uint32_t t = s; t != e; ++t) sum += depth[g.order[t]];
      g.mean[k] = static_cast<float>(sum / (e - s));
    }
  });
}

// The median filter of the means over the non-empty cells of each (2·radius + 1)² window.
void medianFilter(DepthRaster& g, int radius) {
  if (radius == 0) {
    g.filtered = g.mean;
    return;
  }
  g.filtered.assign(g.cells(), kNaN);
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, g.rows, 16), [&](const auto& r) {
    std::vector<float> window(static_cast<std::size_t>((2 * radius + 1) * (2 * radius + 1)));
    for (std::int64_t j = r.begin(); j != r.end(); ++j)
      for (std::int64_t i = 0; i < g.cols; ++i) {
        const std::size_t k = g.index(i, j);
        if (std::isnan(g.mean[k])) continue;
        std::size_t m = 0;
        for (std::int64_t b = std::max<std::int64_t>(j - radius, 0); b <= std::min(j + radius, g.rows - 1);
             ++b)
          for (std::int64_t a = std::max<std::int64_t>(i - radius, 0); a <= std::min(i + radius, g.cols - 1);
               ++a) {
            const float v = g.mean[g.index(a, b)];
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
}

// The scan's field of view: the convex hull of the first and last occupied cell of every row.
std::vector<Eigen::Vector2d> fieldOfView(const DepthRaster& g, const std::vector<std::uint8_t>& occupied) {
  std::vector<Eigen::Vector2d> ends;
  for (std::int64_t j = 0; j < g.rows; ++j) {
    std::int64_t lo = 0, hi = g.cols - 1;
    while (lo < g.cols && !occupied[g.index(lo, j)]) ++lo;
    if (lo == g.cols) continue;
    while (!occupied[g.index(hi, j)]) --hi;
    ends.emplace_back(static_cast<double>(lo), static_cast<double>(j));
    ends.emplace_back(static_cast<double>(hi), static_cast<double>(j));
  }
  return convexHull(std::move(ends));
}

// Outside the cloud: the empty cells that reach the raster's edge through empty cells (a flood
// fill, 4-connected) after a morphological closing of the occupied cells by borderClosing (on a
// raster padded by that much, so that the raster's edge is outside): empty cells enclosed by the
// cloud, or in a bay of its border narrower than twice the closing (a pothole's dark floor where
// it meets the frame's edge), are holes in it, not outside it.
std::vector<std::uint8_t> exteriorCells(const DepthRaster& g, const std::vector<std::uint8_t>& occupied,
                                        double borderClosing) {
  const auto pad = static_cast<std::int64_t>(std::ceil(std::max(0.0, borderClosing) / g.cell));
  if (pad == 0) return detail::floodFromEdge(g.cols, g.rows, [&](std::size_t k) { return occupied[k] != 0; });
  const std::int64_t W = g.cols + 2 * pad + 2, H = g.rows + 2 * pad + 2;
  const auto padded = [&](std::int64_t i, std::int64_t j) {
    return static_cast<std::size_t>((j + pad + 1) * W + i + pad + 1);
  };
  const auto reach = static_cast<float>(borderClosing / g.cell);
  std::vector<float> dist(static_cast<std::size_t>(W * H), std::numeric_limits<float>::infinity());
  for (std::int64_t j = 0; j < g.rows; ++j)
    for (std::int64_t i = 0; i < g.cols; ++i)
      if (occupied[g.index(i, j)]) dist[padded(i, j)] = 0;
  detail::chamferDistances(W, H, dist); // dilation: within the radius of a point
  const std::vector<std::uint8_t> outside =
      detail::floodFromEdge(W, H, [&](std::size_t q) { return dist[q] <= reach; });
  for (std::size_t q = 0; q < dist.size(); ++q)
    dist[q] = outside[q] ? 0.0f : std::numeric_limits<float>::infinity();
  detail::chamferDistances(W, H, dist); // erosion: within the radius of the dilation's outside
  std::vector<std::uint8_t> exterior(occupied.size(), 0);
  for (std::int64_t j = 0; j < g.rows; ++j)
    for (std::int64_t i = 0; i < g.cols; ++i) {
      const std::size_t k = g.index(i, j);
      exterior[k] = !occupied[k] && dist[padded(i, j)] <= reach;
    }
  return exterior;
}

} // namespace

DepthRaster depthRaster(const PointsView& p, std::span<const float> depth, std::span<const std::uint8_t> use,
                        const DepthRasterParams& params) {
  check(p.size(), depth, use, params);
  DepthRaster g;
  if (!placeCells(g, p, use, params)) return g; // no point used
  const std::vector<std::uint8_t> occupied = assignCells(g, p, use);
  cellMeans(g, depth);
  medianFilter(g, params.filterRadius);
  g.empty.resize(occupied.size());
  for (std::size_t k = 0; k < occupied.size(); ++k) g.empty[k] = !occupied[k];
  g.hull = fieldOfView(g, occupied);
  g.exterior = exteriorCells(g, occupied, params.borderClosing);
  return g;
}

SurfaceNoise estimateNoise(const PointsView& p, std::span<const float> depth, const DepthRaster& g,
                           double band) {
  SurfaceNoise out;
  std::vector<float> filtered, mean;
  std::vector<std::uint8_t> intact(g.cells(), 0);
  for (std::size_t k = 0; k < g.cells(); ++k)
    if (!std::isnan(g.mean[k]) && std::abs(g.mean[k]) <= band) {
      intact[k] = 1;
      mean.push_back(g.mean[k]);
      if (!std::isnan(g.filtered[k])) filtered.push_back(g.filtered[k]);
    }
  out.cellSigma = spread(filtered).first;
  out.meanSigma = spread(mean).first;
  out.intactCells = mean.size();
  // Points on the intact cells, at most about 250 000, evenly strided (the σ of a robust σ from m
  // points is about 1.1 / √m of it: 0.2 %).
  std::vector<float> d;
  const std::size_t step = std::max<std::size_t>(1, p.size() / 250000);
  for (std::size_t i = 0; i < p.size(); i += step)
    if (g.cellOf[i] != DepthRaster::kNoCell && intact[g.cellOf[i]]) d.push_back(depth[i]);
  const auto [sigma, median] = spread(d);
  out.pointSigma = sigma;
  if (!d.empty()) {
    const auto q = d.begin() + static_cast<std::ptrdiff_t>(0.99 * static_cast<double>(d.size() - 1));
    std::nth_element(d.begin(), q, d.end());
    out.textureDepth = std::max(0.0, static_cast<double>(*q - median));
  }
  return out;
}

} // namespace pave
