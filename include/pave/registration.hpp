// The registration module (structured-light paper §2.1–2.2): structured-light frames registered
// pair by pair and stitched into one full-lane section.
//
// In the order data flows: pair registration (wavelet texture matches, RANSAC/Kabsch, point-to-plane
// ICP); the FPFH + RANSAC baseline (as Open3D 0.16); the sweep stitched into one section.
#pragma once

#include "pave/core.hpp"
#include "pave/level.hpp"
#include "pave/raster.hpp"
#include "pave/wavelet.hpp"

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace pave {

// ==== Pair registration ==========================================================================
// Frame registration (structured-light paper §2.2): matched cell pairs from wavelet texture
// features, the rigid motion by SVD (Kabsch, §2.2.3) made robust by RANSAC, refined by
// point-to-plane ICP on the height grids.
//
// Frames are levelled (z up, metres) before registration; a transform maps source (frame i)
// coordinates into target (frame i − 1) coordinates. Thread-safety: pure functions; internal
// TBB loops give results independent of the thread count.

// §2.2.3 steps (1)–(5): the least-squares rotation and translation taking source[i] onto target[i].
// A reflection is never returned. Needs at least 3 non-collinear pairs (throws pave::Error otherwise).
RigidTransform kabsch(std::span<const Eigen::Vector3d> source, std::span<const Eigen::Vector3d> target);

// The four similarity measures of §2.2.2 (eq. 7–9), each as a distance: 0 for identical vectors.
enum class Similarity : std::uint8_t {
  Euclidean,   // ‖a − b‖₂
  Manhattan,   // ‖a − b‖₁
  Cosine,      // 1 − cos(a, b)
  Correlation, // 1 − Pearson's r(a, b)
};
std::string_view similarityName(Similarity s); // "euclidean", "manhattan", "cosine", "correlation"
double featureDistance(std::span<const float> a, std::span<const float> b, Similarity s);

// What is matched between frames.
enum class Descriptor : std::uint8_t {
  Cell,          // the paper: a cell's own 1 × (L+1) level vector
  Neighbourhood, // pavecloud: the detail levels averaged over blocks of a patch around the cell
};

struct MatchParams {
  Descriptor descriptor = Descriptor::Neighbourhood;
  std::vector<Similarity> similarity = {Similarity::Correlation}; // a pair must pass every one
  int keypoints = 1500;                                           // most distinctive cells kept per frame
  int energyWindow = 3; // cells, half-size of the window summing detail-band energy
  int suppression = 6;  // cells, radius of non-maximum suppression between keypoints
  int border = 4;       // cells kept clear of the grid border besides the patch
  int patchRadius = 16; // cells, half-size of the neighbourhood patch (33 mm at 1 mm cells)
  int patchBlocks = 5;  // blocks per patch side
  int detailLevels = 5; // finest levels used by the neighbourhood descriptor
  // Nearest / second-nearest distance, at most (1: no ratio test). Off by default: on smooth
  // pavement the true partner is rarely much nearer than the second, so the test drops most true
  // pairs, and RANSAC separates the mutual nearest neighbours well enough (measured: 7 of 7 pairs
  // registered without it, 3 of 7 with 0.9).
  double ratio = 1.0;
  bool mutual = true; // keep only mutual nearest neighbours
};

// A frame's distinctive cells and their descriptors.
struct FrameFeatures {
  std::vector<int> row, col;          // keypoint cells
  std::vector<Eigen::Vector3d> point; // m, cell centre and height, the frame's levelled coordinates
  std::vector<float> descriptor;      // keypoints × dims, row-major
  int dims = 0;
  std::size_t size() const { return row.size(); }
  std::span<const float> at(std::size_t i) const {
    return {descriptor.data() + i * dims, static_cast<std::size_t>(dims)};
  }
};

// Keypoints are local maxima of the detail-band energy; throws pave::Error when the features and
// the grid differ in size.
FrameFeatures describeFrame(const HeightGrid& grid, const TextureFeatures& features,
                            const MatchParams& params = {});

struct Match {
  int source = 0, target = 0; // keypoint indices
  float distance = 0;         // under the first similarity measure
};

// Feature-space nearest neighbours (k-d tree, nanoflann) with the ratio and mutual tests.
std::vector<Match> matchFeatures(const FrameFeatures& source, const FrameFeatures& target,
                                 const MatchParams& params = {});

struct RansacRigidParams {
  int iterations = 3000;         // random 3-pair samples
  double inlierDistance = 0.003; // m, a pair agrees with a motion when ‖T s − t‖ is below this
  int minInliers = 8;            // fewer consistent pairs: not registered
  double maxRotation = 0.35;     // rad, motions turning more are implausible for adjacent frames
  // Hypotheses from 2 pairs as a turn about z and a shift, scored on xy: levelled frames differ
  // mostly so, and a 2-pair sample is far likelier to be all inliers than a 3-pair one. The
  // consensus is then fitted in full 6-DoF by Kabsch (the frames' residual tilts differ by ~1°).
  bool planarHypotheses = true;
  std::uint64_t seed = 1;
};

struct RigidEstimate {
  RigidTransform transform = RigidTransform::Identity(); // source → target
  std::vector<int> inliers;                              // indices of the consistent pairs
  double rms = 0;                                        // m, RMS of ‖T s − t‖ over the inliers
  bool found = false;                                    // at least minInliers consistent pairs
};

// RANSAC over paired points (source[i] ↔ target[i]), then Kabsch on all inliers of the best sample.
RigidEstimate ransacRigid(std::span<const Eigen::Vector3d> source, std::span<const Eigen::Vector3d> target,
                          const RansacRigidParams& params = {});

struct IcpParams {
  int iterations = 40;                  // per pyramid level
  std::vector<int> pyramid = {4, 2, 1}; // coarsening factors, coarse to fine
  // Every stride-th source cell along rows and columns at every level but the coarsest, which
  // screens the hypotheses and takes all its cells: there a stride loses a cover's gap and ribs
  // (2 more of 306 development pairs refused), at the middle level it costs nothing measurable.
  int stride = 2;
  double maxDistance = 0.004; // m, point-to-plane residuals beyond this are ignored (trimmed)
  // m, stop when an update moves no sample by more (a stitch stops at StitchParams::icpConvergence
  // noise floors, never below this)
  double convergence = 1e-6;
  double maxSlope = 0.5; // target cells steeper than this (|∇z|) are edges, not planes
};

struct IcpResult {
  RigidTransform transform = RigidTransform::Identity(); // source → target
  double rms = 0;          // m, RMS point-to-plane residual of the used samples, finest level (∞: none)
  double overlap = 0;      // fraction of source samples over target cells (finest level)
  std::size_t samples = 0; // samples used at the finest level
  // Fraction of the source samples over the target's planar cells (not steeper than maxSlope) whose
  // residual is within maxDistance, finest level: near 1 where the surfaces agree.
  double agreement = 0;
  int iterations = 0; // in all
};

// Point-to-plane ICP of a source height grid onto a target height grid from `initial`. The target
// is a surface: a source point's partner is the target height under it, its plane the target's
// local gradient, so no neighbour search is needed (2.5D data).
IcpResult icpPointToPlane(const HeightGrid& source, const HeightGrid& target, const RigidTransform& initial,
                          const IcpParams& params = {});

// A height grid with its block means (coarsen) at ICP's pyramid factors, made once for the many
// ICP runs of a frame (the screen of each hypothesis, the refinements, the probes).
class GridPyramid {
public:
  GridPyramid() = default;
  GridPyramid(const HeightGrid& grid, const std::vector<int>& factors);
  // The grid coarsened by `factor`, or nullptr when it was not made.
  const HeightGrid* level(int factor) const;

private:
  std::vector<std::pair<int, HeightGrid>> levels_;
};

// As above, on grids whose pyramid levels are made (the levels params.pyramid names that are not
// are made for this run).
IcpResult icpPointToPlane(const GridPyramid& source, const GridPyramid& target, const RigidTransform& initial,
                          const IcpParams& params = {});

// The plane through a frame's points about a place (CellPoints::plane).
struct LocalPlaneParams {
  int window = 1; // cells: the points of the (2·window + 1)² cells about the place
  int minPoints = 4;
  // m, the points' RMS distance from their plane (vertical), at most: a window across an edge, or
  // across a shadow the edge casts, is no plane. A stitch sets it at StitchParams::pointIcpRoughness.
  double maxRoughness = std::numeric_limits<double>::infinity();
};

// A frame's own points bucketed by the cells of its raster grid, spikes left out: the surface that
// ICP on points fits its local planes to, at the points' true positions. A grid cell's height sits at
// the cell's centre, up to half a cell from the point it came from, which over texture is an error of
// its slope times that: on weakly textured pairs (tining, a cover's plates) a fit of the grids ended
// 0.5–0.8 mm from the truth where one of the points ends 0.05–0.2 mm from it.
class CellPoints {
public:
  CellPoints() = default;
  CellPoints(const PointCloud& cloud, const Raster& raster);
  bool empty() const { return points_.empty(); }
  std::size_t size() const { return points_.size(); }
  // Point k (world x, y and height, m); the points of a cell are consecutive.
  Eigen::Vector3d point(std::size_t k) const {
    return {x0_ + points_[k].x(), y0_ + points_[k].y(), points_[k].z()};
  }
  // The least-squares plane z(x, y) of the points about world (x, y), as its height there and its
  // gradient; false where too few points, points along a line, or points off a plane.
  bool plane(double x, double y, const LocalPlaneParams& p, double& height, double& gx, double& gy) const;

private:
  double x0_ = 0, y0_ = 0, cell_ = 1;
  int rows_ = 0, cols_ = 0;
  std::vector<std::uint32_t> start_;    // the points of cell k: start_[k] .. start_[k + 1]
  std::vector<Eigen::Vector3f> points_; // m, x and y from (x0_, y0_)
};

struct PointIcpParams {
  int iterations = 20;
  int stride = 3; // every stride-th source point (they are in cell order, so spread evenly)
  LocalPlaneParams plane;
  double maxDistance = 0.001; // m, residuals beyond this are ignored (trimmed)
  double maxSlope = 4.0;      // target planes steeper than this (|∇z|) are walls, not surface
  double convergence = 1e-6;  // m, stop when an update moves no sample by more
};

// Point-to-plane ICP of a frame's points onto another's local planes from `initial` (a fit of the
// frames' grids): the same Gauss–Newton steps and stop rule as on grids.
IcpResult icpOnPoints(const CellPoints& source, const CellPoints& target, const RigidTransform& initial,
                      const PointIcpParams& params = {});

// A height grid's noise floor at the cell scale: the RMS of each cell's height less the mean of its
// four neighbours, over the cells no steeper than maxSlope (0 with none). Of white noise σ it is
// √1.25 σ; ICP's residual between two frames of it √2 σ, so a right fit leaves about 1.26 times
// the pair's floor, whatever the sensor and the texture (measured 0.9–1.7 over seven textures and
// a cover's ribs).
double noiseFloor(const HeightGrid& grid, double maxSlope);

// Dense coarse registration, where matching distinctive cells finds too few consistent pairs
// (smooth pavement, repetitive texture): every cell of both frames takes part. The frames' wavelet
// band images are compared by masked normalised cross-correlation (Padfield 2012) over all shifts
// at once by FFT, for each turn about z in ±maxYaw; the best distinct peaks are the hypotheses.
struct CorrelationParams {
  double cell = 0.004;     // m, the band images are correlated at this cell (block means)
  int firstLevel = 2;      // the band image sums wavelet detail levels firstLevel..lastLevel
  int lastLevel = 5;       // (1 = finest): 2–32 mm at 1 mm cells, where pavement texture is
  int contrastWindow = 5;  // cells, half-size of the window of local contrast normalisation
  double maxYaw = 0.15;    // rad, turns searched: ±8.6°, 3σ of the relative yaw of hand-held frames
  double yawStep = 0.0175; // rad, 1°: a turn error of half a step moves a 0.3 m overlap's edge 1.3 mm
  double minOverlap = 0.1; // fraction of the source cells over target cells, at least
  int hypotheses = 24;     // best distinct peaks returned
  // σ above CorrelationPeak::chance a peak must stand to be a hypothesis of the stitch (pair.cpp):
  // 2 is ten times the spread of the best of N chance peaks (1/√(2 ln N), 0.19 σ at N = 10⁶).
  double minSignificance = 2.0;
};

struct CorrelationPeak {
  RigidTransform transform = RigidTransform::Identity(); // source → target: a turn about z and a shift
  double score = 0;                                      // normalised cross-correlation, −1..1
  double overlap = 0;                                    // fraction of the source cells over the target
  double yaw = 0;                                        // rad
  // score · √(cells compared): how many σ the score stands above what unrelated texture gives
  // (~ N(0, 1/cells)); the peaks are ranked by it.
  double significance = 0;
  // √(2 ln N) of the N shifts and turns scored: about where the best of them comes by chance alone,
  // so that a peak near it is no evidence (5.0–5.6 σ measured over the plain cover of a variety
  // sweep, where the right peaks of other pairs stood at 9.6 σ and more).
  double chance = 0;
};

// Best first; empty when no shift overlaps enough. `source` and `target` are the texture features
// of the grids (textureFeatures of the hole-filled grids); NaN cells of the grids take no part.
std::vector<CorrelationPeak> correlateFrames(const HeightGrid& sourceGrid, const TextureFeatures& source,
                                             const HeightGrid& targetGrid, const TextureFeatures& target,
                                             const CorrelationParams& params = {});
// What a frame's texture features come to for the correlation: the detail levels firstLevel..
// lastLevel summed, in block means at the correlation cell, each over the RMS of its neighbourhood
// (local contrast normalisation), NaN where the frame has no data. Small (16 cells become one), so
// a frame can keep it where its features are dropped.
HeightGrid correlationBands(const HeightGrid& grid, const TextureFeatures& features,
                            const CorrelationParams& params = {});
// The same from two frames' correlationBands.
std::vector<CorrelationPeak> correlateFrames(const HeightGrid& sourceBands, const HeightGrid& targetBands,
                                             const CorrelationParams& params = {});
// The normalised cross-correlation of two frames' correlationBands at one motion (source → target):
// each source cell's value against the target's bilinear value under it. NaN where fewer than 16
// cells compare.
double bandCorrelation(const HeightGrid& sourceBands, const HeightGrid& targetBands,
                       const RigidTransform& motion);

// A manhole cover's rim as a landmark (where a cover's regular rib pattern fills the overlap, fits a
// period apart are equally good, but each frame sees the rim's circle): the deep, narrow gap
// between cover and frame, as trench cells fitted by a circle.
struct CoverRimParams {
  // m: a gap cell is this much lower than both cells one of trenchReaches away (along the row or the
  // column): deeper than a cover's raised pattern (EN 124: 2–6 mm), whose flats between lines,
  // 18 mm wide and more, can pass for a gap where they are narrow, and than asphalt texture or a
  // concrete's tining (3 mm). At 5 mm a 4.7 mm chequer gave rims of wrong radii, and a pair of the
  // benchmark's variety sweeps was misplaced from rims.
  double trenchDepth = 0.006;
  std::vector<double> trenchReaches = {0.006, 0.009, 0.012};
  double minRadius = 0.2; // m, covers 0.4 to 1 m across
  double maxRadius = 0.5;
  double tolerance = 0.004; // m, a gap cell's distance from the circle, at most (half a gap)
  double minArc = 1.05;     // rad, arc the gap cells must cover (60°), not a crack or pores
  int iterations = 500;     // RANSAC samples of three cells
  std::uint64_t seed = 1;
};

struct CoverRim {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero(); // m, in the grid's xy
  double radius = 0;                                // m, to the middle of the gap
  std::size_t support = 0;                          // gap cells on the circle
  double arc = 0;                                   // rad, covered by them
};

// The best circle of gap cells, or nullopt when none covers minArc.
std::optional<CoverRim> findCoverRim(const HeightGrid& grid, const CoverRimParams& params = {});

// A grid of block means, `factor` cells per block side (NaN cells ignored).
HeightGrid coarsen(const HeightGrid& grid, int factor);

// ==== FPFH + RANSAC baseline =====================================================================
// FPFH registration baseline: Fast Point Feature Histograms (Rusu, Blodow & Beetz, "Fast Point
// Feature Histograms (FPFH) for 3D registration", ICRA 2009) matched between frames and made
// robust by RANSAC, computed as Open3D 0.16 does (pipelines/registration/Feature.cpp), so that
// `pavecloud stitch --method fpfh` runs the benchmark's Open3D baseline without Open3D.
//
// Pipeline (registerFpfh): voxel-grid downsampling; normals by PCA of a hybrid neighbourhood,
// oriented up; FPFH on a wider hybrid neighbourhood; mutual nearest neighbours in the 33-D feature
// space; 3-point RANSAC (ransacRigid with planarHypotheses = false). No ICP refinement: the
// caller refines (icpPointToPlane on the height grids).
//
// Units: metres. Frames are levelled (z up) before registration; a transform maps source world
// coordinates into target world coordinates. Descriptors are translation-invariant and computed
// on a cloud's local coordinates. Thread-safety: pure functions; internal TBB loops give results
// independent of the thread count.

// A neighbourhood as Open3D's KDTreeSearchParamHybrid: the `maxNeighbours` nearest points, the
// query point itself included, of those closer than `radius`.
struct NeighbourSearch {
  double radius = 0.0;   // m, strictly closer than this
  int maxNeighbours = 0; // at most this many, nearest first
};

// One point per occupied voxel, the centroid of its points. The grid is Open3D's (VoxelDownSample):
// cubes of side `voxel` from the cloud's minimum corner less half a voxel. Output order: voxels
// sorted by index (x, then y, then z), so the result is deterministic. Keeps the origin, CRS and
// coordinate type; attributes are not carried (a mean class label means nothing). An empty cloud
// gives an empty one. Throws pave::Error when voxel is not a positive finite length, or so small
// that a voxel index overflows.
PointCloud voxelDownsample(const PointCloud& cloud, double voxel);

struct NormalParams {
  // Open3D EstimateNormals(KDTreeSearchParamHybrid(radius, max_nn)), as bench/bench_stitch.cpp
  // calls it at its 3 mm voxel: 2.5 voxels, at most 30 neighbours.
  NeighbourSearch search{0.0075, 30};
  // Normals are flipped toward this direction (OrientNormalsToAlignWithDirection): levelled
  // frames are z up. A point with fewer than 3 neighbours gets this direction as its normal.
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
};

// Unit normals, one per point: the direction of least spread (PCA) of the hybrid neighbourhood.
// Throws pave::Error when the search radius is not positive or maxNeighbours < 3.
std::vector<Eigen::Vector3d> estimateNormals(const PointCloud& cloud, const NormalParams& params = {});

struct FpfhFeatureParams {
  // Open3D ComputeFPFHFeature(KDTreeSearchParamHybrid(radius, max_nn)) as the benchmark calls
  // it: 5 voxels, at most 100 neighbours.
  NeighbourSearch search{0.015, 100};
};

// FPFH descriptors, one 33-bin histogram per point: 3 sub-histograms of 11 bins over the pair
// features (α: atan2 angle in [−π, π], φ: v·n₂ in [−1, 1], θ: n₁·d/‖d‖ in [−1, 1]). Each
// sub-histogram of a point with neighbours sums to 200 (its SPFH sums to 100, and the weighted
// neighbour SPFHs are normalised to 100); a point without neighbours has all zeros.
struct FpfhDescriptors {
  static constexpr int kBins = 11; // per sub-histogram
  static constexpr int kDims = 33; // 3 sub-histograms
  std::vector<double> values;      // size()·33, row-major: point i's histogram at [33 i, 33 i + 33)
  std::size_t size() const { return values.size() / kDims; }
  std::span<const double> at(std::size_t i) const { return {values.data() + i * kDims, std::size_t{kDims}}; }
};

// FPFH of every point of `cloud` with the given normals (used as given: unit length expected).
// As Open3D 0.16: SPFH over the hybrid neighbourhood less the point itself, each pair adding
// 100/(k − 1) to a bin; then FPFH = own SPFH + the neighbours' SPFHs weighted by 1/d² (Open3D
// weights by the squared distance, where the paper writes 1/ω_k, ω_k the distance), normalised to
// 100 per sub-histogram. Throws pave::Error when normals and points differ in number or the search
// is invalid (radius ≤ 0, maxNeighbours < 2).
FpfhDescriptors computeFpfh(const PointCloud& cloud, std::span<const Eigen::Vector3d> normals,
                            const FpfhFeatureParams& params = {});

// Nearest neighbours in feature space (L2, exact: a nanoflann k-d tree on the descriptors turned
// onto their principal axes), source → target; with `mutual`, only the pairs that are each other's
// nearest, unless fewer than 9 are (Open3D's fallback to all one-way pairs). Of equal descriptors
// (smooth flat patches all give the same one) an arbitrary one is taken. Match::distance is the L2
// feature distance.
std::vector<Match> matchFpfh(const FpfhDescriptors& source, const FpfhDescriptors& target,
                             bool mutual = true);

struct FpfhParams {
  // The defaults are the Open3D baseline's of bench/bench_stitch.cpp (Open3dParams, after Open3D's
  // global-registration tutorial): 3 mm voxel, normals at 7.5 mm / 30, FPFH at 15 mm / 100, mutual
  // filter, RANSAC inlier distance 4.5 mm (1.5 voxels), 100 000 iterations, no rotation prior.
  double voxel = 0.003; // m, voxel-grid downsampling
  NormalParams normals;
  FpfhFeatureParams feature;
  bool mutual = true; // keep mutual feature matches only
  // Open3D's edge-length checker (0.9) is ransacRigid's own pair-distance test (within 2 inlier
  // distances); its confidence stop (0.999) has no counterpart: all iterations run. Open3D scores a
  // hypothesis by the source points landing near any target point, which on near-flat pavement any
  // in-plane motion does (it returns wrong motions with fitness 0.5); ransacRigid counts agreeing
  // matches instead, so a wrong motion is "not found". Open3D accepts 3 agreeing matches; here 30:
  // among ~20 000 mutual matches of two frames a chance consensus of 9 was seen in 10⁵ samples,
  // where true motions gather 45–180 (`pavecloud synth frames`, smooth and manhole, seed 1).
  // Samples are cheap (most fail the pair-distance test before any fit): with 10⁷ iterations, ~2 s
  // a pair, 6 of 7 adjacent pairs of that sweep register within 1 mm, against 0 of 7 with 10⁵.
  RansacRigidParams ransac{.iterations = 100000,
                           .inlierDistance = 0.0045,
                           .minInliers = 30,
                           .maxRotation = std::numbers::pi,
                           .planarHypotheses = false,
                           .seed = 1};
};

// A frame ready for FPFH registration: downsampled, with normals and descriptors.
struct FpfhFrame {
  PointCloud points;                    // the downsampled cloud (origin of the input)
  std::vector<Eigen::Vector3d> normals; // unit, one per point, toward NormalParams::up
  FpfhDescriptors descriptors;          // one per point
};

// Downsamples, estimates normals and computes FPFH. Throws pave::Error on an empty cloud or invalid
// parameters. Describe each frame of a sweep once and register the frames pairwise.
FpfhFrame describeFpfh(const PointCloud& cloud, const FpfhParams& params = {});

// Matches the frames' descriptors and runs RANSAC on the matched points. RigidEstimate::inliers
// index matchFpfh(source.descriptors, target.descriptors, params.mutual).
RigidEstimate registerFpfh(const FpfhFrame& source, const FpfhFrame& target, const FpfhParams& params = {});

// describeFpfh of both clouds, then registerFpfh: the motion taking source onto target.
RigidEstimate registerFpfh(const PointCloud& source, const PointCloud& target, const FpfhParams& params = {});

// ==== Stitching a sweep ==========================================================================
// Full-section stitching of structured-light frames (structured-light paper §2.1–2.2): every frame
// is levelled, rasterised and described by wavelet texture features; frame i is registered to
// frame i − 1 along the sweep; the motions are composed into one section, whose overlapping cells
// are merged, each taken from one frame only.
//
// Frames come as the sensor delivers them: camera coordinates, z = range toward the road, metres.
// The section is z up, in the levelled frame of its first frame. A frame that cannot be registered
// (too little overlap or texture) is reported with the reason, and a new section starts there:
// frames are never silently misplaced. Thread-safety: a pure function (TBB inside).

enum class RegistrationMethod : std::uint8_t {
  Wavelet, // wavelet texture matching + RANSAC/Kabsch + point-to-plane ICP (pavecloud)
  Icp,     // baseline: point-to-plane ICP from the identity
  Fpfh,    // baseline: FPFH + RANSAC (above, as Open3D 0.16) + point-to-plane ICP
};

struct StitchParams {
  RegistrationMethod method = RegistrationMethod::Wavelet;
  LevelParams level;
  RasterParams raster;
  TextureParams texture;
  MatchParams match;
  RansacRigidParams ransac;
  FpfhParams fpfh; // RegistrationMethod::Fpfh
  IcpParams icp;
  // Where feature matching fails, the dense correlation of the band images (correlateFrames) gives
  // the coarse hypotheses instead.
  bool denseFallback = true;
  CorrelationParams correlation;
  double minOverlap = 0.1; // fraction of a frame's cells over its predecessor after ICP, at least
  // The RMS limits below are multiples of the pair's noise floor (noiseFloor, the RMS of both frames'
  // floors), so that they follow the sensor and the texture. Right fits measured 1.2–1.9 floors
  // (0.11–0.35 mm RMS over floors of 0.08–0.21 mm: dense, open-graded, worn, chip seal, tined
  // concrete, a grating) and 2.3–2.4 over a cover's ribs, where the fits a lattice period apart leave
  // about as much (2.2–2.3) and only the rim or a distinct optimum can decide. The 0.1 mm-noise camera
  // over dense asphalt has a floor of 0.11 mm.
  // At most maxIcpRms floors after ICP: a smooth surface laid flat on another at a wrong place leaves
  // 0.3 mm and more over a 0.11 mm floor.
  double maxIcpRms = 2.0;
  // Fraction of the overlap on which the frames agree within IcpParams::maxDistance after ICP, at
  // least: a right pair agrees almost everywhere (0.999 and more where measured); an RMS over the
  // few samples of a wrong one that happen to agree says nothing, and none agreeing gives no RMS.
  double minAgreement = 0.5;
  double acceptIcpRms = 1.6; // floors: a hypothesis refined to this RMS is taken without trying the next
  // The floor is taken as at least this (m): a noise-free grid's is 0, and its right fits leave µm.
  double minNoiseFloor = 1e-5;
  // ICP stops when an update moves no sample by more than this many floors (IcpParams::convergence,
  // here 5 µm over a 0.1 mm floor). Its last steps creep along the directions the texture barely
  // fixes: stopping at 1 µm took 1.5–2 times the iterations for the same P-P on the scenarios (at
  // 0.1 floors, manhole's was 1 µm worse).
  double icpConvergence = 0.05;
  // A registered fit is refined on the frames' own points (icpOnPoints), trimmed at pointIcpTrim
  // floors, each target plane at most pointIcpRoughness floors rough: a grid cell's height sits at
  // its centre, up to half a cell from its point. Over the 490 registered pairs of development
  // variety sweeps 1–70, mean P-P 0.079 → 0.022 mm.
  bool refineOnPoints = true;
  PointIcpParams pointIcp;
  double pointIcpTrim = 8;
  double pointIcpRoughness = 3;
  // More coarse hypotheses than this (dense correlation gives 24) are screened by ICP at the
  // pyramid's coarsest level alone, at most screenIterations; the best refineHypotheses distinct
  // fits of the screen, best first, are refined through the finer levels, and the rest of the screen's
  // distinct fits while the best so far must be distinct (over acceptIcpRms). The right fit settles
  // in 5–15 iterations of the screen and screens best or nearly, and the finer levels cost about
  // 10 times the coarsest.
  int refineHypotheses = 4;
  int screenIterations = 15;
  // A fit from the dense correlation up to maxDistinctIcpRms floors is also accepted when it is a
  // distinct optimum: at most distinctRatio of the RMS of the best other fit, one that ends more than
  // distinctDistance away (a frame corner); one from the cover rims, up to it always (the rim tells
  // the periods apart). Over a manhole cover's rib lattice the right fit gives 2.1–2.4 floors (the
  // ring gap is seen differently from each side) and the lattice's other periods 2.2 and more: where
  // the runner-up is as good, the pair is ambiguous and refused rather than guessed. Distinct among
  // the fits found is not distinct among all the lattice's periods, so the limit is kept near the
  // right fits: at 3.5, a fit 3 periods off at 2.75 floors was taken where the right one, 2.4 floors,
  // was never found.
  double maxDistinctIcpRms = 2.6;
  double distinctRatio = 0.8;
  double distinctDistance = 0.005; // m
  // m, ICP may move a frame corner this far from the coarse estimate, or farther where the frames'
  // band images correlate at least as well at the fit as at the estimate (bandCorrelation): a
  // correlation peak is blunt along a one-dimensional texture (tining, a marking's edge), and ICP
  // then slides 20–70 mm along it to the right fit, where a fit gone astray correlates near 0.
  double maxCoarseToFine = 0.02;
  // A pair whose frames both see a manhole cover's rim (findCoverRim; radii within rimTolerance)
  // is registered first from the rims' centres (its coarse estimate "cover rim"), and the fit must
  // keep them within rimTolerance: a rim seen over 60–200° of arc gives its centre within 2–6 mm,
  // and a cover's rib lattice repeats every 40 mm, so fits a period apart, which the surfaces alone
  // cannot tell apart, are told apart by the rim.
  bool coverRims = true;
  CoverRimParams rim;
  double rimTolerance = 0.01; // m
  // rad: a fit from the rims must leave at most distinctRatio of the RMS of itself turned this far
  // about the rim either way (2°: a rib lattice's ribs 0.3 m from the centre move 10 mm).
  double rimTurnProbe = 0.035;
  // m: a fit from the dense correlation must leave no more RMS than itself shifted this far along x
  // and along y, unrefined: over faint texture beside one-dimensional tining ICP may stop in a
  // shallow optimum a few millimetres from a better one.
  double shiftProbe = 0.003;
};

// How a pair's coarse estimate was found (POSES.json "coarse").
enum class CoarseMethod : std::uint8_t { None, CoverRim, Features, Correlation, Fpfh };
std::string_view coarseMethodName(CoarseMethod m); // "", "cover rim", "features", "correlation", "fpfh"

struct PairRegistration {
  bool registered = false;
  std::string reason;                                     // why not, when not registered
  CoarseMethod coarse = CoarseMethod::None;               // the last tried
  std::size_t matches = 0;                                // feature matches
  std::size_t inliers = 0;                                // RANSAC-consistent matches
  double coarseRms = 0;                                   // m, RANSAC inlier RMS
  double correlation = 0;                                 // best band-image correlation, when tried
  double icpRms = 0;                                      // m, point-to-plane RMS after ICP
  double noiseFloor = 0;                                  // m, the pair's (StitchParams::maxIcpRms)
  double overlap = 0;                                     // fraction of the frame over its predecessor
  RigidTransform toPrevious = RigidTransform::Identity(); // levelled frame i → levelled frame i − 1
};

struct StageTimes {
  double level = 0, raster = 0, features = 0, match = 0, ransac = 0, correlation = 0, icp = 0, merge = 0; // s
  double total() const { return level + raster + features + match + ransac + correlation + icp + merge; }
};

struct Section {
  std::vector<int> frames; // indices of its frames, in sweep order
  PointCloud cloud;        // merged points, z up, each point from one frame only
  HeightGrid grid;         // merged heights
  Attribute frameOfPoint{"frame", ScalarType::Int32, {}}; // which frame each point of `cloud` came from
  Attribute pointOfFrame{"point", ScalarType::Int32, {}}; // and its index in that frame's input
};

struct Stitched {
  std::vector<RigidTransform> poses;   // per frame: raw frame coordinates → its section's coordinates
  std::vector<int> sectionOf;          // per frame: index into `sections`
  std::vector<Levelling> levelling;    // per frame
  std::vector<PairRegistration> pairs; // pairs[i]: frame i onto frame i − 1 (pairs[0] unused)
  std::vector<std::string> notes;      // e.g. fewer wavelet levels than asked
  std::vector<Section> sections;
  StageTimes times;
};

// Every frame levelled, rasterised and described side by side, and each pair registered as soon as
// both its frames are (SweepStitcher's stages with no frame waiting); the stage times are scaled to
// the wall time they took together. Throws pave::Error when `frames` is empty or a frame has fewer
// than 3 points.
Stitched stitchFrames(const std::vector<PointCloud>& frames, const StitchParams& params = {});
// The same, taking the frames: each is dropped once levelled (a command that has no more use for
// them), and the memory it held serves the stitch's own grids.
Stitched stitchFrames(std::vector<PointCloud>&& frames, const StitchParams& params = {});

// A sweep stitched as its frames arrive (a camera's output, `pavecloud stitch --follow`): add()
// starts a frame's preparation (levelling, rasterising, describing) in the background, two frames
// side by side at most (it waits, taking part in the work, for the frame two before), and each
// registration once both its frames are prepared, so that only the merge is left for finish().
// stitchFrames is the same with every frame prepared side by side; here the stage times are each
// frame's and each registration's own, summed.
class SweepStitcher {
public:
  explicit SweepStitcher(StitchParams params = {});
  ~SweepStitcher();
  SweepStitcher(SweepStitcher&&) noexcept;
  SweepStitcher& operator=(SweepStitcher&&) noexcept;

  // The registrations finished since the last call, in frame order, each with its frame's index
  // (from 1: frame i onto frame i − 1). The stitcher keeps the frame until it is levelled (a caller
  // done with it moves it in). Throws what the preparation of an earlier frame threw.
  std::vector<std::pair<std::size_t, PairRegistration>> add(PointCloud frame);
  // Waits for the preparations and registrations in flight; the sections of the frames added. The
  // stitcher then starts a new sweep. Throws without frames, or what a preparation or a registration
  // threw.
  Stitched finish();

  struct State; // the pipeline, private to stitch.cpp (stitchFrames runs it with every frame in flight)

private:
  std::unique_ptr<State> state_;
};

} // namespace pave
