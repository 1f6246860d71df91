// Normals by PCA (UAV paper eq. 2) and verticality (eq. 1): k nearest, radius, and grid running sums.
#include "pave/surface.hpp"

#include "core/cloud_tree.hpp"

#include <Eigen/Eigenvalues>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

namespace pave {

namespace {

[[noreturn]] void fail(const std::string& message) { throw Error("normals", {}, {}, message); }

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// The eigenvector of the least eigenvalue of a covariance, n_z ≥ 0.
Eigen::Vector3f leastEigenvector(const Eigen::Matrix3d& c) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  es.computeDirect(c);
  Eigen::Vector3d n = es.eigenvectors().col(0);
  if (!n.allFinite() || n.norm() < 0.5) return Eigen::Vector3f::Constant(kNaN);
  n.normalize();
  if (n.z() < 0) n = -n;
  return n.cast<float>();
}

void summarise(NormalField& f) {
  double sum = 0;
  std::size_t undefined = 0;
  for (std::size_t i = 0; i < f.normal.size(); ++i) {
    sum += f.neighbours[i];
    undefined += std::isnan(f.normal[i].x()) ? 1 : 0;
  }
  f.undefined = undefined;
  f.meanNeighbours = f.normal.empty() ? 0.0 : sum / static_cast<double>(f.normal.size());
}

// Covariance of the indexed points about their centroid.
template <class Index> Eigen::Matrix3d covarianceOf(const PointCloud& c, const Index& idx, std::size_t n) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t j = 0; j < n; ++j) mean += c.local(idx(j));
  mean /= static_cast<double>(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::size_t j = 0; j < n; ++j) {
    const Eigen::Vector3d d = c.local(idx(j)) - mean;
    cov.noalias() += d * d.transpose();
  }
  return cov / static_cast<double>(n);
}

} // namespace

Eigen::Vector3d pcaNormal(std::span<const Eigen::Vector3d> points) {
  if (points.size() < 3) return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) cov.noalias() += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov); // the iterative solver: the oracle's
  Eigen::Vector3d n = es.eigenvectors().col(0).normalized();
  return n.z() < 0 ? Eigen::Vector3d(-n) : n;
}

namespace {

// A search's neighbours of one point, in buffers a task reuses.
struct Neighbours {
  std::vector<std::uint32_t> index;
  std::vector<double> d2;
  std::vector<std::pair<std::uint32_t, double>> hits;
};

// The PCA normal of every point from the neighbours search(tree, query, neighbours) finds in a k-d
// tree of the cloud: it fills neighbours.index and returns how many it found.
template <class Search>
NormalField normalsBy(const PointCloud& cloud, std::size_t grain, const Search& search) {
  NormalField f;
  const std::size_t n = cloud.size();
  f.normal.assign(n, Eigen::Vector3f::Constant(kNaN));
  f.neighbours.assign(n, 0);
  if (n == 0) return f;
  detail::CloudSet set{&cloud};
  detail::CloudTree tree(3, set, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  tree.buildIndex();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      Neighbours nb;
                      for (std::size_t i = r.begin(); i != r.end(); ++i) {
                        const double q[3] = {cloud.x[i], cloud.y[i], cloud.z[i]};
                        const std::size_t found = search(tree, q, nb);
                        f.neighbours[i] = static_cast<std::uint32_t>(found);
                        if (found >= 3)
                          f.normal[i] = leastEigenvector(covarianceOf(
                              cloud, [&](std::size_t j) { return nb.index[j]; }, found));
                      }
                    });
  summarise(f);
  return f;
}

} // namespace

NormalField knnNormals(const PointCloud& cloud, const KnnNormalParams& p) {
  if (p.k < 3) fail("k must be at least 3, got " + std::to_string(p.k));
  const auto k = static_cast<std::size_t>(p.k);
  return normalsBy(cloud, 1024, [k](const detail::CloudTree& tree, const double* q, Neighbours& nb) {
    nb.index.resize(k);
    nb.d2.resize(k);
    return tree.knnSearch(q, k, nb.index.data(), nb.d2.data());
  });
}

NormalField radiusNormals(const PointCloud& cloud, const RadiusNormalParams& p) {
  if (!(p.radius > 0) || !std::isfinite(p.radius))
    fail("radius must be positive, got " + std::to_string(p.radius));
  const double r2 = p.radius * p.radius; // nanoflann's L2 adaptor compares squared distances
  return normalsBy(cloud, 512, [r2](const detail::CloudTree& tree, const double* q, Neighbours& nb) {
    nb.hits.clear();
    const std::size_t found = tree.radiusSearch(q, r2, nb.hits, nanoflann::SearchParams(32, 0, false));
    nb.index.resize(found);
    for (std::size_t j = 0; j < found; ++j) nb.index[j] = nb.hits[j].first;
    return found;
  });
}

