// Voxel grid, convex hull and the alpha-shape (concave) hull.
#include "pave/surface.hpp"

#include "core/outline.hpp"

#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace pave {

namespace {

double cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

struct Keyed {
  std::uint64_t key;
  std::uint32_t index;
  bool operator<(const Keyed& o) const { return key < o.key || (key == o.key && index < o.index); }
};

// Points (those with keep[i]) sorted by their voxel (ix, iy, iz) of side `cell`.
std::vector<Keyed> sortedByVoxel(const PointCloud& cloud, double cell, std::span<const std::uint8_t> keep) {
  if (!(cell > 0) || !std::isfinite(cell)) throw Error("voxel", {}, {}, "voxel size must be positive");
  const Bounds b = bounds(cloud);
  const Eigen::Vector3d lo = b.min - cloud.origin;
  const Eigen::Vector3d span = (b.max - b.min) / cell;
  if (!(span.maxCoeff() < 2e6))
    throw Error("voxel", {}, {}, "the cloud spans more than 2 million voxels on an axis");
  std::vector<Keyed> v;
  v.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!keep.empty() && !keep[i]) continue;
    const auto ix = static_cast<std::uint64_t>((cloud.x[i] - lo.x()) / cell);
    const auto iy = static_cast<std::uint64_t>((cloud.y[i] - lo.y()) / cell);
    const auto iz = static_cast<std::uint64_t>((cloud.z[i] - lo.z()) / cell);
    v.push_back({(ix << 42) | (iy << 21) | iz, static_cast<std::uint32_t>(i)});
  }
  tbb::parallel_sort(v.begin(), v.end());
  return v;
}

} // namespace

Voxels voxelGrid(const PointCloud& cloud, double cell, std::span<const std::uint8_t> keep) {
  const std::vector<Keyed> v = sortedByVoxel(cloud, cell, keep);
  Voxels out;
  out.voxelOf.assign(cloud.size(), std::numeric_limits<std::uint32_t>::max());
  for (std::size_t s = 0; s < v.size();) {
    std::size_t e = s;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    const auto id = static_cast<std::uint32_t>(out.count.size());
    for (; e < v.size() && v[e].key == v[s].key; ++e) {
      sum += cloud.local(v[e].index);
      out.voxelOf[v[e].index] = id;
    }
    const Eigen::Vector3d c = sum / static_cast<double>(e - s);
    std::uint32_t nearest = v[s].index;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t k = s; k < e; ++k) {
      const double d = (cloud.local(v[k].index) - c).squaredNorm();
      if (d < best) best = d, nearest = v[k].index;
    }
    out.x.push_back(c.x());
    out.y.push_back(c.y());
    out.z.push_back(c.z());
    out.count.push_back(static_cast<std::uint32_t>(e - s));
    out.nearest.push_back(nearest);
    s = e;
  }
  return out;
}

std::vector<std::uint32_t> resampleIndices(const PointCloud& cloud, double cell) {
  std::vector<std::uint32_t> idx = voxelGrid(cloud, cell).nearest;
  std::sort(idx.begin(), idx.end());
  return idx;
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

std::vector<std::vector<Eigen::Vector2d>> alphaShape(std::span<const Eigen::Vector2d> points,
                                                     const AlphaShapeParams& p) {
  std::vector<std::vector<Eigen::Vector2d>> rings;
  if (points.empty()) return rings;
  if (!(p.alpha > 0)) throw Error("hull", {}, {}, "alpha must be positive");
  const double cell = p.cell > 0 ? p.cell : p.alpha / 4;
  const int r = std::max(1, static_cast<int>(std::lround(p.alpha / cell)));
  Eigen::AlignedBox2d box;
  for (const auto& q : points) box.extend(q);
  const int pad = 2 * r + 2;
  const auto W = static_cast<std::int64_t>(std::floor(box.sizes().x() / cell)) + 1 + 2 * pad;
  const auto H = static_cast<std::int64_t>(std::floor(box.sizes().y() / cell)) + 1 + 2 * pad;
  if (W * H > 200'000'000) throw Error("hull", {}, {}, "alpha shape raster too large: use a larger cell");
  const double x0 = box.min().x() - pad * cell, y0 = box.min().y() - pad * cell;
  std::vector<std::uint8_t> seed(static_cast<std::size_t>(W * H), 0), grown(seed.size(), 0),
      closed(seed.size(), 0);
  const auto at = [W](std::int64_t i, std::int64_t j) { return static_cast<std::size_t>(j * W + i); };
  for (const auto& q : points)
    seed[at(static_cast<std::int64_t>((q.x() - x0) / cell), static_cast<std::int64_t>((q.y() - y0) / cell))] =
        1;
  // The erosion's disc is the open one: on a raster, the union of closed discs around points a few
  // cells apart is scalloped by a cell, which the closed disc would carve into the outline.
  std::vector<std::pair<int, int>> disc, erosion;
  for (int dj = -r; dj <= r; ++dj)
    for (int di = -r; di <= r; ++di) {
      if (di * di + dj * dj <= r * r) disc.emplace_back(di, dj);
      if (di * di + dj * dj < r * r) erosion.emplace_back(di, dj);
    }
  for (std::int64_t j = 0; j < H; ++j)
    for (std::int64_t i = 0; i < W; ++i)
      if (seed[at(i, j)])
        for (auto [di, dj] : disc) grown[at(i + di, j + dj)] = 1;
  for (std::int64_t j = r; j < H - r; ++j)
    for (std::int64_t i = r; i < W - r; ++i) {
      if (!grown[at(i, j)]) continue;
      bool all = true;
      for (auto [di, dj] : erosion)
        if (!grown[at(i + di, j + dj)]) {
          all = false;
          break;
        }
      closed[at(i, j)] = all ? 1 : 0;
    }
  // The outer rings of the closed region (holes left out), largest first, in metres.
  std::vector<detail::CellRing> traced = detail::traceCellBoundary(closed, W, H);
  std::erase_if(traced, [](const detail::CellRing& ring) { return !(ring.area > 0); });
  std::stable_sort(traced.begin(), traced.end(),
                   [](const auto& a, const auto& b) { return a.area > b.area; });
  for (detail::CellRing& ring : traced) {
    for (Eigen::Vector2d& q : ring.points) q = Eigen::Vector2d(x0 + q.x() * cell, y0 + q.y() * cell);
    rings.push_back(std::move(ring.points));
  }
  return rings;
}

} // namespace pave
