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
#include "pave/distress.hpp"
#include "pave/reference.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string_view>
#include <vector>

namespace pave {

struct RutParams {
  ReferenceParams reference;
  // The depth raster: the mean depth of the points in cells of this side, median-filtered over
  // (2·smoothing + 1)² cells, so that texture (0.2–2 mm) does not fray a rut's edge where its depth
  // crosses candidateDepth. A point is a candidate when its cell's filtered depth exceeds
  // reference.candidateDepth, or its cell's mean depth exceeds strongDepth (narrow cracks and steep
  // pothole walls, which the median would remove). The same cells are the distresses' footprints.
  double cell = 0.005;        // m, 2–3 point spacings of a 1–2 mm section; at least 2 spacings of any
  int smoothing = 1;          // cells, median-filter radius; 0: the cell means themselves
  double strongDepth = 0.003; // m
  // Thresholds from the cloud's own noise: the candidate depth is at least candidateSigmas robust σ
  // of the intact surface's filtered cells (SurfaceNoise::cellSigma), the strong depth at least
  // strongSigmas σ of its plain cell means; candidateDepth and strongDepth are the floors.
  double candidateSigmas = 4;
  double strongSigmas = 4;
  // A rut's extent grows to where its filtered depth falls below extentSigmas σ (or the floor).
  double extentSigmas = 2;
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
  MeasureParams measure; // the clusters' measures and classes (lane axis, rut, pothole and crack rules)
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
  SurfaceNoise noise;
  double candidateDepth = 0;  // m, the thresholds used (RutParams: floors and noise)
  double strongDepth = 0;     // m
  double spacing = 0;         // m, the cloud's mean point spacing (cloudStats), which sets the raster cell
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

// The candidates (§2.3.1; also the UAV method's depth rule, CandidateRule::Depth): per point of the
// raster (DepthRaster::cellOf), 1 where its cell's median-filtered depth exceeds candidateDepth or its
// cell's plain mean depth exceeds strongDepth (a narrow crack, which the median removes), 0 elsewhere
// and for a point without a cell (not road). Depths in m below the reference, positive downward.
std::vector<std::uint8_t> depthCandidates(const DepthRaster& raster, double candidateDepth,
                                          double strongDepth);

// The whole of §2.3 on a z-up section (metres, local coordinates). Every point is road (no class
// NotRoad): extract the road first for a cloud with kerbs and verges. Throws pave::Error on bad
// parameters or input (see fitReferenceSurface); a section without distress gives no distresses.
RutSegmentation segmentRuts(const PointCloud& cloud, const RutParams& params = {});

} // namespace pave
