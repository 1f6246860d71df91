// The UAV method (paper Fig. 7): normals → road → distress points → DBSCAN → measure → classes.
#include "clusters.hpp"
#include "pave/pipeline.hpp"

#include "pave/geometry.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace pave {

namespace {

[[noreturn]] void fail(const std::string& message) { throw Error("detect", {}, {}, message); }

bool geographicWkt(const std::string& wkt) {
  return wkt.rfind("GEOGCS", 0) == 0 || wkt.rfind("GEOGCRS", 0) == 0 || wkt.rfind("GEODCRS", 0) == 0;
}

void checkProjected(const PointCloud& cloud) {
  const bool degreesCode = cloud.crs.epsg >= 4000 && cloud.crs.epsg < 5000; // EPSG's geographic block
  if ((!cloud.crs.wkt.empty() && geographicWkt(cloud.crs.wkt)) || (cloud.crs.wkt.empty() && degreesCode))
    fail("the cloud's CRS is geographic (coordinates in degrees): reproject it to a projected CRS in metres "
         "(e.g. UTM), for example with `pdal translate in.las out.las reprojection "
         "--filters.reprojection.out_srs=EPSG:326NN`");
  if (cloud.crs.known()) return;
  const Bounds b = bounds(cloud);
  const Eigen::Vector3d e = b.extent();
  const bool inDegreeRange = std::abs(b.min.x()) <= 180 && std::abs(b.max.x()) <= 180 &&
                             std::abs(b.min.y()) <= 90 && std::abs(b.max.y()) <= 90;
  if (inDegreeRange && std::max(e.x(), e.y()) < 0.05 && e.z() > 20 * std::max(e.x(), e.y()))
    fail("the coordinates look like degrees (longitude/latitude: a footprint of " + std::to_string(e.x()) +
         " × " + std::to_string(e.y()) + " against heights spanning " + std::to_string(e.z()) +
         " m): reproject the cloud to a projected CRS in metres");
}

// The normal radius (paper Table 5: 15 point spacings), refused where the cloud is too sparse for
// distress 0.1 m wide or for the radius to hold minNeighbours points.
double normalRadiusFor(const CloudStats& st, const VerticalityParams& p) {
  if (!(st.spacing <= p.maxSpacing))
    fail(fmt::format(
        "too sparse: mean point spacing {:.1f} mm, more than the {:.0f} mm at which distress 0.1 m "
        "wide can be found",
        1e3 * st.spacing, 1e3 * p.maxSpacing));
  const double radius = p.normalRadius > 0 ? p.normalRadius : p.normalRadiusSpacings * st.spacing;
  const double expected = st.density * std::numbers::pi * radius * radius;
  if (expected < p.minNeighbours)
    fail(fmt::format("too sparse for the normal radius: {:.0f} mm holds {:.1f} points on average at {:.0f} "
                     "points/m² (need {:.0f}): use a radius of at least {:.0f} mm",
                     1e3 * radius, expected, st.density, p.minNeighbours,
                     1e3 * std::sqrt(p.minNeighbours / (std::numbers::pi * st.density))));
  return radius;
}

// The reference surface of the road points (RANSAC, the intact surface) with their depths below it
// (per point of the cloud, 0 off the road), and the depth raster in the frame of the road hull's
// least width.
struct RoadDepths {
  ReferenceSurface reference;
  DepthRaster raster;
};

RoadDepths roadDepths(const PointCloud& cloud, const RoadExtraction& road, double cell,
                      ReferenceParams refParams) {
  const std::size_t n = cloud.size();
  std::vector<double> rx, ry, rz;
  rx.reserve(road.roadPoints), ry.reserve(road.roadPoints), rz.reserve(road.roadPoints);
  for (std::size_t i = 0; i < n; ++i)
    if (road.road[i]) rx.push_back(cloud.x[i]), ry.push_back(cloud.y[i]), rz.push_back(cloud.z[i]);
  Eigen::Vector2d across = Eigen::Vector2d::UnitX(); // across the road: its hull's least width
  minimumWidth(road.hull, &across);
  refParams.across = across;
  if (refParams.intact && !(refParams.intact->cell > 0)) refParams.intact->cell = cell;
  RoadDepths out{.reference = fitReferenceSurface(PointsView{rx, ry, rz}, refParams), .raster = {}};
  std::vector<float> depth(n, 0.0f);
  for (std::size_t i = 0, k = 0; i < n; ++i)
    if (road.road[i]) depth[i] = out.reference.depth[k++];
  out.reference.depth = std::move(depth);
  out.raster =
      depthRaster(pointsView(cloud), out.reference.depth, road.road,
                  {.cell = cell, .filterRadius = 1, .along = Eigen::Vector2d(-across.y(), across.x())});
  return out;
}

// The depth rule's thresholds (CandidateRule::Depth), from the intact road's noise.
struct DepthThresholds {
  double candidate = 0; // m, of a cell's filtered depth
  double strong = 0;    // m, of a cell's plain mean (narrow cracks, which the median removes)
};

DepthThresholds depthThresholds(const SurfaceNoise& noise, const VerticalityParams& p) {
  const double candidate = std::max(p.minCandidateDepth, p.depthSigmas * noise.cellSigma);
  return {.candidate = candidate, .strong = std::max(candidate, p.strongSigmas * noise.meanSigma)};
}

// Distress points (paper §3.3) by the rule chosen: 1 per candidate point; out.candidates lists them.
std::vector<std::uint8_t> pickDistressPoints(const DepthRaster& raster, const DepthThresholds& depth,
                                             const VerticalityParams& p, UavDetection& out) {
  std::vector<std::uint8_t> isCandidate;
  out.rule = p.rule;
  if (p.rule == CandidateRule::Depth) {
    out.threshold = depth.candidate;
    isCandidate = depthCandidates(raster, depth.candidate, depth.strong);
  } else {
    const std::optional<float> cdf =
        verticalityCdfThreshold(out.road.verticality, out.road.road, p.cdfProbability);
    if (!cdf) fail("no road points");
    out.threshold = *cdf;
    isCandidate = verticalityCandidates(out.road.verticality, out.road.road, out.threshold);
  }
  for (std::size_t i = 0; i < isCandidate.size(); ++i)
    if (isCandidate[i]) out.candidates.push_back(static_cast<std::uint32_t>(i));
  return isCandidate;
}

// DBSCAN on the distress points' x, y; Eps and MinPts given, or from the spacing and density.
Clusters clusterDistressPoints(const PointCloud& cloud, const CloudStats& st, const VerticalityParams& p,
                               UavDetection& out) {
  if (p.dbscan) {
    out.dbscan = *p.dbscan;
  } else {
    out.dbscan.eps = std::clamp(5 * st.spacing, 0.025, 0.1);
    out.dbscan.minPts = suggestMinPts(st.density, out.dbscan.eps, p.coreFraction);
  }
  std::vector<double> cx(out.candidates.size()), cy(out.candidates.size());
  for (std::size_t k = 0; k < out.candidates.size(); ++k)
    cx[k] = cloud.x[out.candidates[k]], cy[k] = cloud.y[out.candidates[k]];
  return dbscan(PointsView{cx, cy, {}}, out.dbscan);
}

// Every cluster measured and classed (measure.hpp), in parallel, with its severity (LTPP, and ASTM
// D6433 for potholes); the points off the road NotRoad, the rest Intact where no distress takes them.
void measureDistresses(const PointCloud& cloud, const RoadDepths& road,
                       std::span<const std::uint8_t> isCandidate, const DepthThresholds& depth,
                       const Clusters& cl, const VerticalityParams& p, UavDetection& out) {
  const std::size_t n = cloud.size();
  Detection& det = out.detection;
  RutSegmentation& seg = det.segmentation;
  seg.pointClass.assign(n, DistressClass::NotRoad);
  seg.pointDistress.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i)
    if (out.road.road[i]) seg.pointClass[i] = DistressClass::Intact;
  const DistressScene scene{.points = pointsView(cloud),
                            .depth = road.reference.depth,
                            .raster = &road.raster,
                            .candidate = isCandidate,
                            .candidateDepth = depth.candidate,
                            .strongDepth = depth.strong,
                            .slopeNoise = intactSlopeNoise(road.raster, road.reference.cellBand),
                            .extentDepth = std::max(p.minCandidateDepth, 2 * out.noise.cellSigma)};
  detail::measureClusters(scene, out.candidates, cl.labels, cl.count, p.measure, seg);
  for (const Distress& d : seg.distresses) {
    det.severity.push_back(distressSeverity(d));
    out.astm.push_back(d.cls == DistressClass::Pothole ? potholeSeverityAstm(d.maxDepth, d.diameter)
                                                       : distressSeverity(d));
  }
}

