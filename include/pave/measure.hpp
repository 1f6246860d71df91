// The measure module: what pavement engineers report. Severity bands (LTPP, ASTM D6433); transverse
// profiles with rut depth by straightedge and wire and per-interval summaries; every distress's
// measures (depth, width, length, area, volume, perimeter, diameter, outline) and class.
#pragma once

#include "pave/core.hpp"
#include "pave/segment.hpp"

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

namespace pave {

// ==== Severity ===================================================================================
// Distress severity as pavement engineers rate it.
//
// Ruts: ASTM D6433 (PCI) rutting bands on the mean rut depth (pave::rutSeverity, None
// below 6 mm).
// Potholes: LTPP Distress Identification Manual (FHWA-HRT-13-092), by maximum depth: low ≤ 25 mm,
// moderate > 25–50 mm, high > 50 mm. Cracks: LTPP, by mean width: low ≤ 6 mm, moderate > 6–19 mm,
// high > 19 mm. Units: metres. Thread-safe: pure functions.

enum class Severity : std::uint8_t { None, Low, Moderate, High };

std::string_view severityName(Severity s); // "none", "low", "moderate", "high"

struct PotholeSeverityBands {
  double moderate = 0.025; // m, max depths above this are moderate
  double high = 0.050;     // m, max depths above this are high
};
Severity potholeSeverity(double maxDepth, const PotholeSeverityBands& bands = {});

struct CrackSeverityBands {
  double moderate = 0.006; // m, mean widths above this are moderate
  double high = 0.019;     // m, mean widths above this are high
};
Severity crackSeverity(double width, const CrackSeverityBands& bands = {});

// ASTM D6433 pothole severity from the max depth and the diameter (Table: depth 13–25, 25–50, > 50 mm ×
// diameter 100–200, 200–450, 450–750 mm). A pothole wider than 750 mm rates medium up to 25 mm deep
// and high beyond; None below 13 mm deep or 100 mm across (not a pothole by D6433).
Severity potholeSeverityAstm(double maxDepth, double diameter);

// PCI rutting severity (ASTM D6433, distress "rutting"; the US Army TM 5-623 alike), rated by the
// mean rut depth under a straightedge: L 6–13 mm (1/4–1/2 in), M > 13–25 mm, H > 25 mm. Below
// 6 mm the PCI records no rutting.
struct RutSeverityBands {
  double low = 0.006;      // m, least mean depth rated low
  double moderate = 0.013; // m, mean depths above this are moderate
  double high = 0.025;     // m, mean depths above this are high
};

Severity rutSeverity(double meanDepth, const RutSeverityBands& bands = {});

// ==== Transverse profiles and rut depth ==========================================================
// Transverse profiles and rut depth (issue 5 item 4): profiles across the lane taken from a
// HeightGrid; rut depth per wheel path by the straightedge (ASTM E1703/E1703M, done on a measured
// profile; the 1.8 m straightedge of the LTPP transverse-profile indices, FHWA-RD-01-024) and by the
// wire line, a taut string over the whole profile (FHWA-RD-01-024; AASHTO R 48); interval summaries
// rated by the rutting severity bands of the Pavement Condition Index (ASTM D6433).
//
// Units: metres. Frame: a profile's stations u run across the lane, its heights z are up (take
// profiles from a levelled, z-up grid); positions run along the lane. Seen facing along the lane,
// u grows to the right, so the left wheel path has the smaller stations. Depths are vertical.
// Thread-safety: pure functions of their arguments, safe to call concurrently. transverseProfiles
// and profileRuts run in parallel on TBB's default arena; results do not depend on the thread count.

// Heights sampled at stations across the lane.
struct TransverseProfile {
  double position = 0;   // m, along the lane from ProfileParams::origin
  std::vector<double> u; // m, stations across the lane, strictly increasing
  std::vector<double> z; // m, one height per station, NaN = no sample
};

struct ProfileParams {
  // The lane frame: world xy = origin + position·along + u·across, where across is `along` turned
  // 90° clockwise (along +y gives across +x). Any orientation; `along` is normalised here.
  std::optional<Eigen::Vector2d> origin;         // m, world xy; default the grid corner (x0, y0)
  Eigen::Vector2d along = Eigen::Vector2d(0, 1); // direction of the lane
  double spacing = 0.1;                          // m, between profiles, at whole multiples of it
  double step = 0; // m, between stations (at multiples of it) and band lines; 0 = the cell
  double band = 0; // m, length along the lane averaged into each profile; 0 = one line
};

// Profiles every `spacing` along the lane over the grid, each sampled by bilinear interpolation
// (HeightGrid::bilinear) as the mean over the band's lines; a station where a line of the band has
// no sample (off the grid, next to an empty cell) is NaN. Each profile is cut to its first and
// last sample; profiles without any are left out. Throws pave::Error for a zero or non-finite
// direction, spacing ≤ 0, step or band < 0, or more than 10⁹ samples.
std::vector<TransverseProfile> transverseProfiles(const HeightGrid& grid, const ProfileParams& params = {});

// Stations [begin, end] across the lane.
struct StationRange {
  double begin = 0, end = 0; // m
};

struct RutDepthParams {
  double straightedge = 1.8; // m, straightedge length (FHWA-RD-01-024: 1.8 m)
  // m, the widest gap between samples a straightedge may rest across (5 % of 1.8 m): a longer gap
  // splits the profile, and next to it, as at the profile's ends, the straightedge rests on the
  // shorter span that has data. The wire spans every gap.
  double maxGap = 0.09;
  // The wheel paths; nullopt: the left and the right half of the span of the samples.
  std::optional<StationRange> left, right;
};

// The rut depth in one wheel path.
struct RutDepth {
  double depth = std::numeric_limits<double>::quiet_NaN();   // m, ≥ 0; NaN: no sample in the path
  double station = std::numeric_limits<double>::quiet_NaN(); // m, the deepest point
  // m, the samples the straightedge (wire) rests on either side of the deepest point; both equal
  // `station` when that is itself the highest point around
  double supportLeft = std::numeric_limits<double>::quiet_NaN();
  double supportRight = std::numeric_limits<double>::quiet_NaN();

