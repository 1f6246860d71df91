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
#pragma once

#include "pave/core.hpp"
#include "pave/registration.hpp"

#include <cstddef>
#include <numbers>
#include <span>
#include <vector>

namespace pave {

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

} // namespace pave
