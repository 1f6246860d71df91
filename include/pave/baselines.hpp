// The baselines of the structured-light paper's rut segmentation (§3.3.2, Table 3; issue 5 item 5),
// the two "classical geometric segmentation methods" the improved RANSAC–DBSCAN (pave/rut.hpp) is
// compared with:
//   - standard RANSAC plane fitting: one dominant plane, and the points deeper than a threshold below
//     it are rut (no depth raster, no DBSCAN, no rut filter);
//   - region growing on normals and curvature (Rabbani et al. 2006; PCL's pcl::RegionGrowing): k-NN
//     normals and curvature, smooth regions grown from the flattest points, the largest region the
//     intact road, and the other regions that lie below the road the ruts.
// Neither tells a rut from a pothole or a crack: what they mark is "rut" (the paper scores the rut
// class only). Every point they do not mark is intact (DistressClass::Intact).
//
// Units: metres and radians. Frame: a z-up (levelled) section in local coordinates, as segmentRuts.
// Thread-safety: pure functions of their arguments, safe to call concurrently; the normals run in
// parallel on TBB's default arena, the growth itself is sequential. Results do not depend on the
// thread count, and every random choice takes a seed.
#pragma once

#include "pave/core.hpp"
#include "pave/reference.hpp"

#include <cstddef>
#include <cstdint>
#include <numbers>
#include <vector>

namespace pave {

// ---------------------------------------------------------------------------------------------
// Standard RANSAC plane deviation

struct PlaneDeviationParams {
  // A plain RANSAC plane (Fischler & Bolles 1981) with one least-squares fit to its consensus (PCL's
  // SACSegmentation with optimizeCoefficients), not the fit–reject–refit of the reference surface
  // (fitReferenceSurface with SurfaceModel::Plane and refitIterations = 1).
  double distanceThreshold = 0.003; // m, |z − plane| of an inlier (the same band as ReferenceParams)
  int maxIterations = 500;          // hypotheses at most
  double confidence = 0.9999;       // stop once a hypothesis was drawn from inliers with this probability
  std::size_t scoreSample = 20000;  // points hypotheses are scored on (seeded); 0: every point
  std::uint64_t seed = 1;
  // m, a point this much lower than the plane, or more, is rut (the points that "deviate from the
  // fitted surface" downward). 1.5 mm: the best of 1–5 mm by the mean rut F1 on the sections of seed
  // 101 (as RegionGrowingParams), between the texture (0.2–2 mm) and the shallowest rut (3 mm).
  double depthThreshold = 0.0015;
};

struct PlaneDeviation {
  ReferenceSurface plane;                // the RANSAC plane, with every point's depth below it
  std::vector<DistressClass> pointClass; // per input point: Rut or Intact
  std::size_t rutPoints = 0;             // points marked Rut
  double seconds = 0;                    // s, wall time
};

// Throws pave::Error as fitReferenceSurface, or for a non-finite or negative depthThreshold.
PlaneDeviation planeDeviation(const PointCloud& cloud, const PlaneDeviationParams& params = {});

// ---------------------------------------------------------------------------------------------
// Region growing on normals and curvature

// The defaults are the best of a grid on pavement (the mean rut F1 on stitched synthetic sections of
// seed 101, outside bench/bench_segment.cpp's seeds; see docs/eval.md): PCL's tutorial parameters
// (no voxels, k = 30, 3°, smooth mode) grow a smooth rut into the road and find no rut at all.
struct RegionGrowingParams {
  // m, the points are first averaged in xy cells of this side (a 2.5-D voxel grid, as PCL's
  // pcl::VoxelGrid before RegionGrowing): at 1–2 mm spacing the normals of k points see the texture
  // and the sensor noise, not the road's shape. Regions grow over the cell means and every point
  // takes its cell's region. 0: over the points themselves.
  double voxel = 0.01;
  // Normals and curvature from the k nearest units (points or cell means, itself included; 3-D
  // k-d tree, nanoflann): the normal is the least-variance axis of their covariance, turned up
  // (+z); the curvature is λ₀ / (λ₀ + λ₁ + λ₂) (PCL's surface variation, 0 on a plane, at most
  // 1/3). The same k are the neighbours a region grows into (PCL's setNumberOfNeighbours).
  int neighbours = 15;
  // rad, a neighbour joins the region when its normal is within this angle of the normal of the
  // unit it is reached from (smoothMode, PCL's default) or of the region's first seed (PCL's
  // setSmoothModeFlag(false)). PCL's tutorial: 3°, smooth mode.
  double smoothness = 1.0 * std::numbers::pi / 180.0;
  bool smoothMode = false;
  // A unit that joined a region seeds further growth when its curvature is below this (PCL's
  // tutorial: 1.0, every unit).
  double curvature = 1.0;
  std::size_t minRegion = 3; // units; smaller regions are dropped (unassigned)
  // m, a region other than the road whose points lie on average this much or more below the road's
  // plane (least squares over the road region's points) is rut.
  double rutDepth = 0.001;
};

inline constexpr int kUnassigned = -1; // RegionGrowing::region of a point in no kept region

struct RegionGrowingTimings {
  double normals = 0; // s, the voxels, the k-d tree, the neighbours, normals and curvature
  double grow = 0;    // s, the regions
  double classify = 0;
  double total = 0;
};

struct RegionGrowing {
  std::vector<int> region; // per input point: 0 … regions − 1 by decreasing points, or kUnassigned
  int regions = 0;         // regions kept (at least minRegion points)
  std::size_t unassigned = 0;
  std::vector<std::size_t> regionSize;      // points per region
  std::vector<double> regionDepth;          // m, mean depth of each region below the road plane
  Eigen::Vector3d roadPlane{0.0, 0.0, 0.0}; // z = a + b x + c y over region 0 (a, b, c)
  std::vector<float> curvature;             // per input point (its cell's, with voxels)
  std::vector<DistressClass> pointClass;    // per input point: Rut or Intact
  std::size_t rutPoints = 0;                // points marked Rut
  RegionGrowingTimings timings;
};

// Throws pave::Error for fewer units (points or occupied cells) than `neighbours`, neighbours
// outside 3..64, a non-finite coordinate, or a parameter out of range.
RegionGrowing regionGrowing(const PointCloud& cloud, const RegionGrowingParams& params = {});

} // namespace pave
