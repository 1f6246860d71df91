#include "pave/core.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace pave {

CloudStats cloudStats(const PointCloud& cloud) {
  CloudStats s;
  s.points = cloud.size();
  s.bounds = bounds(cloud);
  if (cloud.empty()) return s;
  const Eigen::Vector3d extent = s.bounds.extent();
  const double boxArea = std::max(extent.x() * extent.y(), 1e-12);
  // Occupied area on cells of about three mean spacings, so that holes and a diagonal road do not
  // count as covered ground the way the bounding box would; refined once with the new spacing.
  double spacing = std::sqrt(boxArea / static_cast<double>(cloud.size()));
  std::vector<std::uint64_t> keys(cloud.size());
  const Eigen::Vector3d lo = s.bounds.min - cloud.origin;
  for (int pass = 0; pass < 2; ++pass) {
    const double cell = std::max(3.0 * spacing, 1e-6);
    const double maxCells = 2e9;
    const double nx = std::min(std::floor(extent.x() / cell) + 1, maxCells);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const auto cx = static_cast<std::uint64_t>(std::min((cloud.x[i] - lo.x()) / cell, nx - 1));
      const auto cy = static_cast<std::uint64_t>(std::min((cloud.y[i] - lo.y()) / cell, maxCells));
      keys[i] = cy * static_cast<std::uint64_t>(nx) + cx;
    }
    std::sort(keys.begin(), keys.end());
    const auto occupied = static_cast<double>(std::unique(keys.begin(), keys.end()) - keys.begin());
    s.cell = cell;
    s.occupiedArea = occupied * cell * cell;
    s.density = static_cast<double>(cloud.size()) / s.occupiedArea;
    spacing = 1.0 / std::sqrt(s.density);
  }
  s.spacing = spacing;
  return s;
}

} // namespace pave
