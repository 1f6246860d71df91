// The robust local surface (height normalisation) and the road extraction of UAV paper §3.2.
#include "pave/geometry.hpp"
#include "pave/surface.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <queue>
#include <string>

namespace pave {

namespace {

[[noreturn]] void fail(const std::string& message) { throw Error("road", {}, {}, message); }

// Bilinear weights of the four tile centres around (x, y), clamped to the grid.
struct Blend {
  int c[4];
  double w[4];
};
Blend blendAt(const LocalSurface& s, double x, double y) {
  const double u = std::clamp((x - s.x0) / s.tile, 0.0, static_cast<double>(s.cols - 1));
  const double v = std::clamp((y - s.y0) / s.tile, 0.0, static_cast<double>(s.rows - 1));
  const int i = std::min(static_cast<int>(u), std::max(s.cols - 2, 0));
  const int j = std::min(static_cast<int>(v), std::max(s.rows - 2, 0));
  const int i1 = std::min(i + 1, s.cols - 1), j1 = std::min(j + 1, s.rows - 1);
  const double fu = u - i, fv = v - j;
  return {{j * s.cols + i, j * s.cols + i1, j1 * s.cols + i, j1 * s.cols + i1},
          {(1 - fu) * (1 - fv), fu * (1 - fv), (1 - fu) * fv, fu * fv}};
}

} // namespace

double LocalSurface::height(double x, double y) const {
  const Blend b = blendAt(*this, x, y);
  double z = 0;
  for (int k = 0; k < 4; ++k) {
    const int t = b.c[k];
    const double cx = x0 + (t % cols) * tile, cy = y0 + (t / cols) * tile;
    const Eigen::Vector3d& p = planes[static_cast<std::size_t>(t)];
    z += b.w[k] * (p[0] + p[1] * (x - cx) + p[2] * (y - cy));
  }
  return z;
}

Eigen::Vector3d LocalSurface::normal(double x, double y) const {
  const Blend b = blendAt(*this, x, y);
  double gx = 0, gy = 0;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d& p = planes[static_cast<std::size_t>(b.c[k])];
    gx += b.w[k] * p[1];
    gy += b.w[k] * p[2];
  }
  return Eigen::Vector3d(-gx, -gy, 1).normalized();
}

namespace {

// The mean height of the used points in each cell of a dense raster over their box.
struct CellMeans {
  Eigen::AlignedBox2d box;
  double cell = 0;           // m, coarser than asked where the raster would be huge
  std::int64_t W = 0, H = 0; // cells along x and y
  std::vector<double> sum;   // m, of the heights
  std::vector<float> count;  // points
};

CellMeans cellMeans(const PointCloud& cloud, std::span<const std::uint8_t> use, double cellSize) {
  CellMeans m;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (use.empty() || use[i]) m.box.extend(Eigen::Vector2d(cloud.x[i], cloud.y[i]));
  if (m.box.isEmpty()) fail("no road points to fit the local surface to");
  const Eigen::AlignedBox2d& box = m.box;
  double cell = cellSize;
  while ((box.sizes().x() / cell + 1) * (box.sizes().y() / cell + 1) > 4e7) cell *= 2;
  m.cell = cell;
  m.W = static_cast<std::int64_t>(box.sizes().x() / cell) + 1;
  m.H = static_cast<std::int64_t>(box.sizes().y() / cell) + 1;
  m.sum.assign(static_cast<std::size_t>(m.W * m.H), 0.0);
  m.count.assign(m.sum.size(), 0.0f);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!use.empty() && !use[i]) continue;
    const auto ci =
        std::min<std::int64_t>(static_cast<std::int64_t>((cloud.x[i] - box.min().x()) / cell), m.W - 1);
    const auto cj =
        std::min<std::int64_t>(static_cast<std::int64_t>((cloud.y[i] - box.min().y()) / cell), m.H - 1);
    const auto k = static_cast<std::size_t>(cj * m.W + ci);
    m.sum[k] += cloud.z[i];
    m.count[k] += 1;
  }
  return m;
}

