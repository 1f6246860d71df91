// The segment module (structured-light paper §2.3.1): the reference surface of the intact pavement
// that makes a point a distress candidate, and the two classical segmentation baselines the
// improved RANSAC–DBSCAN is compared with.
#pragma once

#include "pave/cluster.hpp"
#include "pave/core.hpp"

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

namespace pave {

// ==== Reference surface ==========================================================================
// The reference surface of the intact pavement, whose depth below it makes a point a distress
// candidate (structured-light paper §2.3.1, Algorithm 1; issue 14 item 1).
//
//   1. RANSAC: a low-order model (a plane by default, the paper's) fitted by Algorithm 1 on a seeded
//      sample, its consensus refit by least squares (fit–reject–refit). A hypothesis that leaves
//      more than maxAboveFraction of the points above its band is not the road but the floor of a
//      depression (a pothole filling half the cloud): the road is the upper surface.
//   2. The intact surface: the RANSAC model refined into a smooth surface that follows the road's
//      own shape (crown, sag, swell, a vertical curve) but not its distress (see IntactSurface).
//
// Units: metres. Frame: a z-up (levelled) cloud's local coordinates; depths are vertical and
// positive downward. Thread-safety: pure functions (TBB inside), results independent of the thread
// count; every random choice takes a seed.

// ---------------------------------------------------------------------------------------------
// The intact surface (step 2), a member of the reference surface

// The RANSAC model plus a thin-plate smoothing correction on a square lattice of nodes (bilinear
// between them), fitted to the median heights of raster cells by iteratively reweighted least squares with
// Tukey's bisquare weights (σ from the MAD of the inlier cells' residuals of the round before):
//   minimise  Σ_cells w (z − M − C)² cell²  +  h⁴ ∫ (C_xx² + 2 C_xy² + C_yy²) dA,
// M the model, C the correction,
// h the smoothing length: a wavelength λ of the road's shape is followed by 1 / (1 + (2π h / λ)⁴).
// The rounds start from the RANSAC model, stiff (h = 1 m: about a plane over a few metres), and then
// soften, so that a pothole or a rut is rejected (weight 0) before the surface could bend into it;
// where cells are rejected or missing (a pothole covering half the cloud, holes, past the border)
// the surface is the plate's interpolation of the intact road around them.
struct IntactSurfaceParams {
  std::vector<double> smoothing{1.0, 0.6, 0.4, 0.3, 0.3}; // m, h of each round, stiff first
  double node = 0;         // m, lattice spacing; 0: a third of the last smoothing length
  double tuning = 3.0;     // bisquare constant, in σ
  double noiseLag = 0.025; // m, the cells whose differences give σ: past the correlation of stereo noise
  double minSigma = 2e-5;  // m, floor of that σ (an exact plane has MAD 0)
  double cell = 0;         // m, raster cell of the median heights; 0: 2 mean point spacings, ≥ 1 mm
};

struct IntactSurface {
  // The lattice's frame: a = across·(x, y), b = along·(x, y), along = (−across.y, across.x); the
  // reference's `across` (the lane frame's x by default: a = x, b = y).
  Eigen::Vector2d across{1.0, 0.0};
  double x0 = 0, y0 = 0, node = 0; // m, (a, b) of node (0, 0), and the spacing
  int cols = 0, rows = 0;          // nodes along a and b
  std::vector<double> z;           // m, node heights above the RANSAC model, row-major
  double cell = 0;                 // m, the raster it was fitted on
  double noise = 0;                // m, σ of the bisquare (the cells' noise and texture)
  double sigma = 0;                // m, robust σ of the inlier cells' residuals after the last round
  double inlierFraction = 0;       // of the cells with points: weight > 0 in the last round
  int rounds = 0;

