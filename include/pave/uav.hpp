// The UAV photogrammetry method end to end (Biçici & Zeybek 2021, §3.2–3.3, Fig. 7; issue 6), what
// `pavecloud detect --method verticality` runs: normals and verticality, road extraction, distress
// points, DBSCAN, measurement, classes and severity. Part of the pipeline module (pipeline.hpp).
//
// Units: metres; depths vertical, positive downward. Frame: the cloud's local coordinates, z up, a
// projected CRS (never degrees). Results: `detection` is in the cloud's own frame (toLevelled is the
// identity), ready for writeReport / writeLabels. Thread-safety: a pure function (TBB inside);
// results do not depend on the thread count.
#pragma once

#include "pave/detection.hpp"
#include "pave/distress.hpp"
#include "pave/surface.hpp"

#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

namespace pave {

// How distress points are picked from the road.
enum class CandidateRule : std::uint8_t {
  // The automatic threshold (the default): depth below the robust local surface, per cell of a
  // raster (median of 3 × 3 cell means), deeper than depthSigmas robust σ of those depths over the
  // road (pave::depthCandidates, rut.hpp). Measured on synth roads: it finds every distress the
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
  // The clusters' measures and classes (distress.hpp); each cluster's own principal axis. Crack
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

} // namespace pave
