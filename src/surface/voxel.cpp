// The voxel grid (paper §2.3 and §3.2) and resampling to a spacing.
#include "pave/surface.hpp"

#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace pave {

namespace {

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

} // namespace pave
