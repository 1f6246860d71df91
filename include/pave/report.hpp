// The report module: what pavecloud writes for people and their tools (see CONTRACT.md), for one
// run and for a set of runs.
#pragma once

#include "pave/pipeline.hpp"
#include "pave/registration.hpp"

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <variant>
#include <vector>

namespace pave {

// ==== One run's files ============================================================================
// What pavecloud writes for people and their tools (files go out here; see CONTRACT.md).
// Every writer is atomic (temporary file, then rename). Thread-safe: pure functions.

// POSES.json of CONTRACT.md: per input frame, in input order, the 4 × 4 transform from its raw
// coordinates into its section's coordinates, with the section, whether it was registered onto its
// predecessor and, if not, why; plus the sections' files, stage times and notes.
void writePoses(const std::filesystem::path& file, const std::vector<std::string>& frameFiles,
                const std::vector<std::string>& sectionFiles, const Stitched& stitched);

// Where section k (from 0) of a split sweep goes: OUTPUT for the first, then OUTPUT's stem with
// -2, -3 ... (section.ply, section-2.ply).
std::string sectionFile(const std::string& output, std::size_t k);

// A POSES.json read back, in frame order: the transforms, the frame files, and how the frames fall
// into sections.
struct PosesFile {
  std::vector<RigidTransform> transforms;
  // "file" of each frame ("" when absent): a relative name that is not found as written is taken
  // from the POSES.json's folder when it is there.
  std::vector<std::string> files;
  std::vector<int>
      sectionOf; // from "section" when every frame has one, else split where "registered" is false
};

// Reads a POSES.json. Throws pave::Error naming the file and the JSON place on a malformed file.
PosesFile readPosesFile(const std::filesystem::path& file);
// Its transforms only.
std::vector<RigidTransform> readPoses(const std::filesystem::path& file);

// REPORT.json of CONTRACT.md ("schema": "pavecloud.report/1"): every distress with its class,
// measurements, severity and outline, the per-interval rut depths (`sections`), the transverse
// profiles, how the cloud was oriented, and the stage times. Coordinates are the input's own
// (results in a levelled frame are mapped back; no hidden offset). "method" is the one that ran
// (Detection::method).
std::string reportJson(const PointCloud& input, const Detection& detection, const std::string& inputName);
void writeReport(const std::filesystem::path& file, const PointCloud& input, const Detection& detection,
                 const std::string& inputName);

// LABELS.ply of CONTRACT.md: every input point in input order, x y z as read (double unless the
// input was float), int class, int distress. The points the reader dropped (PointCloud::dropped) are
// written at their input indices with their coordinates as read (NaN, inf or 0), class −1 (not road)
// and distress 0.
void writeLabels(const std::filesystem::path& file, const PointCloud& input, const Detection& detection);

// ==== A set of runs ==============================================================================
// The report set (issue 7): what a pavement engineer gets out of one detection, beside REPORT.json
// and LABELS.ply (report.hpp): tables (CSV), maps for GIS (GeoJSON, GeoPackage, GeoTIFF), pictures
// (PNG) and one self-contained HTML page. docs/report.md describes every file.
//
// Units: metres (m², m³) in every file; the pictures label depths in mm. Frame: the input's own
// coordinates (no hidden offset) and its CRS when it has one; results of a levelled camera frame are
// in the levelled frame (z up), which the HTML and the GeoTIFF metadata say.
// Thread-safety: pure functions; GDAL is used only through in-memory files (/vsimem) with unique
// names, so concurrent calls are safe.

// ---------------------------------------------------------------------------------------------
// Per-interval summaries along the lane

// One interval [begin, end) along the lane: the rut depths of its profiles (rutSummaries) and the
// distresses whose centroid falls in it.
struct IntervalSummary {
  RutInterval rutDepth;                // begin, end, profiles and the rut depth per wheel path
  int ruts = 0;                        // rut distresses, by centroid
  int potholes = 0;                    // by centroid
  double potholeArea = 0;              // m²
  int cracks = 0;                      // by centroid
  double crackLength = 0;              // m
  int low = 0, moderate = 0, high = 0; // distresses by severity (every class)
};

// Where a distress lies along the lane: its centroid's position in Detection::lane, m (for a detection
// without profiles, from the south-west corner of the distresses' centroids).
double lanePosition(const Detection& detection, const Distress& distress);
// The same of a point in the results' world xy (Detection::origin + local).
double lanePosition(const Detection& detection, const Eigen::Vector2d& world);
// How far the detection's height raster reaches along the lane (0 without one), m.
double laneLength(const Detection& detection);

// Intervals of `interval` metres (k·interval ≤ position < (k+1)·interval) that hold a profile or a
// distress centroid, by position. Throws pave::Error for interval ≤ 0.
std::vector<IntervalSummary> intervalSummaries(const Detection& detection, double interval = 10);

// A distress as the interval summaries count it.
struct DistressAlong {
  double position = 0; // m, along the lane (or the route's chainage)
  DistressClass cls = DistressClass::Rut;
  double area = 0, length = 0; // m², m
  Severity severity = Severity::None;
};
// The same from profiles and distresses given by their positions (those of several runs along one
// lane, at their chainages: pave::batch).
std::vector<IntervalSummary> intervalSummaries(std::span<const ProfileRuts> profiles,
                                               std::span<const DistressAlong> distresses,
                                               double interval = 10);

// ---------------------------------------------------------------------------------------------
// Tables (CSV: comma separated, a header line, '.' decimals, empty = not measured)

// One row per distress: id, class, severity, centroid (input coordinates), every measurement, its
// position along the lane.
std::string distressesCsv(const Detection& detection);
// One row per transverse profile: position, straightedge and wire rut depth and station per wheel path.
std::string profilesCsv(const Detection& detection);
// One row per interval (intervalSummaries).
std::string intervalsCsv(std::span<const IntervalSummary> intervals);

// ---------------------------------------------------------------------------------------------
// Rasters in the input's coordinates

// The height raster (Detection::grid) and the depth below the reference surface on the same cells;
// NaN = no data. For a z-up input the grid is in the input's world coordinates (x0, y0 and the
// heights), else in the levelled frame (`levelled`). A detection without a raster (a method that
// takes no transverse profiles) gets one made from the input (pave::profileGrid); one without a
// reference surface (no inliers) gets a RANSAC plane fitted to the raster (`fittedReference`).
struct ReportGrids {
  HeightGrid height; // m, world z
  HeightGrid depth;  // m, reference surface − height, positive below it
  bool levelled = false;
  bool fittedReference = false;
};
ReportGrids reportGrids(const PointCloud& input, const Detection& detection);

// ---------------------------------------------------------------------------------------------
// GIS files (GDAL), as bytes: distress outlines with their measurements as properties, and
// georeferenced Float32 GeoTIFFs (north up, metres, nodata −9999), in the input's CRS when known.

std::string distressesGeoJson(const PointCloud& input, const Detection& detection);
std::string distressesGeoPackage(const PointCloud& input, const Detection& detection);

// Polygons with attributes, one layer: what the two above write for one detection, and what a batch
// writes for the distresses of many (pave::batch). A value is null (not measured) as monostate; a
// Boolean column takes 0 or 1.
struct FeatureTable {
  enum class Type : std::uint8_t { Integer, Integer64, Real, String, Boolean };
  struct Column {
    std::string name;
    Type type = Type::Real;
  };
  using Value = std::variant<std::monostate, long long, double, std::string>;
  struct Row {
    std::vector<Value> values;            // one per column
    std::vector<Eigen::Vector2d> outline; // the polygon's ring, open or closed
  };
  std::string layer = "distresses";
  std::vector<Column> columns;
  std::vector<Row> rows;
};
std::string featuresGeoJson(const FeatureTable& table, const Crs& crs);
std::string featuresGeoPackage(const FeatureTable& table, const Crs& crs);
std::string gridGeoTiff(const HeightGrid& grid, const Crs& crs, const std::string& description);

// ---------------------------------------------------------------------------------------------
// Pictures (PNG bytes)

std::string heightMapPng(const ReportGrids& grids, const Detection& detection); // hill shade + outlines, ids
std::string depthMapPng(const ReportGrids& grids, const Detection& detection);  // heat map, colour bar, scale
std::string profilesPng(const Detection& detection); // profiles with straightedge and wire

struct ReportPictures {
  std::string heightMap, depthMap, profiles; // PNG bytes
};

// One self-contained HTML page: the run, the pictures inline (data URIs), the distress and interval
// tables; nothing loaded from the network. Each distress row has the element id "distress-N".
std::string reportHtml(const PointCloud& input, const Detection& detection, const std::string& inputName,
                       std::span<const IntervalSummary> intervals, const ReportPictures& pictures);

// The page of a set of runs (a batch's report.html): the tallies of its distresses, its runs (each
// linked to its own page), and per lane the intervals along the chainage.
struct RunSetPage {
  std::string title;
  std::vector<std::pair<std::string, std::string>> meta; // name, value (plain text)
  struct Tally {
    std::string cls, severity;
    std::size_t count = 0;
    double length = 0, area = 0; // m, m²
  };
  std::vector<Tally> tallies;
  struct Run {
    std::string id, status, detail, link; // link: its report.html, relative ("" for none)
  };
  std::vector<Run> runs;
  std::vector<std::pair<std::string, std::vector<IntervalSummary>>> lanes; // lane, its intervals
};
std::string runSetHtml(const RunSetPage& page);

// ---------------------------------------------------------------------------------------------
// The whole set

struct ReportSetParams {
  double interval = 10; // m, per-interval summaries
  bool labels = true;   // write labels.ply (every input point; large for a large cloud)
};

// The files of the set, in the order they are written.
std::vector<std::string> reportSetFiles(const ReportSetParams& params = {});

// Makes every file of the set in memory first, then writes each atomically (temporary + rename) into
// `dir` (created when missing): a failure while making them writes nothing, a failure while writing
// leaves the files before it complete and none of the others. `progress(done, total)` is called
// after each file. Returns the paths written.
std::vector<std::filesystem::path>
writeReportSet(const std::filesystem::path& dir, const PointCloud& input, const Detection& detection,
               const std::string& inputName, const ReportSetParams& params = {},
               const std::function<void(std::size_t, std::size_t)>& progress = {});

} // namespace pave
