// Surface geometry of a road cloud (UAV paper §3.2; issue 6 items 1–2): normals by PCA (eq. 2) of the
// k nearest neighbours, of a radius, or of a square window of grid cells from running sums (the cost
// does not grow with the radius), verticality V = 1 − |n_z| (eq. 1), voxel grid, convex and concave
// (alpha-shape) hulls, the robust local surface that normalises heights on grades and
// superelevation, and the road extraction: low verticality, voxel grid, Euclidean clustering, the
// largest cluster's convex hull, the full cloud clipped by it; and the paper's distress points (§3.3):
// the road points steeper than the verticality the CDF of the road's reaches at a chosen probability.
//
// Units: metres, the cloud's local coordinates (world = origin + local), z up. Normals are unit
// vectors with n_z ≥ 0. Thread-safety: pure functions of their arguments, safe to call concurrently;
// they run parallel loops on TBB's default arena and their results do not depend on the thread count.
#pragma once

#include "pave/cluster.hpp"
#include "pave/core.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

namespace pave {

// ---------------------------------------------------------------------------------------------
// Normals and verticality

struct NormalField {
  std::vector<Eigen::Vector3f> normal;   // per point, unit, n_z ≥ 0; NaN where too few neighbours
  std::vector<std::uint32_t> neighbours; // per point, points in its neighbourhood (itself included)
  std::size_t undefined = 0;             // points with fewer than 3 neighbours (NaN normal)
  double meanNeighbours = 0;             // over all points
};

struct KnnNormalParams {
  int k = 16; // neighbours, the point itself included
};
// PCA of the k nearest neighbours (a k-d tree; the data may be fully 3-D). Throws pave::Error for k < 3.
NormalField knnNormals(const PointCloud& cloud, const KnnNormalParams& params = {});

struct RadiusNormalParams {
  double radius = 0.15; // m, the paper's Table 5: 15 point spacings (75 mm at 5 mm … 300 mm at 20 mm)
};
// PCA of the points within `radius` (3-D ball, a k-d tree). Exact, but its cost grows with radius²:
// for the large radii of UAV clouds use gridNormals. Throws pave::Error for a radius ≤ 0.
NormalField radiusNormals(const PointCloud& cloud, const RadiusNormalParams& params = {});

struct GridNormalParams {
  double radius = 0.15; // m, the disc whose area the square window has (side radius·√π)
  // Cells from the point's cell to the window's edge: the window is (2·reach + 1)² cells of side
  // radius·√π / (2·reach + 1). Points of one cell share their normal, so more reach is a finer normal
  // field; the cost per point does not depend on it (nor on the radius).
  int reach = 8;
};
// PCA of the points whose xy falls in the square window of cells around the point's cell, all
// heights taken (2.5-D: one surface over the plane). The covariance terms (n, Σx, Σy, Σz, Σxx, Σxy,
// Σxz, Σyy, Σyz, Σzz) are running sums: a column strip of 2·reach + 1 rows slides along y, adding the
// row it enters and subtracting the row it leaves, and a prefix sum along x gives any window's terms
// in O(1). Coordinates are taken from the grid corner and from a least-squares plane (undone exactly
// on the covariance), so sums of UTM-size values lose nothing to cancellation. O(n + cells).
// Throws pave::Error for a radius ≤ 0, reach < 1, or a cloud spanning more than 2³¹ cells.
NormalField gridNormals(const PointCloud& cloud, const GridNormalParams& params = {});

// eq. (1): V = 1 − |n · up| per point (up = z by default), 1 where the normal is undefined.
std::vector<float> verticality(const NormalField& normals,
                               const Eigen::Vector3f& up = Eigen::Vector3f::UnitZ());

// The PCA normal of a set of points (eq. 2 about their centroid), n_z ≥ 0; NaN for fewer than 3.
Eigen::Vector3d pcaNormal(std::span<const Eigen::Vector3d> points);

// ---------------------------------------------------------------------------------------------
// Voxel grid, hulls

struct Voxels {
  std::vector<double> x, y, z;        // m, the centroid of each occupied voxel
  std::vector<std::uint32_t> count;   // points per voxel
  std::vector<std::uint32_t> nearest; // per voxel, the input point nearest its centroid
  std::vector<std::uint32_t> voxelOf; // per input point considered, its voxel (UINT32_MAX: not considered)
};
// The voxel grid "centring" filter (paper §2.3 and §3.2): one centroid per occupied cube of side
// `cell`, over the points with keep[i] (all when keep is empty). Voxels are in (ix, iy, iz) order.
Voxels voxelGrid(const PointCloud& cloud, double cell, std::span<const std::uint8_t> keep = {});

// Indices of one point per voxel of side `cell` (the one nearest the voxel's centroid), ascending:
// a cloud resampled to `cell` spacing (paper §3.1: 5 mm resampled to 10, 15 and 20 mm).
std::vector<std::uint32_t> resampleIndices(const PointCloud& cloud, double cell);

// ---------------------------------------------------------------------------------------------
// Robust local surface (height normalisation)

struct LocalSurfaceParams {
  double tile = 1.0;   // m, spacing of the planes' centres
  double window = 3.0; // m, side of the square each plane is fitted to (bigger than a pothole,
                       // three times a wide rut, so that distress is a minority the bisquare rejects)
  double cell = 0.02;  // m, cell of the height means the planes are fitted to
  int minCells = 20;   // cells a window needs for its own plane (else its neighbours')
};

// A robust surface of the intact road: a bisquare (IRLS) plane per tile, fitted to the mean heights
// of the cells in a window around it, blended bilinearly between tile centres.
struct LocalSurface {
  double x0 = 0, y0 = 0, tile = 1;                  // m, the first tile centre and the spacing
  int cols = 0, rows = 0;                           // tiles along x and y
  std::vector<Eigen::Vector3d> planes;              // per tile: z = a + b (x − cx) + c (y − cy)
  double height(double x, double y) const;          // m
  Eigen::Vector3d normal(double x, double y) const; // unit, z > 0
  bool empty() const { return planes.empty(); }
};
// Fitted to the points with use[i] (all when use is empty). Throws pave::Error when no tile holds
// minCells cells.
LocalSurface fitLocalSurface(const PointCloud& cloud, std::span<const std::uint8_t> use = {},
                             const LocalSurfaceParams& params = {});

// ---------------------------------------------------------------------------------------------
// Road extraction

struct RoadExtractionParams {
  double maxVerticality = 0.05; // V below this is road-like (paper: 0.05, by trial and error)
  double voxel = 0.1;           // m, voxel grid before clustering (paper: 0.1 m)
  double tolerance = 0.2;       // m, Euclidean clustering distance (paper: 0.2 m)
  // Height normalisation: V is measured against the normal of the robust local surface instead of
  // z, and the hull, grown by the normal radius (the band next to a kerb whose neighbourhoods reach
  // the kerb face), keeps only the points near that surface: at most maxAbove above it (a kerb top
  // or a verge is higher), maxBelow below it (the deepest pothole), and no steep point above it by
  // more than steepAbove (a kerb face). false: the paper's clipping by the hull alone.
  bool normalise = true;
  double grow = 0.15;       // m, the hull grown by this (detectByVerticality: the normal radius)
  double maxAbove = 0.05;   // m
  double maxBelow = 0.25;   // m
  double steepAbove = 0.01; // m
  LocalSurfaceParams surface;
};

struct RoadExtraction {
  std::vector<std::uint8_t> road; // per input point, 1 road, 0 not road (class −1)
  std::size_t roadPoints = 0;
  std::vector<Eigen::Vector2d> hull; // m, the largest cluster's convex hull, counter-clockwise
  std::size_t voxels = 0;            // low-verticality voxels clustered
  int clusters = 0;                  // Euclidean clusters of them
  std::size_t largest = 0;           // voxels in the largest
  LocalSurface surface;              // the robust local surface of the road (empty: not normalised)
  std::vector<float> verticality;    // per input point, against the local surface where normalised
};

// Throws pave::Error when no road-like surface is found (no low-verticality voxels, or a largest
// cluster without area); `verticality` is eq. (1) per point against z.
RoadExtraction extractRoad(const PointCloud& cloud, std::span<const float> verticality,
                           const NormalField& normals, const RoadExtractionParams& params = {});

// ---------------------------------------------------------------------------------------------
// Distress points by verticality (§3.3, Fig. 8)

// The threshold read from the CDF of the road points' verticality at `probability` (clamped to
// [0, 1]; the paper's 0.90: 90 % of the road smooth): the k-th smallest of the n values with
// road[i], k = ⌊probability · (n − 1)⌋ (0-based). None when no point is road.
std::optional<float> verticalityCdfThreshold(std::span<const float> verticality,
                                             std::span<const std::uint8_t> road, double probability);

// The distress points: 1 where road[i] and verticality[i] > threshold, else 0 (per point).
std::vector<std::uint8_t> verticalityCandidates(std::span<const float> verticality,
                                                std::span<const std::uint8_t> road, double threshold);

} // namespace pave