// What REPORT.json reads of the run: the segmentation's surface, thresholds and counts, the cloud's
// own frame (z up), the timings and the note.
void recordRun(ReferenceSurface reference, const DepthThresholds& depth, int clusters,
               const PointCloud& cloud, const VerticalityParams& p, UavDetection& out) {
  Detection& det = out.detection;
  RutSegmentation& seg = det.segmentation;
  seg.reference = std::move(reference);
  seg.noise = out.noise;
  seg.candidateDepth = depth.candidate;
  seg.strongDepth = depth.strong;
  det.orientation = Orientation::ZUp;
  det.origin = cloud.origin;
  det.plane.normal = Eigen::Vector3d::UnitZ();
  seg.candidates = out.candidates.size();
  seg.dbscan = out.dbscan;
  seg.clusters = clusters;
  seg.timings = {.reference = out.timings.normals + out.timings.road,
                 .candidates = out.timings.candidates,
                 .choice = 0,
                 .dbscan = out.timings.dbscan,
                 .measure = out.timings.measure,
                 .total = out.timings.total()};
  det.timings.segment = out.timings.total();
  det.orientationNote = fmt::format(
      "UAV cloud (spacing {:.1f} mm): normals r = {:.0f} mm, road {} of {} points, {} threshold {:.4g}",
      1e3 * out.spacing, 1e3 * out.normalRadius, out.road.roadPoints, cloud.size(), candidateRuleName(p.rule),
      out.threshold);
}