namespace {

// The ten covariance terms of a set of points: n, Σx, Σy, Σz, Σxx, Σxy, Σxz, Σyy, Σyz, Σzz.
using Terms = std::array<double, 10>;

inline void addTerms(Terms& t, double x, double y, double z, double sign) {
  t[0] += sign;
  t[1] += sign * x, t[2] += sign * y, t[3] += sign * z;
  t[4] += sign * x * x, t[5] += sign * x * y, t[6] += sign * x * z;
  t[7] += sign * y * y, t[8] += sign * y * z, t[9] += sign * z * z;
}

// A least-squares plane z = a + b x + c y through a sample of the points, in coordinates from `lo`
// (the detrending plane).
Eigen::Vector3d trendPlane(const PointCloud& cloud, const Eigen::Vector3d& lo) {
  const std::size_t n = cloud.size(), step = std::max<std::size_t>(1, n / 100000);
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; i += step) {
    const Eigen::Vector3d r(1, cloud.x[i] - lo.x(), cloud.y[i] - lo.y());
    A.noalias() += r * r.transpose();
    b += r * (cloud.z[i] - lo.z());
  }
  const Eigen::Vector3d s = A.ldlt().solve(b);
  return s.allFinite() ? s : Eigen::Vector3d::Zero();
}

// The cells of gridNormals: squares of side `cell` from the cloud's lower corner `lo`, in
// detrended coordinates: x, y from the grid corner, z from a least-squares plane; p' = A p with
// A = [1 0 0; 0 1 0; −b −c 1], so the covariance is C = A⁻¹ C' A⁻ᵀ.
// (computed on the fly: a copy of the coordinates would double the memory of a 24 M point cloud).
struct CellFrame {
  const PointCloud& cloud;
  double cell = 0;
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();       // local coordinates
  std::int64_t nx = 0, ny = 0;                        // columns, rows
  Eigen::Vector3d trend = Eigen::Vector3d::Zero();    // the plane z = a + b x + c y, from lo
  Eigen::Matrix3d Ainv = Eigen::Matrix3d::Identity(); // A⁻¹

  std::uint32_t colOf(std::size_t i) const {
    return static_cast<std::uint32_t>(
        std::min<std::int64_t>(static_cast<std::int64_t>((cloud.x[i] - lo.x()) / cell), nx - 1));
  }
  std::uint32_t rowOf(std::size_t i) const {
    return static_cast<std::uint32_t>(
        std::min<std::int64_t>(static_cast<std::int64_t>((cloud.y[i] - lo.y()) / cell), ny - 1));
  }
  Eigen::Vector3d detrended(std::size_t i) const {
    const double x = cloud.x[i] - lo.x(), y = cloud.y[i] - lo.y();
    return Eigen::Vector3d(x, y, cloud.z[i] - lo.z() - (trend[0] + trend[1] * x + trend[2] * y));
  }
};

// A window of (2 reach + 1)² cells holds as much area as the disc of the radius.
CellFrame cellFrame(const PointCloud& cloud, const GridNormalParams& p) {
  CellFrame g{cloud};
  g.cell = p.radius * std::sqrt(std::numbers::pi) / (2 * p.reach + 1);
  const Bounds b = bounds(cloud);
  g.lo = b.min - cloud.origin;
  const double spanX = (b.max.x() - b.min.x()) / g.cell, spanY = (b.max.y() - b.min.y()) / g.cell;
  if (!(spanX < 2e9 && spanY < 2e9)) fail("the cloud spans more than 2^31 cells: split it into tiles");
  g.nx = static_cast<std::int64_t>(spanX) + 1, g.ny = static_cast<std::int64_t>(spanY) + 1;
  g.trend = trendPlane(cloud, g.lo);
  g.Ainv(2, 0) = g.trend[1];
  g.Ainv(2, 1) = g.trend[2];
  return g;
}

// Points by row (a stable counting sort): row r is order[rowStart[r] .. rowStart[r + 1]).
struct RowOrder {
  std::vector<std::uint32_t> rowStart, order;
};

RowOrder byRow(const CellFrame& g, std::size_t n) {
  const auto rows = static_cast<std::size_t>(g.ny);
  RowOrder o{std::vector<std::uint32_t>(rows + 1, 0), std::vector<std::uint32_t>(n)};
  for (std::size_t i = 0; i < n; ++i) ++o.rowStart[g.rowOf(i) + 1];
  for (std::size_t r = 0; r < rows; ++r) o.rowStart[r + 1] += o.rowStart[r];
  std::vector<std::uint32_t> at(o.rowStart.begin(), o.rowStart.end() - 1);
  for (std::size_t i = 0; i < n; ++i) o.order[at[g.rowOf(i)]++] = static_cast<std::uint32_t>(i);
  return o;
}