  bool empty() const { return z.empty(); }
  double height(double x, double y) const; // m, above the model: bilinear, the border nodes continued outside
};

// ---------------------------------------------------------------------------------------------
// 1. RANSAC

// The height model of the intact pavement. X = x − centre.x, Y = y − centre.y, U = across·(X, Y).
enum class SurfaceModel : std::uint8_t {
  Plane,     // eq. (1): z = a + b X + c Y, the paper's model (a tilted or cross-sloped lane)
  Crowned,   // parabolic crown: z = a + b X + c Y + d U²
  CrownLine, // tangent crown, two planes meeting on the crown line: z = a + b X + c Y + d |U − u₀|
  Quadratic, // z = a + b X + c Y + d X² + e X Y + f Y² (a warped section, a vertical curve)
  // Plane or Quadratic, whichever the road shows: the quadratic where clearly more points are within
  // distanceThreshold of it, its inliers' RMS is below the plane's, and it bends no tighter than a
  // road (radius 20 m; a pothole's or a rut's cross-section bends far tighter).
  // ReferenceSurface::model names the one chosen.
  Auto,
};
std::string_view surfaceModelName(SurfaceModel m); // "plane", "crowned", "crown-line", "quadratic", "auto"
int surfaceModelTerms(SurfaceModel m); // coefficients, also the minimal RANSAC sample: 3, 4, 4, 6 (Auto: 3)

struct ReferenceParams {
  SurfaceModel model = SurfaceModel::Auto;
  // Algorithm 1's inputs. Threshold_Distance: above the texture depth of dense asphalt (MPD
  // 0.5–0.8 mm, stones protruding ≈ 2 mm) and below the shallowest rut of the issue (3 mm).
  double distanceThreshold = 0.003; // m, |z − surface| of a RANSAC inlier
  int maxIterations = 500;          // Max_Iterations, hypotheses (cheap: each is scored on scoreSample)
  double stopInlierFraction = 0.95; // Stop_Threshold: stop once the best hypothesis has this inlier ratio
  int sampleSize = 0;               // Sample_Size, points a hypothesis is fitted to; 0: the model's minimum
  // Also stop once this is the probability that some hypothesis was drawn from inliers only, at the
  // best inlier ratio so far (Fischler & Bolles 1981); 0 or 1: run to Max_Iterations or Stop_Threshold.
  double confidence = 0.9999;
  std::size_t scoreSample = 20000; // points hypotheses are scored on (seeded, uniform); 0: every point
  // Fit–reject–refit on the consensus, as pave::levelPlane: least squares on the inliers, then the
  // inliers are those within max(rejectSigma·σ, minRejectDistance) (σ from the MAD), capped at
  // distanceThreshold, which drops a rut's shallow edges and a heave's foot from the fit.
  std::size_t fitSample = 50000;     // points of the least-squares refit (seeded, uniform); 0: every point
  int refitIterations = 4;           // least-squares fits after RANSAC, at least 1
  double rejectSigma = 2.5;          // σ
  double minRejectDistance = 0.0005; // m, never a narrower inlier band than this (sensor noise, texture)
  // A point lower than the surface by more than this is a rut candidate (the synthetic truth's
  // footprint depth, synth::SurfaceParams::footprintDepth); higher points (heave, markings, spikes)
  // are never candidates.
  double candidateDepth = 0.001; // m
  // xy direction across the lane (Crowned, CrownLine), and of the intact surface's lattice; lane frame x
  Eigen::Vector2d across{1.0, 0.0};
  std::optional<double> crownAt; // m, across·(x, y) of the crown line (CrownLine); default: fitted
  // A hypothesis with more than this share of the scored points above its band (by more than
  // distanceThreshold) lies under the road: the floor of a pothole that fills half the cloud. It
  // scores only when no hypothesis passes.
  double maxAboveFraction = 0.25;
  std::uint64_t seed = 1; // hypotheses and samples
  // Step 2; nullopt: the RANSAC model is the reference (the paper's, and the plane-deviation baseline).
  std::optional<IntactSurfaceParams> intact = IntactSurfaceParams{};
};

struct ReferenceSurface {
  SurfaceModel model = SurfaceModel::Plane;         // the model fitted (never Auto)
  Eigen::VectorXd coefficients;                     // a, b, c, … of the model (m, m/m, 1/m), in X, Y, U
  Eigen::Vector2d centre = Eigen::Vector2d::Zero(); // m, the xy origin of X, Y (mean of the scored points)
  Eigen::Vector2d across{1.0, 0.0};                 // unit xy direction of U
  double crownAt = 0;                               // m, across·(x, y) of the crown line (CrownLine only)
  double inlierThreshold = 0; // m, final inlier band: |depth| ≤ this (Best_Inlier_Set)
  double residualRms = 0;     // m, RMS residual of the inliers of the last fit
  double inlierFraction = 0;  // of all points (Best_Inlier_Ratio)
  std::size_t inliers = 0;    // points within the final band
  std::size_t below = 0;      // points deeper than candidateDepth (the rut candidates of Algorithm 1)
  std::size_t above = 0;      // points higher than the band (heave, markings, spikes)
  int iterations = 0;         // RANSAC hypotheses tried (in batches of 64)
  std::vector<float> depth;   // m, per input point: surface height − z, positive below the surface
  IntactSurface intact;       // step 2 (empty: not refined, or nothing to refine on)
  // m, a raster cell whose median depth is within this of the surface is intact road: 3σ of the
  // intact surface's cells where fitted, else inlierThreshold.
  double cellBand = 0;

