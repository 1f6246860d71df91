// Plane geometry every layer needs: polygons and their measures (area, perimeter, Feret diameter,
// least width, smoothing and simplification of rings), convex and concave (alpha-shape) hulls, and
// the bisquare-robust plane (UAV paper §3.3, refs. [68, 69]).
//
// Units: metres, m². Frame: whatever the caller's points are in (local coordinates, z up).
// Thread-safety: pure functions, safe to call concurrently.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <span>
#include <vector>

namespace pave {

// ---------------------------------------------------------------------------------------------
// Polygons

// Outline measures of a polygon (not closed: the last vertex joins the first).
double polygonArea(std::span<const Eigen::Vector2d> polygon);      // m², positive counter-clockwise
double polygonPerimeter(std::span<const Eigen::Vector2d> polygon); // m
double feretDiameter(std::span<const Eigen::Vector2d> points); // m, the largest distance between two points
// m, the least width of the points' convex hull (rotating calipers), and the unit direction across it.
double minimumWidth(std::span<const Eigen::Vector2d> points, Eigen::Vector2d* across = nullptr);
// A closed ring resampled at equal arc steps of sigma / 4 and smoothed by a circular Gaussian of
// `sigma` (m) along its length: the raggedness a noisy boundary adds to a perimeter taken out,
// while a convex outline of radius R shrinks by only ≈ sigma² / (2 R).
std::vector<Eigen::Vector2d> smoothRing(const std::vector<Eigen::Vector2d>& ring, double sigma);
// Douglas–Peucker simplification of a closed ring to `tolerance` (m).
std::vector<Eigen::Vector2d> simplifyRing(const std::vector<Eigen::Vector2d>& ring, double tolerance);

// Convex hull (Andrew's monotone chain), counter-clockwise, no repeated or collinear vertices.
std::vector<Eigen::Vector2d> convexHull(std::vector<Eigen::Vector2d> points);
// A convex polygon (counter-clockwise) grown outward by `distance` (edges offset, mitred corners
// clipped at 2·distance).
std::vector<Eigen::Vector2d> offsetConvex(const std::vector<Eigen::Vector2d>& hull, double distance);
// Point in a convex counter-clockwise polygon, O(log n); on the boundary counts as inside.
bool insideConvex(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& p);

struct AlphaShapeParams {
  double alpha = 0.05; // m, disc radius: gaps narrower than 2·alpha are closed, bays wider stay open
  double cell = 0;     // m, raster of the discs; 0: alpha / 4
};
// Concave hull of points on the plane as the alpha shape's region: the union of discs of radius
// alpha around the points, eroded by alpha (a morphological closing), traced by marching squares.
// Returns the outer boundaries, counter-clockwise, the largest first. Empty for no points.
std::vector<std::vector<Eigen::Vector2d>> alphaShape(std::span<const Eigen::Vector2d> points,
                                                     const AlphaShapeParams& params = {});

// ---------------------------------------------------------------------------------------------
// The bisquare-robust plane

struct BisquareParams {
  double tuning = 4.685;  // bisquare constant, in robust σ (95 % efficiency at the normal)
  int maxIterations = 40; // IRLS iterations, the L1 ones included
  // IRLS iterations of least absolute deviations (weights 1/|r|) before the bisquare: its start, which
  // a third of gross outliers (a pothole floor in the buffer) does not pull as least squares would.
  int l1Iterations = 10;
  double tolerance = 1e-7; // m, stop when no coefficient moves more than this
  double minScale = 1e-4;  // m, floor of the robust σ (an exact plane has MAD 0)
};

struct RobustPlane {
  Eigen::Vector3d coefficients = Eigen::Vector3d::Zero(); // z = a + b (x − cx) + c (y − cy)
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();       // m, (cx, cy): the mean of the points' xy
  double scale = 0;                                       // m, robust σ of the residuals (MAD · 1.4826)
  int iterations = 0;
  std::size_t points = 0;
  bool valid = false; // false for fewer than 3 points or points collinear in xy

  double height(double x, double y) const {
    return coefficients[0] + coefficients[1] * (x - centre.x()) + coefficients[2] * (y - centre.y());
  }
};

// Iteratively reweighted least squares with Tukey's bisquare weights w = (1 − (r / (tuning·σ))²)²
// (σ from the MAD of the residuals of the previous fit), started from least absolute deviations
// (paper §3.3, refs. [68, 69]). Spans of equal length; optional weights (counts) per point.
RobustPlane fitBisquarePlane(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                             const BisquareParams& params = {}, std::span<const double> weights = {});

} // namespace pave
