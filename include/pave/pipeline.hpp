// The pipeline module: the two papers' detections end to end, and the run `pavecloud detect`
// calls. In the order data flows: rut segmentation (structured-light paper §2.3, improved
// RANSAC–DBSCAN); what a detection returns; the UAV paper's verticality detection; the
// end-to-end run (orientation, method, profiles).
#pragma once

#include "pave/cluster.hpp"
#include "pave/core.hpp"
#include "pave/level.hpp"
#include "pave/measure.hpp"
#include "pave/segment.hpp"
#include "pave/surface.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace pave {

// ==== Rut segmentation ===========================================================================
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

// ==== Detection results ==========================================================================
// What a detection returns, whichever method ran (rut segmentation above, verticality below): the distresses
// and every point's class, how the cloud was oriented, the rut depths per profile and interval. Units:
// metres. Results are in the frame the detection worked in (z up, metres): `toLevelled` maps the input's
// world coordinates there, and the reports map them back.

enum class DetectMethod : std::uint8_t {
  Auto,         // verticality for a cloud in a CRS or a scene with more than road, else ransac-dbscan
  RansacDbscan, // the structured-light paper's improved RANSAC–DBSCAN (§2.3)
  Verticality,  // the UAV paper's road extraction and distress detection (§3.2–3.3)
};
std::string_view detectMethodName(DetectMethod m); // "auto", "ransac-dbscan", "verticality"

// Which way is up in the input (DetectParams::up).
enum class UpAxis : std::uint8_t { Auto, PlusX, MinusX, PlusY, MinusY, PlusZ, MinusZ };
std::string_view upAxisName(UpAxis a); // "auto", "x", "-x", "y", "-y", "z", "-z"

enum class Orientation : std::uint8_t {
  ZUp,         // z up as given (a CRS, --up z, or a dominant plane within levelAbove of level)
  CameraFrame, // z = ±range of a sensor at the origin: levelled, the sensor's side up
  Levelled,    // its dominant plane turned level (y up from a phone, any tilt): the side of the
               // sensor where the origin is one, else that of the axis nearest the plane's normal
  AxisUp,      // --up names another axis: turned so that it is z, used as it is
};
std::string_view orientationName(Orientation o); // "z_up", "camera_frame", "levelled", "axis_up"

struct DetectTimings {
  double orient = 0, segment = 0, profiles = 0; // s
  double total() const { return orient + segment + profiles; }
};

struct Detection {
  DetectMethod method = DetectMethod::RansacDbscan; // the method that ran
  Orientation orientation = Orientation::ZUp;
  std::string orientationNote; // what was done to the cloud, for the report
  DominantPlane plane;         // of the input
  // Input world → the frame of the results: the CRS's units to metres, then a rotation. A point's
  // input coordinates are toLevelled.inverse() · (origin + local).
  Eigen::Affine3d toLevelled = Eigen::Affine3d::Identity();
  Eigen::Vector3d origin = Eigen::Vector3d::Zero(); // m, results' world = origin + their local xyz
  RutSegmentation segmentation;                     // per input point, in input order
  std::vector<Severity> severity;                   // per segmentation.distresses entry
  std::vector<ProfileRuts> profiles;                // straightedge and wire per profile
  std::vector<RutInterval> intervals;
  // What the profiles were taken from, for maps and plots: the height raster of the results' frame
  // (x0, y0 in its world xy; heights local, world z = origin.z + z), the profiles themselves, and
  // the lane frame they were taken in (origin resolved, `along` a unit vector).
  HeightGrid grid;
  std::vector<TransverseProfile> transverse;
  ProfileParams lane;
  DetectTimings timings;
};

// ==== Verticality detection (UAV paper) ==========================================================
// The UAV photogrammetry method end to end (Biçici & Zeybek 2021, §3.2–3.3, Fig. 7; issue 6), what
// `pavecloud detect --method verticality` runs: normals and verticality, road extraction, distress
// points, DBSCAN, measurement, classes and severity. Part of the pipeline module (pipeline.hpp).
//
// Units: metres; depths vertical, positive downward. Frame: the cloud's local coordinates, z up, a
// projected CRS (never degrees). Results: `detection` is in the cloud's own frame (toLevelled is the
// identity), ready for writeReport / writeLabels. Thread-safety: a pure function (TBB inside);
// results do not depend on the thread count.

// How distress points are picked from the road.
enum class CandidateRule : std::uint8_t {
  // The automatic threshold (the default): depth below the robust local surface, per cell of a
  // raster (median of 3 × 3 cell means), deeper than depthSigmas robust σ of those depths over the
  // road (pave::depthCandidates, above). Measured on synth roads: it finds every distress the
  // acceptance asks for and outlines it where it is, whereas verticality marks the walls of a
  // distress and also every steep grain.
  Depth,
  // The paper's (§3.3, Fig. 8): points whose verticality (against the local surface) exceeds the
  // value the CDF of the road's verticality reaches at cdfProbability (pave::verticalityCdfThreshold
  // and pave::verticalityCandidates, surface.hpp).
  VerticalityCdf,
};
std::string_view candidateRuleName(CandidateRule r); // "depth", "verticality-cdf"