  double height(double x, double y) const; // m, the surface at (x, y): the intact surface where fitted
};

// Fits the reference surface to the points (x, y, z; z up), and the depth of every point below it:
// RANSAC, then the intact surface when params.intact is set.
// Throws pave::Error for fewer points than the model has terms, a non-finite coordinate, points on
// which no hypothesis is a proper height function (all collinear in xy), or a parameter out of range.
ReferenceSurface fitReferenceSurface(const PointsView& points, const ReferenceParams& params = {});

// Fits the intact surface's correction to the RANSAC model: `residuals` are the cells' median
// heights above the model (NaN empty), on a grid in the lattice's frame (the result's `across`
// is the caller's to set; default the points' own x, y). An empty result when no
// cell keeps a weight.
IntactSurface fitIntactSurface(const HeightGrid& residuals, const IntactSurfaceParams& params = {});

// ---------------------------------------------------------------------------------------------
// 3. The depth raster, and the noise and texture of the intact surface

struct DepthRasterParams {
  double cell = 0.005;  // m, square cells
  int filterRadius = 1; // cells: the mean depths median-filtered over (2·radius + 1)² cells; 0: none
  // Unit xy direction of the raster's rows (b; columns a run across it: across = (along.y, −along.x));
  // default y, the lane frame's.
  std::optional<Eigen::Vector2d> along;
  // m: a bay of the cloud's border narrower than twice this (no point in it, the cloud around it:
  // a pothole's dark floor where it meets the frame's edge) is a hole in the cloud, not outside it
  // (DepthRaster::exterior, by a morphological closing); 0: only enclosed holes.
  double borderClosing = 0.1;
};

// Depths of the points below the reference surface on square cells in a frame turned to the road:
// a = across·(x, y), b = along·(x, y); cell (i, j) covers [a0 + i·cell, …) × [b0 + j·cell, …).
struct DepthRaster {
  static constexpr std::uint32_t kNoCell = 0xffffffffu;
  Eigen::Vector2d across{1.0, 0.0}, along{0.0, 1.0}; // unit xy directions of a and b
  double a0 = 0, b0 = 0, cell = 0.005;               // m
  std::int64_t cols = 0, rows = 0;                   // cells along a and along b
  std::vector<std::uint32_t> cellOf;                 // per point: its cell, kNoCell when not used (not road)
  std::vector<std::uint32_t> cellStart; // cells + 1: the used points of cell k are order[cellStart[k] …)
  std::vector<std::uint32_t> order;     // used points by cell, in input order within a cell
  std::vector<float> mean;              // m, per cell: mean depth of its points, NaN when empty
  std::vector<float> filtered;          // m, per cell: median of the non-empty means in its window
  // Per cell: no point of the cloud (used or not), and connected to the raster's edge through such
  // cells: outside the cloud. Empty cells enclosed by the cloud are holes in it, not its border.
  std::vector<std::uint8_t> exterior;
  std::vector<std::uint8_t> empty; // per cell: no point of the cloud at all (exterior, or a hole in it)
  // The convex hull of the centres of the cells with a point of the cloud, in cell units (i, j),
  // counter-clockwise: the scan's field of view, where it is convex (a frame, a patch).
  std::vector<Eigen::Vector2d> hull;

  std::size_t cells() const { return mean.size(); }
  std::size_t index(std::int64_t i, std::int64_t j) const { return static_cast<std::size_t>(j * cols + i); }
  Eigen::Vector2d centre(std::int64_t i, std::int64_t j) const {
    return across * (a0 + (static_cast<double>(i) + 0.5) * cell) +
           along * (b0 + (static_cast<double>(j) + 0.5) * cell);
  }
  std::uint32_t cellAt(double x, double y) const; // kNoCell outside the raster
};

// The raster of `depth` (per point) over the points with use[i] (all when empty); every point of
// `p` marks its cell as inside the cloud. Throws pave::Error beyond 4·10⁸ cells.
DepthRaster depthRaster(const PointsView& p, std::span<const float> depth,
                        std::span<const std::uint8_t> use = {}, const DepthRasterParams& params = {});

// The noise and texture of the intact surface, estimated on the depth raster's cells within the
// reference's inlier band (issue 14 item 2): what the candidate thresholds are set from.
struct SurfaceNoise {
  double cellSigma = 0;    // m, robust σ of the median-filtered cell depths (what the candidate test sees)
  double meanSigma = 0;    // m, robust σ of the cell mean depths (what a crack's narrow cells see)
  double pointSigma = 0;   // m, robust σ of the point depths (sensor noise and texture together)
  double textureDepth = 0; // m, 99th percentile of the point depths above their median (deepest texture)
  std::size_t intactCells = 0; // cells the estimates are taken over
};

// The noise and texture of the intact surface: robust σ of the filtered and the plain cell depths,
// and of the point depths, over the cells whose mean depth is within `band` of the surface; the
// 99th percentile of the point depths there above their median.
SurfaceNoise estimateNoise(const PointsView& p, std::span<const float> depth, const DepthRaster& raster,
                           double band);

// ==== Segmentation baselines =====================================================================
// The baselines of the structured-light paper's rut segmentation (§3.3.2, Table 3; issue 5 item 5),
// the two "classical geometric segmentation methods" the improved RANSAC–DBSCAN (pave/pipeline.hpp) is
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
