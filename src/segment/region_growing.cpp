// Region growing on normals and curvature (Rabbani, van den Heuvel & Vosselman 2006, "Segmentation
// of point clouds using smoothness constraint"; the algorithm of PCL's pcl::RegionGrowing), the
// second baseline of the structured-light paper §3.3.2: k-NN normals and curvature, regions grown
// from the flattest unassigned point, the largest region the road, the regions below it the ruts.
#include "../core/cloud_tree.hpp"
#include "pave/segment.hpp"

#include <Eigen/Eigenvalues>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

namespace pave {

namespace {

[[noreturn]] void fail(const std::string& message) { throw Error("region growing", {}, {}, message); }

using detail::CloudSet;
using Tree = detail::CloudTree;

void check(const PointCloud& cloud, const RegionGrowingParams& p) {
  if (p.neighbours < 3 || p.neighbours > 64) fail("neighbours must be between 3 and 64");
  if (!(p.smoothness > 0) || !(p.smoothness < std::numbers::pi)) fail("smoothness must be in (0, π) rad");
  if (!(p.curvature > 0) || !std::isfinite(p.curvature)) fail("curvature must be a positive number");
  if (!(p.voxel >= 0) || !std::isfinite(p.voxel)) fail("voxel must be a non-negative number of metres");
  if (!std::isfinite(p.rutDepth)) fail("rutDepth must be finite");
  if (cloud.y.size() != cloud.size() || cloud.z.size() != cloud.size())
    fail("x, y and z have different lengths");
  if (cloud.size() >= std::numeric_limits<std::uint32_t>::max()) fail("more points than 32-bit indices hold");
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (!std::isfinite(cloud.x[i]) || !std::isfinite(cloud.y[i]) || !std::isfinite(cloud.z[i]))
      fail("point " + std::to_string(i) + " has a coordinate that is not finite");
}

// The points averaged in xy cells of side `voxel` (a 2.5-D voxel grid): the means, in the order of
// their cells, and each point's cell.
struct Voxels {
  PointCloud means;
  std::vector<std::uint32_t> of; // per point
};

Voxels voxelise(const PointCloud& cloud, double voxel) {
  const std::size_t n = cloud.size();
  const double x0 = *std::min_element(cloud.x.begin(), cloud.x.end());
  const double y0 = *std::min_element(cloud.y.begin(), cloud.y.end());
  const double y1 = *std::max_element(cloud.y.begin(), cloud.y.end());
  const auto rows = static_cast<std::uint64_t>((y1 - y0) / voxel) + 1;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> key(n);
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) {
    const auto ix = static_cast<std::uint64_t>((cloud.x[i] - x0) / voxel);
    const auto iy = static_cast<std::uint64_t>((cloud.y[i] - y0) / voxel);
    key[i] = {ix * rows + iy, static_cast<std::uint32_t>(i)};
  });
  std::sort(key.begin(), key.end());
  Voxels v;
  v.of.resize(n);
  for (std::size_t a = 0; a < n;) {
    std::size_t b = a;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (; b < n && key[b].first == key[a].first; ++b) {
      sum += cloud.local(key[b].second);
      v.of[key[b].second] = static_cast<std::uint32_t>(v.means.size());
    }
    sum /= static_cast<double>(b - a);
    v.means.x.push_back(sum.x());
    v.means.y.push_back(sum.y());
    v.means.z.push_back(sum.z());
    a = b;
  }
  return v;
}

// Per unit (point or cell mean): its k nearest units (itself included), its normal turned up, and
// its curvature λ₀ / (λ₀ + λ₁ + λ₂).
struct Normals {
  std::vector<std::uint32_t> neighbours; // k per unit
  std::vector<Eigen::Vector3f> normal;
  std::vector<float> curvature;
};

