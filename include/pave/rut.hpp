// Rut segmentation (structured-light paper §2.3, "improved RANSAC–DBSCAN"; issue 5 items 1–4):
//   1. a reference surface of the intact pavement by RANSAC (Algorithm 1), refit by least squares
//      on its inliers (fit–reject–refit); the points lower than it are the rut candidates;
//   2. the candidates clustered by DBSCAN on x, y (§2.3.2 steps 1–8; Eps and MinPts by the best
//      silhouette, pave::chooseDbscanParams, or given);
//   3. each cluster measured and kept as a rut when it is long, wide, deep and continuous enough
//      (§2.3: "rutting depth, width, and continuity"); a rejected cluster keeps its own class where
//      it is one (a pothole: compact, deep, round; a crack: narrow, elongated), else it is noise;
//   4. every distress measured: depth, width, length, area, volume, perimeter, diameter, outline.
//
// Units: metres, m², m³; depths are vertical and positive downward. Frame: a z-up (levelled) cloud,
// by default the lane frame of pave::synth (x across the lane, y along it); every coordinate given
// or returned is in the cloud's local frame (world = PointCloud::origin + local), like
// PointCloud::x, y, z, so that a report adds the origin back once.
// Thread-safety: pure functions of their arguments, safe to call concurrently. They run parallel
// loops on TBB's default arena (limit it with tbb::global_control); results do not depend on the
// thread count, and every random choice takes a seed.
#pragma once

#include "pave/cluster.hpp"
#include "pave/core.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string_view>
#include <vector>

namespace pave {

// The classes of CONTRACT.md (LABELS.ply `int class`), the same values as synth::PointClass.
enum class DistressClass : std::int8_t { NotRoad = -1, Intact = 0, Rut = 1, Pothole = 2, Crack = 3 };
std::string_view distressClassName(DistressClass c); // "not_road", "intact", "rut", "pothole", "crack"

// ---------------------------------------------------------------------------------------------
// 1. Reference surface

// The height model of the intact pavement. X = x − centre.x, Y = y − centre.y, U = across·(X, Y).
enum class SurfaceModel : std::uint8_t {
  Plane,     // eq. (1): z = a + b X + c Y, the paper's model (a tilted or cross-sloped lane)
  Crowned,   // parabolic crown: z = a + b X + c Y + d U²
  CrownLine, // tangent crown, two planes meeting on the crown line: z = a + b X + c Y + d |U − u₀|
  Quadratic, // z = a + b X + c Y + d X² + e X Y + f Y² (a warped section, a vertical curve)
};
std::string_view surfaceModelName(SurfaceModel m); // "plane", "crowned", "crown-line", "quadratic"
int surfaceModelTerms(SurfaceModel m);             // coefficients, also the minimal RANSAC sample: 3, 4, 4, 6

struct ReferenceParams {
  SurfaceModel model = SurfaceModel::Plane;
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
  double candidateDepth = 0.001;    // m
  Eigen::Vector2d across{1.0, 0.0}; // xy direction across the lane (Crowned, CrownLine); lane frame x
  std::optional<double> crownAt;    // m, across·(x, y) of the crown line (CrownLine); default: fitted
  std::uint64_t seed = 1;           // hypotheses and samples
};

struct ReferenceSurface {
  SurfaceModel model = SurfaceModel::Plane;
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