// Tile t's plane: the bisquare-robust plane of the cell means within the window around its
// centre, weighted by their points, re-expressed about the centre. Nothing with too few cells.
std::optional<Eigen::Vector3d> tilePlane(const CellMeans& m, const LocalSurface& s, std::size_t t,
                                         const LocalSurfaceParams& p) {
  const double cx = s.x0 + static_cast<double>(t % static_cast<std::size_t>(s.cols)) * s.tile;
  const double cy = s.y0 + static_cast<double>(t / static_cast<std::size_t>(s.cols)) * s.tile;
  const auto ci = static_cast<std::int64_t>((cx - m.box.min().x()) / m.cell);
  const auto cj = static_cast<std::int64_t>((cy - m.box.min().y()) / m.cell);
  const auto half = static_cast<std::int64_t>(std::ceil(p.window / 2 / m.cell));
  std::vector<double> xs, ys, zs, ws;
  for (std::int64_t j = std::max<std::int64_t>(cj - half, 0); j <= std::min(cj + half, m.H - 1); ++j)
    for (std::int64_t i = std::max<std::int64_t>(ci - half, 0); i <= std::min(ci + half, m.W - 1); ++i) {
      const auto k = static_cast<std::size_t>(j * m.W + i);
      if (m.count[k] == 0) continue;
      xs.push_back(m.box.min().x() + (static_cast<double>(i) + 0.5) * m.cell);
      ys.push_back(m.box.min().y() + (static_cast<double>(j) + 0.5) * m.cell);
      zs.push_back(m.sum[k] / m.count[k]);
      ws.push_back(m.count[k]);
    }
  if (xs.size() < static_cast<std::size_t>(std::max(p.minCells, 3))) return std::nullopt;
  const RobustPlane rp = fitBisquarePlane(xs, ys, zs, {}, ws);
  if (!rp.valid) return std::nullopt;
  return Eigen::Vector3d(rp.height(cx, cy), rp.coefficients[1], rp.coefficients[2]);
}

// Tiles without a plane take the nearest fitted one's (breadth-first), extrapolated to their centre.
void fillFromNearest(LocalSurface& s, std::vector<std::uint8_t>& have) {
  std::queue<std::size_t> q;
  for (std::size_t t = 0; t < have.size(); ++t)
    if (have[t]) q.push(t);
  if (q.empty()) fail("no tile of the road holds enough points for a local surface");
  while (!q.empty()) {
    const std::size_t t = q.front();
    q.pop();
    const int i = static_cast<int>(t % static_cast<std::size_t>(s.cols)),
              j = static_cast<int>(t / static_cast<std::size_t>(s.cols));
    const int di[4] = {1, -1, 0, 0}, dj[4] = {0, 0, 1, -1};
    for (int k = 0; k < 4; ++k) {
      const int a = i + di[k], b = j + dj[k];
      if (a < 0 || b < 0 || a >= s.cols || b >= s.rows) continue;
      const auto u =
          static_cast<std::size_t>(b) * static_cast<std::size_t>(s.cols) + static_cast<std::size_t>(a);
      if (have[u]) continue;
      const Eigen::Vector3d& pl = s.planes[t];
      s.planes[u] = {pl[0] + pl[1] * di[k] * s.tile + pl[2] * dj[k] * s.tile, pl[1], pl[2]};
      have[u] = 1;
      q.push(u);
    }
  }
}

} // namespace

LocalSurface fitLocalSurface(const PointCloud& cloud, std::span<const std::uint8_t> use,
                             const LocalSurfaceParams& p) {
  if (!(p.tile > 0) || !(p.window >= p.tile) || !(p.cell > 0))
    fail("local surface: tile, window and cell must be positive");
  // Mean height per cell (a dense raster of the box; coarser when it would be huge).
  const CellMeans m = cellMeans(cloud, use, p.cell);
  const Eigen::AlignedBox2d& box = m.box;
  LocalSurface s;
  s.tile = p.tile;
  s.x0 = box.min().x() + p.tile / 2;
  s.y0 = box.min().y() + p.tile / 2;
  s.cols = std::max(1, static_cast<int>(std::ceil(box.sizes().x() / p.tile)));
  s.rows = std::max(1, static_cast<int>(std::ceil(box.sizes().y() / p.tile)));
  const auto tiles = static_cast<std::size_t>(s.cols) * static_cast<std::size_t>(s.rows);
  s.planes.assign(tiles, Eigen::Vector3d::Zero());
  std::vector<std::uint8_t> have(tiles, 0);
  tbb::parallel_for(std::size_t{0}, tiles, [&](std::size_t t) {
    if (const std::optional<Eigen::Vector3d> plane = tilePlane(m, s, t, p)) {
      s.planes[t] = *plane;
      have[t] = 1;
    }
  });
  fillFromNearest(s, have);
  return s;
}

