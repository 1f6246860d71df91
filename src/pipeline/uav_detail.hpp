// Private to the UAV pipeline (src/pipeline/uav*.cpp): the road raster and one cluster's measurement.
#pragma once

#include "pave/uav.hpp"

#include <cstdint>
#include <limits>
#include <optional>
#include <utility>
#include <vector>

namespace pave::detail {

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

// The road's points on a raster in the road frame (a across, b along), sorted by cell.
struct RoadRaster {
  Eigen::Vector2d across{1, 0}, along{0, 1}; // unit xy directions
  double a0 = 0, b0 = 0, cell = 0.01;
  std::int64_t W = 0, H = 0;
  std::vector<std::uint32_t> cellOf;    // per input point, kNone when not road
  std::vector<std::uint32_t> cellStart; // W·H + 1
  std::vector<std::uint32_t> order;     // road points by cell
  std::vector<float> depth;             // per input point: local surface − z (m)
  std::vector<float> mean, median;      // per cell, NaN when empty

  std::int64_t ia(double x, double y) const {
    return static_cast<std::int64_t>((across.dot(Eigen::Vector2d(x, y)) - a0) / cell);
  }
  std::int64_t ib(double x, double y) const {
    return static_cast<std::int64_t>((along.dot(Eigen::Vector2d(x, y)) - b0) / cell);
  }
  Eigen::Vector2d centre(std::int64_t i, std::int64_t j) const {
    return across * (a0 + (static_cast<double>(i) + 0.5) * cell) +
           along * (b0 + (static_cast<double>(j) + 0.5) * cell);
  }
};

// The road points on cells of side `cell` in the frame of the road hull's least width; depths below
// the local surface. Throws pave::Error beyond 400 M cells.
RoadRaster makeRaster(const PointCloud& cloud, const RoadExtraction& road, const LocalSurface& surface,
                      double cell);

// Robust σ (MAD · 1.4826) and median of the finite values, on at most ~1 M of them.
std::pair<double, double> robustSpread(const std::vector<float>& values);

// Severity as REPORT.json rates it: ruts ASTM D6433 bands, potholes LTPP depth, cracks LTPP width.
Severity reportSeverity(const Distress& d);

struct Measured {
  Distress d;
  Severity astm = Severity::None;
};

// One DBSCAN cluster (its points `pts`) outlined, measured against the bisquare plane of its buffer,
// and classed. `level`: the Depth rule's threshold (the outline is the depth field's contour), else
// the alpha shape of the points; `baseline`: the road's median cell depth.
Measured measureCluster(const PointCloud& cloud, const RoadRaster& R, const std::vector<std::uint32_t>& pts,
                        const std::vector<std::uint8_t>& isCandidate, const VerticalityParams& p,
                        double alpha, double tolerance, std::optional<double> level, double baseline);

} // namespace pave::detail