constexpr double kLaneWidth = 4.5; // m, wider than any one lane's scan (3.0–4.0 m and its overhang)

} // namespace

std::string_view candidateRuleName(CandidateRule r) {
  return r == CandidateRule::Depth ? "depth" : "verticality-cdf";
}

bool looksLikeUavCloud(const PointCloud& cloud) {
  if (cloud.size() < 100) return false;
  if (cloud.crs.known()) {
    // Georeferenced and wider than a lane (across its least width): a survey of the road.
    std::vector<Eigen::Vector2d> xy;
    const std::size_t stride = std::max<std::size_t>(1, cloud.size() / 100'000);
    for (std::size_t i = 0; i < cloud.size(); i += stride) xy.emplace_back(cloud.x[i], cloud.y[i]);
    if (minimumWidth(convexHull(std::move(xy))) > kLaneWidth) return true;
  }
  // More than road: in square tiles of 1 m, the spread of heights (5th to 95th percentile, over an
  // even sample of the points) beyond what a road holds (a pothole, a rut, a cross fall across a
  // metre: well under 0.1 m) in more than 5 % of the occupied tiles: kerbs, walls, verges, trees.
  const Bounds b = bounds(cloud);
  constexpr double kTile = 1.0, kSpread = 0.1;
  const auto cols = static_cast<std::int64_t>(std::floor(b.extent().x() / kTile)) + 1;
  const auto rows = static_cast<std::int64_t>(std::floor(b.extent().y() / kTile)) + 1;
  if (cols * rows > 4'000'000) return true; // a survey of square kilometres is a scene
  const std::size_t step = std::max<std::size_t>(1, cloud.size() / 2'000'000);
  std::vector<std::vector<float>> tiles(static_cast<std::size_t>(cols * rows));
  const Eigen::Vector3d lo = b.min - cloud.origin;
  for (std::size_t i = 0; i < cloud.size(); i += step) {
    const auto c = static_cast<std::int64_t>((cloud.x[i] - lo.x()) / kTile);
    const auto r = static_cast<std::int64_t>((cloud.y[i] - lo.y()) / kTile);
    tiles[static_cast<std::size_t>(std::min(r, rows - 1) * cols + std::min(c, cols - 1))].push_back(
        static_cast<float>(cloud.z[i] - lo.z()));
  }
  std::size_t occupied = 0, structured = 0;
  for (std::vector<float>& t : tiles) {
    if (t.size() < 20) continue;
    ++occupied;
    const auto p5 = t.begin() + static_cast<std::ptrdiff_t>(0.05 * static_cast<double>(t.size() - 1));
    const auto p95 = t.begin() + static_cast<std::ptrdiff_t>(0.95 * static_cast<double>(t.size() - 1));
    std::nth_element(t.begin(), p5, t.end());
    const float low = *p5;
    std::nth_element(t.begin(), p95, t.end());
    structured += *p95 - low > kSpread;
  }
  return occupied > 0 && static_cast<double>(structured) > 0.05 * static_cast<double>(occupied);
}

UavDetection detectByVerticality(const PointCloud& cloud, const VerticalityParams& p) {
  if (cloud.empty()) fail("the cloud has no points");
  cloud.validate();
  checkProjected(cloud);
  UavDetection out;
  Stopwatch t;
  const CloudStats st = cloudStats(cloud);
  out.spacing = st.spacing;
  out.density = st.density;
  out.normalRadius = normalRadiusFor(st, p);
  const NormalField normals = gridNormals(cloud, {.radius = out.normalRadius, .reach = p.normalReach});
  const std::vector<float> V = verticality(normals);
  out.timings.normals = t.seconds();

  t.restart();
  RoadExtractionParams rp = p.road;
  rp.grow = out.normalRadius;
  out.road = extractRoad(cloud, V, normals, rp);
  out.cell = p.cell > 0 ? p.cell : std::max(0.005, 2 * st.spacing);
  out.timings.road = t.seconds();

  t.restart();
  RoadDepths road = roadDepths(cloud, out.road, out.cell, p.reference);
  out.noise = estimateNoise(pointsView(cloud), road.reference.depth, road.raster, road.reference.cellBand);
  const DepthThresholds depth = depthThresholds(out.noise, p);
  out.timings.road += t.seconds();

  t.restart();
  const std::vector<std::uint8_t> isCandidate = pickDistressPoints(road.raster, depth, p, out);
  out.timings.candidates = t.seconds();

  t.restart();
  const Clusters cl = clusterDistressPoints(cloud, st, p, out);
  out.timings.dbscan = t.seconds();

  t.restart();
  measureDistresses(cloud, road, isCandidate, depth, cl, p, out);
  out.timings.measure = t.seconds();

  recordRun(std::move(road.reference), depth, cl.count, cloud, p, out);
  return out;
}

} // namespace pave