namespace {

// The Euclidean clusters of the low-verticality voxels and the largest by points.
struct LargestCluster {
  Voxels voxels;
  Clusters clusters;
  int best = 0;            // its label
  std::size_t largest = 0; // its voxels
};

LargestCluster largestCluster(const PointCloud& cloud, std::span<const std::uint8_t> low,
                              const RoadExtractionParams& p) {
  LargestCluster out{voxelGrid(cloud, p.voxel, low), {}, 0, 0};
  const Voxels& vox = out.voxels;
  if (vox.count.empty())
    fail("no road: no point has verticality below " + std::to_string(p.maxVerticality) +
         " (no horizontal surface in the cloud)");
  // Euclidean clustering (PCL's, refs. [62, 63]) is DBSCAN with MinPts = 1.
  out.clusters = dbscan(PointsView{vox.x, vox.y, vox.z}, {.eps = p.tolerance, .minPts = 1});
  const Clusters& cl = out.clusters;
  std::vector<std::size_t> pointsOf(static_cast<std::size_t>(cl.count), 0), voxelsOf(pointsOf.size(), 0);
  for (std::size_t v = 0; v < vox.count.size(); ++v)
    pointsOf[cl.labels[v]] += vox.count[v], ++voxelsOf[cl.labels[v]];
  out.best = static_cast<int>(std::max_element(pointsOf.begin(), pointsOf.end()) - pointsOf.begin());
  out.largest = voxelsOf[out.best];
  return out;
}

// The hull of the largest cluster's points: of each voxel's extreme points in x and y.
std::vector<Eigen::Vector2d> clusterHull(const PointCloud& cloud, const LargestCluster& c) {
  std::vector<std::array<std::uint32_t, 4>> extreme(c.voxels.count.size(),
                                                    {UINT32_MAX, UINT32_MAX, UINT32_MAX, UINT32_MAX});
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const std::uint32_t v = c.voxels.voxelOf[i];
    if (v == UINT32_MAX || c.clusters.labels[v] != c.best) continue;
    auto& e = extreme[v];
    const auto u = static_cast<std::uint32_t>(i);
    if (e[0] == UINT32_MAX) e = {u, u, u, u};
    if (cloud.x[i] < cloud.x[e[0]]) e[0] = u;
    if (cloud.x[i] > cloud.x[e[1]]) e[1] = u;
    if (cloud.y[i] < cloud.y[e[2]]) e[2] = u;
    if (cloud.y[i] > cloud.y[e[3]]) e[3] = u;
  }
  std::vector<Eigen::Vector2d> candidates;
  for (const auto& e : extreme)
    if (e[0] != UINT32_MAX)
      for (std::uint32_t i : e) candidates.emplace_back(cloud.x[i], cloud.y[i]);
  return convexHull(std::move(candidates));
}

// Height normalisation (§3.2): the local surface of the low points inside the hull; verticality
// against its normal, and road the points within the grown hull and the height band about it.
void normalisedRoad(RoadExtraction& out, const PointCloud& cloud, std::span<const std::uint8_t> low,
                    const NormalField& normals, const RoadExtractionParams& p) {
  const std::size_t n = cloud.size();
  std::vector<std::uint8_t> use(n, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 8192),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i != r.end(); ++i)
                        use[i] = low[i] && insideConvex(out.hull, {cloud.x[i], cloud.y[i]}) ? 1 : 0;
                    });
  out.surface = fitLocalSurface(cloud, use, p.surface);
  const std::vector<Eigen::Vector2d> grown = offsetConvex(out.hull, p.grow);
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, n, 8192), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          const Eigen::Vector3f& nrm = normals.normal[i];
          const Eigen::Vector3d up = out.surface.normal(cloud.x[i], cloud.y[i]);
          const float v = std::isnan(nrm.x()) ? 1.0f : 1.0f - std::abs(nrm.dot(up.cast<float>()));
          out.verticality[i] = v;
          if (!insideConvex(grown, {cloud.x[i], cloud.y[i]})) continue;
          const double h = cloud.z[i] - out.surface.height(cloud.x[i], cloud.y[i]);
          const bool steepAbove = v >= p.maxVerticality && h > p.steepAbove;
          out.road[i] = h <= p.maxAbove && h >= -p.maxBelow && !steepAbove ? 1 : 0;
        }
      });
}

} // namespace

RoadExtraction extractRoad(const PointCloud& cloud, std::span<const float> V, const NormalField& normals,
                           const RoadExtractionParams& p) {
  const std::size_t n = cloud.size();
  if (V.size() != n || normals.normal.size() != n)
    fail("verticality and normals must have one value per point");
  RoadExtraction out;
  std::vector<std::uint8_t> low(n);
  for (std::size_t i = 0; i < n; ++i) low[i] = V[i] < p.maxVerticality ? 1 : 0;
  const LargestCluster largest = largestCluster(cloud, low, p);
  out.voxels = largest.voxels.count.size();
  out.clusters = largest.clusters.count;
  out.largest = largest.largest;
  out.hull = clusterHull(cloud, largest);
  if (out.hull.size() < 3 || polygonArea(out.hull) < 1.0)
    fail("no road: the largest horizontal surface covers less than 1 m²");
  out.road.assign(n, 0);
  out.verticality.assign(V.begin(), V.end());
  if (p.normalise)
    normalisedRoad(out, cloud, low, normals, p);
  else
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 8192),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t i = r.begin(); i != r.end(); ++i)
                          out.road[i] = insideConvex(out.hull, {cloud.x[i], cloud.y[i]}) ? 1 : 0;
                      });
  for (std::uint8_t r : out.road) out.roadPoints += r;
  return out;
}

} // namespace pave