  bool measured() const { return !std::isnan(depth); }
};

struct WheelPathRuts {
  RutDepth left, right;
};

// Straightedge rut depth: the largest vertical distance from a straightedge of the given length,
// resting on two samples with no sample above it between them, down to a sample under it in the
// wheel path, over every position of the straightedge. Exact; O(n log² n) for n samples. Throws
// pave::Error for u and z of different lengths, u not finite and strictly increasing, z infinite,
// straightedge ≤ 0, maxGap < 0 or a wheel path with end < begin.
WheelPathRuts straightedgeRuts(const TransverseProfile& profile, const RutDepthParams& params = {});

// The wire line: the upper convex hull of the samples, held on the highest points like a taut
// string; its rut depth is the largest vertical distance from the wire down to a sample in the path.
struct Wire {
  std::vector<double> u, z; // m, the wire's vertices (samples), by station
  WheelPathRuts ruts;
};

// O(n); `straightedge` and `maxGap` play no part. Throws pave::Error for a bad profile or wheel
// path, as straightedgeRuts.
Wire wireRuts(const TransverseProfile& profile, const RutDepthParams& params = {});

// Both rut depths of one profile.
struct ProfileRuts {
  double position = 0; // m, along the lane
  WheelPathRuts straightedge, wire;
};

// straightedgeRuts and wireRuts of every profile, in parallel.
std::vector<ProfileRuts> profileRuts(std::span<const TransverseProfile> profiles,
                                     const RutDepthParams& params = {});

enum class RutMethod : std::uint8_t { Straightedge, Wire };

struct RutSummaryParams {
  double interval = 10; // m, along the lane; interval k holds positions in [k·interval, (k+1)·interval)
  RutSeverityBands bands;
  RutMethod severityFrom = RutMethod::Straightedge; // ASTM D6433 measures under a straightedge
};

// One wheel path over one interval.
struct WheelPathSummary {
  std::size_t count = 0; // profiles with both depths measured in this wheel path
  double meanStraightedge = std::numeric_limits<double>::quiet_NaN(); // m
  double maxStraightedge = std::numeric_limits<double>::quiet_NaN();  // m
  double meanWire = std::numeric_limits<double>::quiet_NaN();         // m
  double maxWire = std::numeric_limits<double>::quiet_NaN();          // m
  std::optional<Severity> severity; // from the mean depth; nullopt when count is 0
};

struct RutInterval {
  double begin = 0, end = 0; // m, along the lane
  std::size_t profiles = 0;  // profiles whose position falls in [begin, end)
  WheelPathSummary left, right;
};

// The intervals that hold at least one profile, by position. Throws pave::Error for an interval
// ≤ 0 or a position that is not finite.
std::vector<RutInterval> rutSummaries(std::span<const ProfileRuts> ruts, const RutSummaryParams& params = {});

// ==== Distress measures and class ================================================================
// Distress as every detection path measures, classes and reports it (issue 14 items 3, 4 and 7):
// one cluster of candidate points on a z-up road, its footprint on the depth raster, its outline,
// its depth and volume against the intact surface at its rim, its class by the rules pavement
// engineers use (LTPP Distress Identification Manual, ASTM D6433), and its severity.
//
//   rut      a longitudinal depression along a wheel path: 0.2–1.5 m wide, elongated along the
//            lane or, in a lane-wide section too short to show its length, spanning the section
//            with a bowl-shaped cross-section; never in a cloud too narrow to show a wheel path;
//   pothole  a bowl at least 0.15 m across (LTPP's minimum plan dimension) with steep walls;
//   crack    narrow, long, deeper than the noise; pieces along one line across short gaps are one.
//
// Units: metres, m², m³; depths vertical, positive downward. Frame: a z-up cloud's local
// coordinates (world = origin + local). Thread-safety: pure functions, safe to call concurrently.

// ---------------------------------------------------------------------------------------------
// The rules

// A rut (structured-light paper §2.3: "rutting depth, width, and continuity"). Defaults: ruts are
// 3–40 mm deep and 0.3–1.0 m wide (a footprint widened by heave and by the centre line's wander
// along a long section, hence 1.5 m); one is long when it is at least 0.5 m long and twice as long
// as wide, or when it spans a lane-wide section along the lane (a stitched section may be only
// 0.6 m long): then it must also be a bowl across, and the cloud wide enough to show intact road on
// both of its sides (a depression filling a small frame is not shown to be a rut).
struct RutFilter {
  double minLength = 0.5;     // m, along the axis
  double minElongation = 2.0; // length / width, for a cluster that does not span the section
  // Of the section's extent along the axis over the cluster's own strip across it (2nd–98th
  // percentile): long enough whatever the width. The strip's, not the whole section's, because a
  // stitched section's frames overhang one another along the lane (each placed with its own
  // jitter), so that a rut running the section's length where it lies is shorter than the section.
  double minSpan = 0.9;
  double minSpanLength = 0.5;  // m, a cluster spanning a section shorter than this is not shown to be long
  double minCloudWidths = 2.0; // the cloud across the axis, in the cluster's widths, for a spanning rut
  double minWidth = 0.2;       // m, across the axis (2nd–98th percentile extent)
  double maxWidth = 1.5;       // m
  double minDepth = 0.003;     // m, max depth
  // Continuity: the mean width in bins along the axis may fall below minWidth over at most maxGap
  // between the first and the last bin that reaches it (a DBSCAN cluster has no empty gap wider than
  // Eps, but two blobs joined by a thin tail are not one rut).
  // A longer gap is what lies in the rut's path (a manhole cover, a pothole) where the rut runs on at
  // least minLength on both of its sides.
  double maxGap = 0.1;         // m
  double continuityBin = 0.05; // m, bin length along the axis
  // A rut's transverse profile is a smooth bowl, mean / max depth ≈ 0.5 (0.53 for synth's
  // (1 − (2u/w)²)²); a sunk manhole cover with its deep ring gap is ≈ 0.1–0.2.
  double minFill = 0.3; // mean depth / max depth
  // A cluster long only by minSpan must also be deepest in the middle, as a rut's cross-section: the
  // mean depth over the middle third of its width over that of the outer thirds ≈ 1.5 for the
  // shallowest (3 mm) to 2.3 for the deepest (40 mm) of synth's bowls. A manhole (a flat sunk cover,
  // the deep ring gap at its rim) as long as a 0.6 m section is 0.65–1.2; a flat-bottomed trench 1.0.
  double minBowl = 1.3;
  // Where a rut's ends are (its length): the mean depth of its middle half falls below this, searched
  // up to endReach beyond the footprint, which the candidate threshold cuts short where it tapers out.
  double endDepth = 0.001;  // m
  double endReach = 0.5;    // m
  double extentReach = 0.1; // m, how far its footprint may grow to the extent depth (rutPoints)
};

// A pothole: LTPP's "bowl-shaped hole … minimum plan dimension 150 mm" (the outline's diameter and
// the walls' run from the candidate depth up to the rim on both sides; the part seen of one cut by
// the cloud's border need be neither as wide nor compact); 10 mm deep at least (ASTM
// D6433 rates from 13 mm; a rim measured below the truth's); steep walls, which a sag, a swell of
// the road or a gentle depression has not: the 90th percentile slope of the depth across the
// outline at least minWallSlope and wallNoise times that statistic on the intact road (its noise).
struct PotholeFilter {
  double minDiameter = 0.15;         // m, Feret diameter
  double minTruncatedDiameter = 0.1; // m, of the part seen, when cut by the cloud's border
  double maxDiameter = 1.5;          // m
  double minDepth = 0.01;            // m, max depth
  double maxElongation = 2.5;        // diameter / least caliper width
  double minFill = 0.3;              // mean depth / max depth (a bowl with steep walls: 0.5–0.9)
  double maxHoles = 0.5;             // holes / area (a manhole's ring gap encloses its cover: a hole)
  double minWallSlope = 0.15;        // m/m
  double wallNoise = 2.0;            // times the intact road's 90th percentile slope
  double outlineLevel = 0.2;         // the outline at this fraction of the max depth: on the walls
  double maxDeepAtRim = 0.5;         // Distress::deepAtRim, at most (a cover's ring gap is its deepest part)
};

// A crack: narrow, elongated, deeper than the noise (its cells are deeper than the strong depth by
// construction), not a ribbon along the cloud's border (where sensors fail and the reference is an
// extrapolation). Pieces are linked when their ends are at most linkGap apart and in line.
struct CrackFilter {
  double maxWidth = 0.03;     // m, 2·area / perimeter; at least maxWidthCells raster cells
  double maxWidthCells = 3;   // cells (a raster coarser than a crack blurs it to this)
  double minLength = 0.1;     // m, perimeter / 2
  double minElongation = 5.0; // length / width
  double maxHoles = 1.0;      // holes / area (a manhole's ring gap is a closed ring, not a crack)
  // mean depth / the deepest cell mean (a crack's max depth, unfiltered): a crack's V or U section
  // fills 0.5–0.9; a manhole's sunk cover with the part of its deep ring gap the camera sees, whose
  // outline the ribs make long (and whose ring, not closed, leaves no hole), 0.1–0.2.
  double minFill = 0.25;
  double maxEdgeFraction = 0.5;  // of its cells within edgeBand of the cloud's border, at most
  double edgeBand = 0.01;        // m, at least two cells
  double linkGap = 0.1;          // m, between the ends of two pieces of one crack
  double linkAngle = 0.5;        // rad, between a piece's axis and the line joining it to the next
  double minPieceElongation = 3; // a piece to link: length / width at least (shorter than a crack)
  // A crack is one line of cells: the largest connected piece of its footprint holds this much of
  // it at least (a chain of texture voids strung together by DBSCAN does not).
  double minConnected = 0.8;
};

struct MeasureParams {
  // The direction ruts run in: length is measured along it and width across it. Default the lane
  // frame's y; nullopt: each cluster's principal axis in xy (PCA), for clouds in another frame.
  std::optional<Eigen::Vector2d> laneAxis = Eigen::Vector2d(0.0, 1.0);
  RutFilter rut;
  PotholeFilter pothole;
  CrackFilter crack;
  // The rim (UAV paper §3.3, Figs. 12–13): a bisquare plane through the heights above the reference
  // surface of the intact points within `buffer` of the footprint; depth and volume are measured
  // against reference + that plane, the intact road at the distress's own rim.
  double buffer = 0.5;         // m
  int maxBufferPoints = 20000; // points of the plane fit, evenly strided
  double outlineTolerance = 0; // m, Douglas–Peucker of the outline; 0: half a raster cell
  // Clusters meeting across a hole in the cloud (no point at all, enclosed by it: a pothole's dark
  // floor) are one distress; holes larger than this do not join.
  double maxHole = 0.05; // m²
};

// ---------------------------------------------------------------------------------------------
// The measurement

// One distress, measured, with its class.
//
// Footprint: the raster cells holding a point of the cluster, and the empty cells between two of
// them along a row or a column. area = cells · cell²; volume = Σ cell² · (the cell's mean depth
// below the rim surface), for a pothole with its wall's shallow top (the 2 cells around the
// footprint, signed); meanDepth = the footprint's volume / area; maxDepth = the deepest median-filtered cell
// (texture and noise averaged, a lone deep void ignored), for a crack the deepest cell mean. The
// outline is the contour of the depth field (the filtered cells; a cell deeper than the strong depth
// by its mean) at the candidate depth, sampled at a quarter cell and closed by an alpha shape; for
// a pothole at potholeFilter.outlineLevel of its max depth, on its walls. length and width follow
// synth::DistressTruth: a rut's length is its extent along the axis (to where it tapers out) and
// its width area / length; a pothole's length is its diameter and its width its least caliper
// width; a crack's length is its centre line, perimeter / 2 (linked: the pieces' and the gaps'),
// and its width 2·area / perimeter.
struct Distress {
  int id = 0;                                         // 1, 2, … in the report; 0 for a rejected cluster
  DistressClass cls = DistressClass::Intact;          // Intact for a rejected cluster (noise)
  int cluster = 0;                                    // DBSCAN label (the first piece's, when linked)
  std::size_t points = 0;                             // candidate points in the cluster
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero(); // m, mean of the cluster's points
  double maxDepth = 0;                                // m
  double meanDepth = 0;                               // m
  double rutDepth =
      0; // m, ruts: the mean along the rut of its deepest cell across (ASTM D6433's mean rut depth)
  double width = 0;                     // m
  double length = 0;                    // m
  double area = 0;                      // m²
  double volume = 0;                    // m³
  double perimeter = 0;                 // m
  double diameter = 0;                  // m
  double holes = 0;                     // m², inside the outline, not in the footprint
  bool truncated = false;               // cut by the cloud's border: length, area and volume are lower bounds
  std::vector<Eigen::Vector2d> polygon; // m, outline, counter-clockwise, not closed
  std::vector<int> pieces;              // cracks linked from pieces: their DBSCAN clusters
  // What the rules looked at.
  Eigen::Vector2d axis{0.0, 1.0};          // unit xy direction of the length (laneAxis or PCA)
  Eigen::Vector2d principalAxis{0.0, 1.0}; // unit xy major axis of the points (PCA)
  double extentAlong = 0;                  // m, extent of the points along `axis`
  double extentAcross = 0;                 // m, 2nd–98th percentile extent across `axis`
  double sectionSpan = 0;                  // m, the section's extent along `axis` over that strip
  double cloudAcross = 0;  // m, the cloud's extent across `axis` through the cluster's centroid
  double bowl = 0;         // mean depth over the middle third of the width / over the outer thirds
  double maxGap = 0;       // m, longest stretch narrower than the rut filter's minWidth
  double gapFlank = 0;     // m, of the rut on the shorter side of that stretch (wide enough bins)
  double maxCellDepth = 0; // m, the deepest cell mean (unfiltered)
  double caliperWidth = 0; // m, least width of the outline's convex hull
  double elongation = 0;   // diameter / caliperWidth
  double wallSlope = 0;    // m/m, 90th percentile slope of the filtered depth across the outline
  double outlineLevel = 0; // m, the depth below the reference surface the outline runs at
  double edgeFraction = 0; // of the footprint's cells within the crack filter's edgeBand of the border
  double connected = 1;    // of the footprint's cells, the share in its largest 8-connected piece
  // Of its cells deeper than half its max depth, the share at its rim (within a tenth of the
  // footprint's inradius, or two cells, of road seen around it; the cloud's border and its holes are
  // no rim): a pothole is
  // deepest inside, a sunk manhole cover at its ring gap.
  double deepAtRim = 0;
  double rimOffset = 0;      // m, the rim plane's height above the reference at the centroid
  double rimSigma = 0;       // m, robust σ of the rim points about that plane
  std::size_t rimPoints = 0; // points the rim plane was fitted to
};

// What a measurement reads: the cloud and its depths, the raster, which points are candidates (not
// intact road at the rim), and the thresholds the candidates were chosen by.
struct DistressScene {
  PointsView points;                       // local coordinates, z up
  std::span<const float> depth;            // m, per point, below the reference surface
  const DepthRaster* raster = nullptr;     // of `depth` over the road points
  std::span<const std::uint8_t> candidate; // per point
  double candidateDepth = 0;               // m, the filtered depth a candidate cell exceeds (the outline)
  double strongDepth = 0;                  // m, or the mean depth (narrow cells)
  double slopeNoise = 0;                   // m/m, 90th percentile slope of the filtered depth on intact road
  // m, where a rut's extent ends: its footprint grows through the cells joined to it that are at
  // least this deep (a rut's gentle sides cross the candidate depth far inside its edge).
  double extentDepth = 0;
};

// The 90th percentile of the filtered depth's slope (central differences over ±1 cell) on cells
// within `band` of the surface: DistressScene::slopeNoise.
double intactSlopeNoise(const DepthRaster& raster, double band);

// Measures and classes one cluster (its point indices).
Distress measureDistress(const DistressScene& scene, std::span<const std::uint32_t> members,
                         const MeasureParams& params = {});

// A pothole's own points among its cluster's: those of the cells at least outlineLevel deep (the
// hole) and of its walls, the cells deeper than the candidate depth within the walls' run of the hole
// ((outlineLevel − candidate depth) / wall slope, and a cell). Ground around it that is shallower
// (ravelled, settled) but that DBSCAN joined to it is not the pothole. Ascending point indices, as
// `members` must be.
std::vector<std::uint32_t> potholePoints(const DistressScene& scene, std::span<const std::uint32_t> members,
                                         const Distress& pothole);

// A rut's points: its cluster's, and those of the cells joined to them (8-connected) whose filtered
// depth is at least scene.extentDepth, within `reach` (m) of its footprint. Ascending, as `members`
// must be.
std::vector<std::uint32_t> rutPoints(const DistressScene& scene, std::span<const std::uint32_t> members,
                                     double reach);

// Chains of crack pieces to link: each chain lists indices into `distresses` (two or more), in order
// along the crack, among the cracks and the crack-like pieces too short to be one.
std::vector<std::vector<std::size_t>> crackChains(std::span<const Distress> distresses,
                                                  const DistressScene& scene, const CrackFilter& rules);

// Measures a chain's points as one crack: its length the pieces' centre lines and the gaps between them.
Distress linkCrack(const DistressScene& scene, std::span<const Distress> pieces,
                   std::span<const std::uint32_t> members, const MeasureParams& params = {});

// Severity as REPORT.json rates it: ruts by ASTM D6433's mean rut depth bands, potholes by LTPP depth,
// cracks by LTPP width; None for intact.
Severity distressSeverity(const Distress& d);

} // namespace pave