Normals normalsOf(const PointCloud& units, std::size_t k) {
  const std::size_t n = units.size();
  const CloudSet set{&units};
  Tree tree(3, set, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  Normals out;
  out.neighbours.resize(n * k);
  out.normal.resize(n);
  out.curvature.resize(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const auto& r) {
    std::vector<double> d2(k);
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      std::uint32_t* nb = out.neighbours.data() + i * k;
      const double q[3] = {units.x[i], units.y[i], units.z[i]};
      const std::size_t found = tree.knnSearch(q, k, nb, d2.data());
      std::fill(nb + found, nb + k, static_cast<std::uint32_t>(i)); // fewer units than k
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (std::size_t j = 0; j < k; ++j) mean += units.local(nb[j]);
      mean /= static_cast<double>(k);
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (std::size_t j = 0; j < k; ++j) {
        const Eigen::Vector3d d = units.local(nb[j]) - mean;
        cov += d * d.transpose();
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
      eig.computeDirect(cov);
      Eigen::Vector3d v = eig.eigenvectors().col(0); // least spread (eigenvalues ascending)
      if (v.z() < 0) v = -v;
      out.normal[i] = v.cast<float>();
      const double sum = eig.eigenvalues().sum();
      out.curvature[i] = sum > 0 ? static_cast<float>(std::max(0.0, eig.eigenvalues()[0]) / sum) : 0.0f;
    }
  });
  return out;
}

// Region growing proper on the units: per unit its region, numbered in the order the regions were
// grown, and its curvature; the sizes in units.
struct Grown {
  std::vector<int> region;
  std::vector<std::size_t> size;
  std::vector<float> curvature;
};

// Regions from the flattest unassigned unit (PCL: sorted by curvature), each neighbour within
// `smoothness` of the normal of the unit it is reached from (or of the first seed) joins, and seeds
// further when flat enough.
void growRegions(const Normals& units, std::size_t k, const RegionGrowingParams& params, Grown& out) {
  const std::size_t n = units.normal.size();
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::uint32_t a, std::uint32_t b) { return out.curvature[a] < out.curvature[b]; });
  const float cosLimit = static_cast<float>(std::cos(params.smoothness));
  const float curvatureLimit = static_cast<float>(params.curvature);
  out.region.assign(n, kUnassigned);
  std::vector<std::uint32_t> seeds;
  for (const std::uint32_t first : order) {
    if (out.region[first] != kUnassigned) continue;
    const int label = static_cast<int>(out.size.size());
    out.region[first] = label;
    std::size_t count = 1;
    seeds.assign(1, first);
    for (std::size_t q = 0; q < seeds.size(); ++q) {
      const std::uint32_t s = seeds[q];
      const Eigen::Vector3f& reference = units.normal[params.smoothMode ? s : first];
      const std::uint32_t* nb = units.neighbours.data() + std::size_t(s) * k;
      for (std::size_t j = 0; j < k; ++j) {
        const std::uint32_t m = nb[j];
        if (out.region[m] != kUnassigned || reference.dot(units.normal[m]) < cosLimit) continue;
        out.region[m] = label;
        ++count;
        if (out.curvature[m] < curvatureLimit) seeds.push_back(m);
      }
    }
    out.size.push_back(count);
  }
}

Grown grow(const PointCloud& units, const RegionGrowingParams& params, RegionGrowingTimings& timings) {
  const auto k = static_cast<std::size_t>(params.neighbours);
  Grown out;
  Stopwatch t;
  Normals normals = normalsOf(units, k);
  out.curvature = std::move(normals.curvature);
  timings.normals += t.seconds();
  t.restart();
  growRegions(normals, k, params, out);
  timings.grow += t.seconds();
  return out;
}

