// Frame registration (structured-light paper §2.2): matched cell pairs from wavelet texture
// features, the rigid motion by SVD (Kabsch, §2.2.3) made robust by RANSAC, refined by
// point-to-plane ICP on the height grids.
//
// Frames are levelled (z up, metres) before registration; a transform maps source (frame i)
// coordinates into target (frame i − 1) coordinates. Thread-safety: pure functions; internal
// TBB loops give results independent of the thread count.
#pragma once

#include "pave/core.hpp"
#include "pave/wavelet.hpp"

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace pave {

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
  int stride = 2;                       // use every stride-th source cell along rows and columns
  double maxDistance = 0.004;           // m, point-to-plane residuals beyond this are ignored (trimmed)
  double convergence = 1e-6; // m or rad, stop when the update is smaller (1 µm: a tenth of the noise)
  double maxSlope = 0.5;     // target cells steeper than this (|∇z|) are edges, not planes
};

struct IcpResult {
  RigidTransform transform = RigidTransform::Identity(); // source → target
  double rms = 0;            // m, RMS point-to-plane residual of the used samples, finest level
  double overlap = 0;        // fraction of source samples over target cells (finest level)
  double medianResidual = 0; // m, median |point-to-plane residual| of those samples, untrimmed
  std::size_t samples = 0;   // samples used at the finest level
  int iterations = 0;        // in all
};

// Point-to-plane ICP of a source height grid onto a target height grid from `initial`. The target
// is a surface: a source point's partner is the target height under it, its plane the target's
// local gradient, so no neighbour search is needed (2.5D data).
IcpResult icpPointToPlane(const HeightGrid& source, const HeightGrid& target, const RigidTransform& initial,
                          const IcpParams& params = {});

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
};

struct CorrelationPeak {
  RigidTransform transform = RigidTransform::Identity(); // source → target: a turn about z and a shift
  double score = 0;                                      // normalised cross-correlation, −1..1
  double overlap = 0;                                    // fraction of the source cells over the target
  double yaw = 0;                                        // rad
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

// A manhole cover's rim as a landmark (where a cover's regular rib pattern fills the overlap, fits a
// period apart are equally good, but each frame sees the rim's circle): the deep, narrow gap
// between cover and frame, as trench cells fitted by a circle.
struct CoverRimParams {
  double trenchDepth = 0.006; // m, a gap cell is this much lower than both cells trenchReach away
  double trenchReach = 0.006; // m, (along the row or the column): deeper than ribs or texture
  double minRadius = 0.2;     // m, covers 0.4 to 1 m across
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

} // namespace pave
