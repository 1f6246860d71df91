// A small georeferenced road patch with one known pothole, for the report set's tests.
#pragma once

#include "pave/core.hpp"

#include <cmath>
#include <random>

namespace pave::test {

struct PotholePatch {
  PointCloud cloud;                            // z up, world = UTM zone 33N (EPSG:32633)
  Eigen::Vector2d centre{431201.0, 5523400.9}; // m, easting and northing of the pothole's centre
  double radius = 0.15;                        // m
  double depth = 0.04;                         // m, at the centre
  double elevation = 251.3;                    // m, the intact road's height at the patch's corner
  double slope = 0.02;                         // m/m, cross slope along x
  Eigen::Vector2d corner{431200.0, 5523400.0}; // m, south-west corner
  double size = 1.6;                           // m, square patch
};

// 3 mm spacing (detect's 5 mm depth cells hold a point each at least), 0.2 mm noise, a 2 % cross slope, the
// pothole a bowl depth·(1 − (r/radius)²).
inline PotholePatch potholePatch() {
  PotholePatch p;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0, 0.0002);
  p.cloud.crs.epsg = 32633;
  p.cloud.origin = suggestedOrigin({p.corner.x(), p.corner.y(), p.elevation});
  for (double dx = 0; dx < p.size; dx += 0.003)
    for (double dy = 0; dy < p.size; dy += 0.003) {
      const Eigen::Vector2d xy = p.corner + Eigen::Vector2d(dx, dy);
      const double r = (xy - p.centre).norm();
      const double bowl = r < p.radius ? p.depth * (1 - (r / p.radius) * (r / p.radius)) : 0.0;
      p.cloud.push_back(xy.x(), xy.y(), p.elevation + p.slope * dx - bowl + noise(rng));
    }
  return p;
}

} // namespace pave::test