// The normal of a window's m ≥ 3 points from their ten terms (UAV paper eq. 2), back from the
// detrended coordinates.
Eigen::Vector3f windowNormal(const Terms& w, double m, const Eigen::Matrix3d& Ainv) {
  const double mx = w[1] / m, my = w[2] / m, mz = w[3] / m;
  Eigen::Matrix3d C;
  C(0, 0) = w[4] / m - mx * mx, C(0, 1) = w[5] / m - mx * my, C(0, 2) = w[6] / m - mx * mz;
  C(1, 1) = w[7] / m - my * my, C(1, 2) = w[8] / m - my * mz, C(2, 2) = w[9] / m - mz * mz;
  C(1, 0) = C(0, 1), C(2, 0) = C(0, 2), C(2, 1) = C(1, 2);
  return leastEigenvector(Ainv * C * Ainv.transpose());
}

// The normals of the points in rows [r0, r1): a strip of per-column terms over rows r ± R slides
// down a row at a time (2R rows of set-up), and its prefix sums give each cell's window.
void blockNormals(NormalField& f, const CellFrame& g, const RowOrder& o, int R, std::int64_t r0,
                  std::int64_t r1) {
  const auto cols = static_cast<std::size_t>(g.nx);
  const std::int64_t nx = g.nx, ny = g.ny;
  std::vector<Terms> strip(cols, Terms{}), prefix(cols + 1, Terms{});
  std::vector<std::int64_t> stamp(cols, -1);
  std::vector<Eigen::Vector3f> cellNormal(cols);
  std::vector<std::uint32_t> cellCount(cols);
  const auto addRow = [&](std::int64_t r, double sign) {
    if (r < 0 || r >= ny) return;
    for (std::uint32_t s = o.rowStart[r]; s != o.rowStart[r + 1]; ++s) {
      const std::uint32_t i = o.order[s];
      const Eigen::Vector3d q = g.detrended(i);
      addTerms(strip[g.colOf(i)], q.x(), q.y(), q.z(), sign);
    }
  };
  for (std::int64_t r = r0 - R; r < r0 + R; ++r) addRow(r, 1.0);
  for (std::int64_t r = r0; r < r1; ++r) {
    addRow(r + R, 1.0);
    if (r > r0) addRow(r - R - 1, -1.0);
    if (o.rowStart[r] == o.rowStart[r + 1]) continue;
    for (std::size_t c = 0; c < cols; ++c)
      for (int t = 0; t < 10; ++t) prefix[c + 1][t] = prefix[c][t] + strip[c][t];
    for (std::uint32_t s = o.rowStart[r]; s != o.rowStart[r + 1]; ++s) {
      const std::uint32_t i = o.order[s];
      const std::uint32_t c = g.colOf(i);
      if (stamp[c] != r) {
        stamp[c] = r;
        const std::size_t a = static_cast<std::size_t>(std::max<std::int64_t>(std::int64_t{c} - R, 0));
        const std::size_t e =
            static_cast<std::size_t>(std::min<std::int64_t>(std::int64_t{c} + R, nx - 1)) + 1;
        Terms w;
        for (int t = 0; t < 10; ++t) w[t] = prefix[e][t] - prefix[a][t];
        const double m = std::round(w[0]);
        cellCount[c] = static_cast<std::uint32_t>(m);
        if (m < 3)
          cellNormal[c] = Eigen::Vector3f::Constant(kNaN);
        else
          cellNormal[c] = windowNormal(w, m, g.Ainv);
      }
      f.normal[i] = cellNormal[c];
      f.neighbours[i] = cellCount[c];
    }
  }
}

} // namespace

NormalField gridNormals(const PointCloud& cloud, const GridNormalParams& p) {
  if (!(p.radius > 0) || !std::isfinite(p.radius))
    fail("radius must be positive, got " + std::to_string(p.radius));
  if (p.reach < 1) fail("reach must be at least 1 cell, got " + std::to_string(p.reach));
  NormalField f;
  const std::size_t n = cloud.size();
  f.normal.assign(n, Eigen::Vector3f::Constant(kNaN));
  f.neighbours.assign(n, 0);
  if (n == 0) return f;
  if (n >= std::numeric_limits<std::uint32_t>::max()) fail("more points than 32-bit indices hold");
  cloud.validate();
  const CellFrame g = cellFrame(cloud, p);
  const RowOrder o = byRow(g, n);
  // Blocks of rows in parallel; each slides its own strip.
  const auto rows = static_cast<std::size_t>(g.ny);
  const std::size_t block = std::max<std::size_t>(64, 8 * static_cast<std::size_t>(p.reach));
  const std::size_t blocks = (rows + block - 1) / block;
  tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t bk) {
    const std::int64_t r0 = static_cast<std::int64_t>(bk * block);
    blockNormals(f, g, o, p.reach, r0, std::min<std::int64_t>(r0 + static_cast<std::int64_t>(block), g.ny));
  });
  summarise(f);
  return f;
}

std::vector<float> verticality(const NormalField& normals, const Eigen::Vector3f& up) {
  std::vector<float> v(normals.normal.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, v.size(), 16384),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i != r.end(); ++i) {
                        const Eigen::Vector3f& nrm = normals.normal[i];
                        v[i] = std::isnan(nrm.x()) ? 1.0f : 1.0f - std::abs(nrm.dot(up));
                      }
                    });
  return v;
}

} // namespace pave