  double height(double x, double y) const; // m, the surface at (x, y)
};

// Fits the reference surface to the points (x, y, z; z up), and the depth of every point below it.
// Throws pave::Error for fewer points than the model has terms, a non-finite coordinate, points on
// which no hypothesis is a proper height function (all collinear in xy), or a parameter out of range.
ReferenceSurface fitReferenceSurface(const PointsView& points, const ReferenceParams& params = {});

// ---------------------------------------------------------------------------------------------
// 2–4. Clusters, the rut filter and the measurements

// The rut filter (§2.3). Defaults: the ruts are 3–40 mm deep; a wheel-path rut is 0.2–1.2 m
// wide (synth::DistressRanges: 0.3–1.0 m nominal, a footprint widened by up to 20 % and by the
// centre line's wander along a long section, hence 1.5 m); it runs along the lane for metres, so a
// cluster is long when it spans the section along the lane, or is at least 0.5 m long and twice as
// long as wide (a compact depression as long as it is wide is a pothole).
struct RutFilter {
  double minLength = 0.5;     // m, along the axis
  double minElongation = 2.0; // length / width, for a cluster that does not span the section
  // Of the section's extent along the axis over the cluster's own strip across it (2nd–98th
  // percentile): long enough whatever the width. The strip's, not the whole section's, because a
  // stitched section's frames overhang one another along the lane (each placed with its own
  // jitter), so that a rut running the section's length where it lies is shorter than the section.
  double minSpan = 0.9;
  double minWidth = 0.2;   // m, across the axis (2nd–98th percentile extent)
  double maxWidth = 1.5;   // m
  double minDepth = 0.003; // m, max depth
  // Continuity: the mean width in bins along the axis may fall below minWidth over at most maxGap
  // between the first and the last bin that reaches it (a DBSCAN cluster has no empty gap wider than
  // Eps, but two blobs joined by a thin tail are not one rut).
  double maxGap = 0.1;         // m
  double continuityBin = 0.05; // m, bin length along the axis
  // A rut's transverse profile is a smooth bowl, mean / max depth ≈ 0.5 (0.53 for synth's
  // (1 − (2u/w)²)²); a sunk manhole cover with its deep ring gap is ≈ 0.1–0.2.
  double minFill = 0.3; // mean depth / max depth
  // A cluster long only by minSpan (not by minLength and minElongation) must also be deepest in the
  // middle, as a rut's cross-section: the mean depth over the middle third of its width over that
  // of the outer thirds (of the 2nd–98th percentile width of the candidates, deeper than
  // candidateDepth) ≈ 1.5 for the shallowest (3 mm) to 2.3 for the deepest (40 mm) of synth's
  // bowls. A manhole (a flat sunk cover, the deep ring gap at its rim) as long as a 0.6 m section
  // is 0.65–1.2; a flat-bottomed trench 1.0 (a rut when elongated).
  double minBowl = 1.3;
};

// A cluster that is not a rut is a pothole when compact, deep and round (UAV paper §3.3; potholes
// of 150–1000 mm and 15–100 mm in synth::DistressRanges; 10 mm allows for a rim below the truth's).
struct PotholeFilter {
  double minDiameter = 0.1;   // m
  double maxDiameter = 1.5;   // m
  double minDepth = 0.01;     // m, max depth
  double maxElongation = 2.5; // diameter / least caliper width
  double minFill = 0.3;       // mean depth / max depth (a bowl with steep walls: 0.5–0.9)
  double maxHoles = 0.5;      // holes / area (a manhole's ring gap encloses its cover: a hole)
};

// Else a crack when narrow and elongated (cracks are 3–25 mm wide: synth::DistressRanges).
struct CrackFilter {
  double maxWidth = 0.03;     // m, 2·area / perimeter
  double minLength = 0.1;     // m, perimeter / 2
  double minElongation = 5.0; // length / width
  double maxHoles = 1.0;      // holes / area (a manhole's ring gap is a closed ring, not a crack)
  // mean depth / the deepest cell mean (a crack's max depth, unfiltered): a crack's V or U section
  // fills 0.5–0.9; a manhole's sunk cover with the part of its deep ring gap the camera sees, whose
  // outline the ribs make long (and whose ring, not closed, leaves no hole), 0.1–0.2.
  double minFill = 0.25;
};

struct RutParams {
  ReferenceParams reference;
  // The depth raster: the mean depth of the points in cells of this side, median-filtered over
  // (2·smoothing + 1)² cells, so that texture (0.2–2 mm) does not fray a rut's edge where its depth
  // crosses candidateDepth. A point is a candidate when its cell's filtered depth exceeds
  // reference.candidateDepth, or its cell's mean depth exceeds strongDepth (narrow cracks and steep
  // pothole walls, which the median would remove). The same cells are the distresses' footprints.
  double cell = 0.005;        // m, 2–3 point spacings of a 1–2 mm section
  int smoothing = 1;          // cells, median-filter radius; 0: the cell means themselves
  double strongDepth = 0.003; // m
  // DBSCAN on the candidates' x, y. When `dbscan` is not given, Eps and MinPts are chosen by
  // pave::chooseDbscanParams (best silhouette, §2.3.2 step 1) on a seeded sample of dbscanSample
  // candidates, and the chosen Eps is carried to all n candidates at the same expected number of
  // neighbours: Eps·√(sample / n) (a sample is the same surface at a lower density). When no
  // candidate qualifies (fewer than two clusters, e.g. a single rut), MinPts = fallbackMinPts with
  // its density-based Eps (pave::suggestEps).
  std::optional<DbscanParams> dbscan;
  // The search grid: MinPts of 5–20 with Eps of 1–2 times the density-based Eps, so that a point
  // inside a cluster expects at least MinPts / 0.78 neighbours (pave::EpsParams::coreFraction) and
  // stays a core point on a regular grid of points, where no chance crowding makes up a shortfall;
  // the largest Eps is then ≈ 6 point spacings, below the few centimetres between two distresses.
  // Fewer silhouette samples than pave::SilhouetteParams' defaults: the candidates make a few large
  // clusters, whose mean distances 500 points estimate well, and the search runs on every section.
  DbscanSearchParams dbscanSearch{.eps = {},
                                  .minPts = {5, 10, 20},
                                  .epsFactors = {1.0, 1.5, 2.0},
                                  .maxNoiseFraction = 0.5,
                                  .silhouette = {.sampleSize = 1000, .clusterSample = 500, .seed = 1}};
  std::size_t dbscanSample = 20000; // candidates
  int fallbackMinPts = 10;          // points
  std::uint64_t seed = 1;           // the DBSCAN sample
  // The direction ruts run in: length is measured along it and width across it. Default the lane
  // frame's y; nullopt: each cluster's principal axis in xy (PCA), for clouds in another frame.
  std::optional<Eigen::Vector2d> laneAxis = Eigen::Vector2d(0.0, 1.0);
  RutFilter rut;
  PotholeFilter pothole;
  CrackFilter crack;
  double outlineTolerance = 0.0025; // m, Douglas–Peucker tolerance of the reported polygon
};

// One cluster of candidates, measured, with its class.
//
// Footprint: the depth-raster cells that hold a point of the cluster. area = cells · cell²;
// volume = Σ cell² · max(0, cell's mean depth) (∫ depth dA); meanDepth = volume / area; maxDepth =
// the deepest median-filtered cell (see RutParams::cell: texture and noise averaged out of the
// deepest point, and a lone deep void ignored), for a crack the deepest cell mean. The outline
// is the marching-squares contour of the footprint (the midpoints of its boundary cell edges):
// outer rings, simplified by outlineTolerance (Douglas–Peucker), give the perimeter (their length:
// the staircase itself is ≈ 6 % longer than the outline it samples) and the polygon (the largest,
// counter-clockwise). diameter = the largest distance between two outline points.
// length and width follow synth::DistressTruth: a rut's length is its extent along the axis and its
// width area / length; a pothole's length is its diameter and its width its least caliper width; a
// crack's length is perimeter / 2 (its centre lines, both sides counted once) and its width
// 2·area / perimeter.
struct Distress {
  int id = 0;                                         // 1, 2, … in the report; 0 for a rejected cluster
  DistressClass cls = DistressClass::Intact;          // Intact for a rejected cluster (noise)
  int cluster = 0;                                    // DBSCAN label
  std::size_t points = 0;                             // candidate points in the cluster
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero(); // m, mean of the cluster's points
  double maxDepth = 0;                                // m
  double meanDepth = 0;                               // m
  double width = 0;                                   // m
  double length = 0;                                  // m
  double area = 0;                                    // m²
  double volume = 0;                                  // m³
  double perimeter = 0;                               // m
  double diameter = 0;                                // m
  double holes = 0;                                   // m², inside the outline, not in the footprint
  std::vector<Eigen::Vector2d> polygon;               // m, outline, counter-clockwise, not closed
  // What the filter looked at.
  Eigen::Vector2d axis{0.0, 1.0};          // unit xy direction of the length (laneAxis or PCA)
  Eigen::Vector2d principalAxis{0.0, 1.0}; // unit xy major axis of the points (PCA)
  double extentAlong = 0;                  // m, extent of the points along `axis`
  double extentAcross = 0;                 // m, 2nd–98th percentile extent across `axis`
  double sectionSpan = 0;  // m, the section's extent along `axis` over that strip (0: not needed, elongated)
  double bowl = 0;         // mean depth over the middle third of the width / over the outer thirds
  double maxGap = 0;       // m, longest stretch narrower than the rut filter's minWidth
  double maxCellDepth = 0; // m, the deepest cell mean (unfiltered)
  double caliperWidth = 0; // m, least width of the outline's convex hull
  double elongation = 0;   // diameter / caliperWidth
};

struct RutTimings {
  double reference = 0;  // s, RANSAC and the depth of every point
  double candidates = 0; // s, depth raster and the candidates
  double choice = 0;     // s, Eps and MinPts by the silhouette on the sample
  double dbscan = 0;     // s, DBSCAN on all candidates
  double measure = 0;    // s, cluster measurements, the filter and the labels
  double total = 0;      // s
};

struct RutSegmentation {
  ReferenceSurface reference;
  std::size_t candidates = 0; // points
  DbscanParams dbscan;        // what was run on the candidates
  // Of the chosen candidate, on the sample; NaN when the parameters were given or fallen back on.
  double silhouette = std::numeric_limits<double>::quiet_NaN();
  DbscanChoice dbscanChoice;             // the silhouette table (Eps of the sample), empty when given
  int clusters = 0;                      // DBSCAN clusters
  std::vector<DistressClass> pointClass; // per input point (CONTRACT.md class)
  std::vector<int> pointDistress;        // per input point: Distress::id, 0 none
  std::vector<Distress> distresses;      // ids 1, 2, … in DBSCAN cluster order
  std::vector<Distress> rejected;        // clusters kept as intact (noise), id 0
  RutTimings timings;
};

// The whole of §2.3 on a z-up section (metres, local coordinates). Every point is road (no class
// NotRoad): extract the road first for a cloud with kerbs and verges. Throws pave::Error on bad
// parameters or input (see fitReferenceSurface); a section without distress gives no distresses.
RutSegmentation segmentRuts(const PointCloud& cloud, const RutParams& params = {});

} // namespace pave