struct VerticalityParams {
  double normalRadius = 0;          // m; 0: normalRadiusSpacings point spacings
  double normalRadiusSpacings = 15; // paper Table 5: 75 mm at 5 mm … 300 mm at 20 mm spacing
  int normalReach = 8;              // cells, gridNormals' reach
  double minNeighbours = 20;        // expected points within the radius, at least (else too sparse)
  double maxSpacing = 0.05;         // m, a sparser cloud cannot show a 0.1 m wide distress
  RoadExtractionParams road;        // road.grow is replaced by the normal radius
  ReferenceParams reference;        // of the road points: RANSAC and the intact surface
  CandidateRule rule = CandidateRule::Depth;
  double cdfProbability = 0.90; // paper §3.3: 90 % of the road intact
  // Depth rule: deeper than depthSigmas robust σ of the intact road's filtered cells
  // (SurfaceNoise::cellSigma), or, cell by cell, strongSigmas σ of its plain cell means (narrow
  // cracks, which the median removes); never shallower than minCandidateDepth.
  double depthSigmas = 3.0;         // robust σ
  double strongSigmas = 4.0;        // robust σ
  double minCandidateDepth = 0.002; // m
  double cell = 0;                  // m, depth raster; 0: 2 point spacings, at least 5 mm
  // DBSCAN on the candidates' x, y; default: Eps = 5 point spacings (0.1 m at the paper's 20 mm),
  // clamped to 2.5–10 cm, and MinPts for coreFraction of the points expected within it (the
  // automatic choice the paper proposes, §6). Given: the paper's 0.1 m and 50.
  std::optional<DbscanParams> dbscan;
  double coreFraction = 0.5;
  // The clusters' measures and classes (measure.hpp); each cluster's own principal axis. Crack
  // pieces in line are linked across 0.3 m: at 5–20 mm spacing and σ 2–5 mm a crack 10–20 mm wide
  // is seen in pieces, the gaps between them as long as the pieces.
  MeasureParams measure{
      .laneAxis = std::nullopt, .rut = {}, .pothole = {}, .crack = CrackFilter{.linkGap = 0.3}};
};

struct UavTimings {
  double normals = 0, road = 0, candidates = 0, dbscan = 0, measure = 0; // s
  double total() const { return normals + road + candidates + dbscan + measure; }
};

struct UavDetection {
  Detection detection;        // REPORT.json / LABELS.ply ready: distresses, classes, severity (LTPP)
  std::vector<Severity> astm; // per detection.segmentation.distresses entry: ASTM D6433 (potholes)
  RoadExtraction road;
  double spacing = 0;      // m, mean point spacing (pave::cloudStats)
  double density = 0;      // points per m²
  double normalRadius = 0; // m
  double cell = 0;         // m, the depth raster's
  CandidateRule rule = CandidateRule::Depth;
  double threshold = 0;                  // the candidate threshold: verticality, or m of depth
  SurfaceNoise noise;                    // of the intact road on the depth raster
  std::vector<std::uint32_t> candidates; // point indices, ascending
  DbscanParams dbscan;
  UavTimings timings;
};

// Throws pave::Error for an empty cloud, coordinates in degrees (a geographic CRS, or no CRS and a
// footprint of a few thousandths of a degree), a cloud too sparse for the normal radius or for
// distress, and a cloud without a road (see extractRoad).
UavDetection detectByVerticality(const PointCloud& cloud, const VerticalityParams& params = {});

// Whether `detect --method auto` should run the verticality method: a scene with more than road in
// it (kerbs, walls, verges, trees: in more than 5 % of its 1 m tiles the heights spread over more than
// 0.1 m), or a cloud in a CRS wider than a lane (4.5 m across its least width). Not the point spacing,
// nor a CRS alone: a 4 mm hand-held scan of a pothole, or a georeferenced lane, is a patch of road.
bool looksLikeUavCloud(const PointCloud& cloud);

// ==== The end-to-end run =========================================================================
// The end-to-end run `pavecloud detect` calls: a cloud in, every result out, no files.
//
// detectDistresses: the cloud is taken into metres (a CRS in feet), oriented (DetectParams::up: a
// camera frame or a tilted scan levelled, a y-up phone scan turned z up, a wall refused where up is
// known), its distresses detected by the method (the structured-light paper's improved RANSAC–DBSCAN,
// or the UAV paper's verticality method for a survey with more than road in it) and measured, and
// transverse profiles give rut depth by straightedge and wire per wheel path with per-interval
// summaries. Results are in the levelled frame; `toLevelled` maps the input's world coordinates there.
// Units: metres. Thread-safety: pure functions (TBB inside).

struct DetectParams {
  DetectMethod method = DetectMethod::Auto;
  // Orientation: up as named, or (auto) z up where the cloud has a CRS, else found from its dominant
  // plane: a camera frame is levelled the sensor's side up, a plane tilted more than levelAbove is
  // turned level. The wall refusal (maxRoadTilt) stands where z is up by a CRS or by --up.
  UpAxis up = UpAxis::Auto;
  double levelAbove = 0.1745; // rad (10°): steeper than any road's grade, a dominant plane is not z up
  DominantPlaneParams plane;
  double maxRoadTilt = 0.5236;   // rad (30°): a steeper dominant plane is no road (a wall)
  double minRoadFraction = 0.2;  // of the points on the dominant plane, at least (else a tree, rubble)
  double cameraMinRange = 0.1;   // m, a camera frame's plane lies this far from the origin, at least,
  double cameraMaxRange = 20;    // m, and at most, and the optical axis meets it inside the cloud
  double cameraMaxTilt = 0.7854; // rad (45°), between the optical axis and the road's normal, at most
  LevelParams level;             // levelling of a camera frame
  RutParams ruts;                // method ransac-dbscan
  VerticalityParams uav;         // method verticality
  double profileCell = 0.002;    // m, raster for the transverse profiles
  ProfileParams profiles;        // along = ruts.laneAxis when that is given
  RutDepthParams rutDepth;
  RutSummaryParams summary;
};

// Throws pave::Error for an empty cloud, non-finite coordinates, or a cloud without a dominant road
// surface (the message says what was found instead).
Detection detectDistresses(const PointCloud& cloud, const DetectParams& params = {});

} // namespace pave
