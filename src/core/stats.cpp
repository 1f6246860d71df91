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
  const Eigen::Vector3d lo = s.bounds.min - cloud.origin;
  std::vector<std::uint64_t> keys;
  std::vector<std::uint8_t> occupiedCell;
  for (int pass = 0; pass < 2; ++pass) {
    const double cell = std::max(3.0 * spacing, 1e-6);
    const double maxCells = 2e9;
    const double nx = std::min(std::floor(extent.x() / cell) + 1, maxCells);
    const double ny = std::min(std::floor(extent.y() / cell) + 1, maxCells);
    const auto keyOf = [&](std::size_t i) {
      const auto cx = static_cast<std::uint64_t>(std::min((cloud.x[i] - lo.x()) / cell, nx - 1));
      const auto cy = static_cast<std::uint64_t>(std::min((cloud.y[i] - lo.y()) / cell, ny - 1));
      return cy * static_cast<std::uint64_t>(nx) + cx;
    };
    double occupied = 0;
    if (nx * ny <= 16.0 * static_cast<double>(cloud.size()) + 1e6) { // a byte a cell: as cheap as the points
      occupiedCell.assign(static_cast<std::size_t>(nx * ny), 0);
      for (std::size_t i = 0; i < cloud.size(); ++i) occupiedCell[keyOf(i)] = 1;
      occupied = static_cast<double>(std::count(occupiedCell.begin(), occupiedCell.end(), std::uint8_t{1}));
    } else { // sparse over a wide box: the distinct keys
      keys.resize(cloud.size());
      for (std::size_t i = 0; i < cloud.size(); ++i) keys[i] = keyOf(i);
      std::sort(keys.begin(), keys.end());
      occupied = static_cast<double>(std::unique(keys.begin(), keys.end()) - keys.begin());
    }
    s.cell = cell;
    s.occupiedArea = occupied * cell * cell;
    s.density = static_cast<double>(cloud.size()) / s.occupiedArea;
    spacing = 1.0 / std::sqrt(s.density);
  }
  s.spacing = spacing;
  return s;
}

} // namespace pave