// Kept regions (at least minRegion units) numbered by decreasing size in points (ties by the order
// they were grown), the rest unassigned; each point takes its unit's region and curvature.
template <class UnitOf>
void keepRegions(const Grown& grown, std::size_t n, UnitOf&& unitOf, std::size_t minRegion,
                 RegionGrowing& out) {
  std::vector<std::size_t> points(grown.size.size(), 0);
  for (std::size_t i = 0; i < n; ++i) ++points[static_cast<std::size_t>(grown.region[unitOf(i)])];
  std::vector<std::size_t> rank(grown.size.size());
  std::iota(rank.begin(), rank.end(), std::size_t{0});
  std::stable_sort(rank.begin(), rank.end(),
                   [&](std::size_t a, std::size_t b) { return points[a] > points[b]; });
  std::vector<int> renumber(grown.size.size(), kUnassigned);
  for (const std::size_t r : rank) {
    if (grown.size[r] < minRegion) continue;
    renumber[r] = out.regions++;
    out.regionSize.push_back(points[r]);
  }
  out.region.resize(n);
  out.curvature.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t u = unitOf(i);
    out.region[i] = renumber[static_cast<std::size_t>(grown.region[u])];
    out.curvature[i] = grown.curvature[u];
    out.unassigned += out.region[i] == kUnassigned;
  }
}

// The road (region 0) and its least-squares plane; the regions below it are ruts.
void classifyRuts(const PointCloud& cloud, double rutDepth, RegionGrowing& out) {
  const std::size_t n = cloud.size();
  out.pointClass.assign(n, DistressClass::Intact);
  if (out.regions == 0) return;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i)
    if (out.region[i] == 0) centre += cloud.local(i);
  centre /= static_cast<double>(out.regionSize[0]);
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    if (out.region[i] != 0) continue;
    const Eigen::Vector3d a(1.0, cloud.x[i] - centre.x(), cloud.y[i] - centre.y());
    ata += a * a.transpose();
    atb += a * (cloud.z[i] - centre.z());
  }
  const Eigen::Vector3d c = ata.ldlt().solve(atb);
  const auto road = [&](std::size_t i) {
    return centre.z() + c[0] + c[1] * (cloud.x[i] - centre.x()) + c[2] * (cloud.y[i] - centre.y());
  };
  out.roadPlane = {centre.z() + c[0] - c[1] * centre.x() - c[2] * centre.y(), c[1], c[2]};
  out.regionDepth.assign(static_cast<std::size_t>(out.regions), 0.0);
  for (std::size_t i = 0; i < n; ++i)
    if (out.region[i] != kUnassigned)
      out.regionDepth[static_cast<std::size_t>(out.region[i])] += road(i) - cloud.z[i];
  for (std::size_t r = 0; r < out.regionDepth.size(); ++r)
    out.regionDepth[r] /= static_cast<double>(out.regionSize[r]);
  for (std::size_t i = 0; i < n; ++i) {
    const int r = out.region[i];
    if (r > 0 && out.regionDepth[static_cast<std::size_t>(r)] >= rutDepth) {
      out.pointClass[i] = DistressClass::Rut;
      ++out.rutPoints;
    }
  }
}

} // namespace

RegionGrowing regionGrowing(const PointCloud& cloud, const RegionGrowingParams& params) {
  const Stopwatch started;
  check(cloud, params);
  const std::size_t n = cloud.size();
  RegionGrowing out;

  Stopwatch t;
  Voxels voxels;
  if (params.voxel > 0) voxels = voxelise(cloud, params.voxel);
  const PointCloud& units = params.voxel > 0 ? voxels.means : cloud;
  const auto unitOf = [&](std::size_t i) { return params.voxel > 0 ? std::size_t(voxels.of[i]) : i; };
  if (units.size() < static_cast<std::size_t>(params.neighbours))
    fail("the cloud has " + std::to_string(units.size()) +
         (params.voxel > 0 ? " occupied cells" : " points") + ", fewer than the " +
         std::to_string(params.neighbours) + " neighbours of a normal");
  out.timings.normals = t.seconds();
  const Grown grown = grow(units, params, out.timings);

  t.restart();
  keepRegions(grown, n, unitOf, params.minRegion, out);
  classifyRuts(cloud, params.rutDepth, out);
  out.timings.classify = t.seconds();
  out.timings.total = started.seconds();
  return out;
}

} // namespace pave
