// Distress geometry for the UAV method (paper §3.3, Fig. 11–13; issue 6 items 5–6): the bisquare
// (IRLS) robust plane, and the measurements of one cluster of distress points: boundary (alpha
// shape), perimeter, diameter or length, width, area, depth below the robust plane of the intact
// points of a buffer around it, volume; and ASTM D6433 pothole severity.
//
// Units: metres, m², m³; depths vertical, positive downward. Frame: the cloud's local coordinates,
// z up. Thread-safety: pure functions, safe to call concurrently.
#pragma once

#include "pave/severity.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <span>
#include <vector>

namespace pave {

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

// ASTM D6433 pothole severity from the max depth and the diameter (Table: depth 13–25, 25–50, > 50 mm ×
// diameter 100–200, 200–450, 450–750 mm). A pothole wider than 750 mm rates medium up to 25 mm deep
// and high beyond; None below 13 mm deep or 100 mm across (not a pothole by D6433).
Severity potholeSeverityAstm(double maxDepth, double diameter);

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

} // namespace pave
