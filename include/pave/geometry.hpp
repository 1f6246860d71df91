// Plane geometry every layer needs: polygons and their measures (area, perimeter, Feret diameter,
// least width, smoothing and simplification of rings), convex and concave (alpha-shape) hulls, and
// the bisquare-robust plane (UAV paper §3.3, refs. [68, 69]), and the RANSAC plane (Fischler &
// Bolles 1981) with the fit–reject–refit band of its consensus, and the rotation that levels a normal.
//
// Units: metres, m². Frame: whatever the caller's points are in (local coordinates, z up).
// Thread-safety: pure functions, safe to call concurrently.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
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
// Levelling rotation

// The least rotation taking the direction `up` onto +z (Eigen's Quaterniond::FromTwoVectors). For a
// direction opposite to +z the axis is any horizontal one. Its own file: Eigen's version instantiates
// a JacobiSVD that costs 9 s of compile in every file that calls it.
Eigen::Matrix3d rotationToZ(const Eigen::Vector3d& up);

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

// ---------------------------------------------------------------------------------------------
// The RANSAC plane

// How far a point is from a hypothesis.
enum class PlaneDistance : std::uint8_t {
  Orthogonal, // |n · (q − p)|: a plane in any orientation (a road, or a wall)
  Vertical,   // |z − (b0 + b1 x + b2 y)|: a height function of x and y (a z-up road, eq. (1))
};

struct RansacPlaneParams {
  int iterations = 300;     // random triples tried (none: no plane found)
  double threshold = 0.003; // m, distance of an inlier
  PlaneDistance distance = PlaneDistance::Orthogonal;
  // A triple whose unit normal has |n_z| below this is not tried: 0.5 keeps planes within 60° of
  // level, which a vertical distance orders like the true one; 0 tries every orientation.
  double minNormalZ = 0;
  std::size_t scoreStride = 1; // every this-th point is counted (1: all)
  std::uint64_t seed = 1;      // the triples: std::mt19937_64, three uniform indices per iteration
};

// The plane through the triple with the most counted points within the threshold (the first such
// triple on a tie).
struct RansacPlane {
  // m, on the plane: the best triple's first point (none found: the first input point)
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ(); // unit, along the best triple's (b − a) × (c − a)
  // eq. (1): b0, b1, b2 of z = b0 + b1 x + b2 y (0 for a vertical plane, or none found)
  Eigen::Vector3d coefficients = Eigen::Vector3d::Zero();
  PlaneDistance distance = PlaneDistance::Orthogonal; // the params' distance, which distanceTo measures
  std::size_t inliers = 0; // counted points within the threshold; 0: no triple was a plane

  double distanceTo(const Eigen::Vector3d& q) const; // m, as the hypotheses were scored
};

// RANSAC on the points' own coordinates (local, m); a default result for fewer than 3 points.
// Deterministic for a seed; not thread-parallel.
RansacPlane ransacPlane(std::span<const Eigen::Vector3d> points, const RansacPlaneParams& params = {});

// The upper median: the element at size / 2 of the values in order (0 when there is none).
// Reorders `values` (a partial sort).
double upperMedian(std::vector<double>& values);

// The inlier band of one fit–reject–refit round after a RANSAC start (as pave::levelPlane):
// max(rejectSigma · σ, minDistance), σ = 1.4826 · the median of the absolute residuals of the
// current inliers (the MAD about a fitted surface). Reorders `absResiduals`, which must not be empty.
double rejectionBand(std::vector<double>& absResiduals, double rejectSigma, double minDistance);

} // namespace pave
