// The UAV method (paper Fig. 7): normals → road → distress points → DBSCAN → measure → classes.
#include "uav_detail.hpp"

#include "pave/measure.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>
#include <string>

namespace pave {

namespace {

using detail::kNone;

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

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

} // namespace

std::string_view candidateRuleName(CandidateRule r) {
  return r == CandidateRule::Depth ? "depth" : "verticality-cdf";
}

bool looksLikeUavCloud(const PointCloud& cloud) {
  if (cloud.crs.known()) return true;
  return cloud.size() >= 100 && cloudStats(cloud).spacing >= 0.003;
}

UavDetection detectByVerticality(const PointCloud& cloud, const VerticalityParams& p) {
  if (cloud.empty()) fail("the cloud has no points");
  cloud.validate();
  checkProjected(cloud);
  UavDetection out;
  auto t = Clock::now();
  const CloudStats st = cloudStats(cloud);
  out.spacing = st.spacing;
  out.density = st.density;
  char buf[512];
  if (!(st.spacing <= p.maxSpacing)) {
    std::snprintf(
        buf, sizeof buf,
        "too sparse: mean point spacing %.1f mm, more than the %.0f mm at which distress 0.1 m wide can "
        "be found",
        1e3 * st.spacing, 1e3 * p.maxSpacing);
    fail(buf);
  }
  out.normalRadius = p.normalRadius > 0 ? p.normalRadius : 15 * st.spacing;
  const double expected = st.density * std::numbers::pi * out.normalRadius * out.normalRadius;
  if (expected < p.minNeighbours) {
    std::snprintf(buf, sizeof buf,
                  "too sparse for the normal radius: %.0f mm holds %.1f points on average at %.0f points/m² "
                  "(need %.0f): use a radius of at least %.0f mm",
                  1e3 * out.normalRadius, expected, st.density, p.minNeighbours,
                  1e3 * std::sqrt(p.minNeighbours / (std::numbers::pi * st.density)));
    fail(buf);
  }
  const NormalField normals = gridNormals(cloud, {.radius = out.normalRadius, .reach = p.normalReach});
  const std::vector<float> V = verticality(normals);
  out.timings.normals = since(t);

  t = Clock::now();
  RoadExtractionParams rp = p.road;
  rp.grow = out.normalRadius;
  out.road = extractRoad(cloud, V, normals, rp);
  const LocalSurface surface =
      out.road.surface.empty() ? fitLocalSurface(cloud, out.road.road, rp.surface) : out.road.surface;
  out.cell = p.cell > 0 ? p.cell : std::max(0.005, 2 * st.spacing);
  const detail::RoadRaster R = detail::makeRaster(cloud, out.road, surface, out.cell);
  out.timings.road = since(t);

  // Distress points.
  t = Clock::now();
  const std::size_t n = cloud.size();
  std::vector<std::uint8_t> isCandidate(n, 0);
  out.rule = p.rule;
  double baseline = 0; // m, the median cell depth of the road (texture, the surface's fit)
  if (p.rule == CandidateRule::Depth) {
    const auto [sigma, median] = detail::robustSpread(R.median);
    out.noise = sigma;
    baseline = median;
    out.threshold = std::max(p.minCandidateDepth, median + p.depthSigmas * sigma);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 8192),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t i = r.begin(); i != r.end(); ++i)
                          if (R.cellOf[i] != kNone && R.median[R.cellOf[i]] > out.threshold)
                            isCandidate[i] = 1;
                      });
  } else {
    std::vector<float> v;
    v.reserve(out.road.roadPoints);
    for (std::size_t i = 0; i < n; ++i)
      if (out.road.road[i]) v.push_back(out.road.verticality[i]);
    if (v.empty()) fail("no road points");
    const auto at =
        static_cast<std::size_t>(std::clamp(p.cdfProbability, 0.0, 1.0) * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(at), v.end());
    out.threshold = v[at];
    for (std::size_t i = 0; i < n; ++i)
      if (out.road.road[i] && out.road.verticality[i] > out.threshold) isCandidate[i] = 1;
  }
  for (std::size_t i = 0; i < n; ++i)
    if (isCandidate[i]) out.candidates.push_back(static_cast<std::uint32_t>(i));
  out.timings.candidates = since(t);

  // DBSCAN on the candidates' x, y.
  t = Clock::now();
  if (p.dbscan) {
    out.dbscan = *p.dbscan;
  } else {
    out.dbscan.eps = std::clamp(5 * st.spacing, 0.025, 0.1);
    out.dbscan.minPts = suggestMinPts(st.density, out.dbscan.eps, p.coreFraction);
  }
  std::vector<double> cx(out.candidates.size()), cy(out.candidates.size());
  for (std::size_t k = 0; k < out.candidates.size(); ++k)
    cx[k] = cloud.x[out.candidates[k]], cy[k] = cloud.y[out.candidates[k]];
  const Clusters cl = dbscan(PointsView{cx, cy, {}}, out.dbscan);
  out.timings.dbscan = since(t);

  // Measure every cluster, in parallel.
  t = Clock::now();
  std::vector<std::vector<std::uint32_t>> members(static_cast<std::size_t>(cl.count));
  for (std::size_t k = 0; k < out.candidates.size(); ++k)
    if (cl.labels[k] >= 0) members[static_cast<std::size_t>(cl.labels[k])].push_back(out.candidates[k]);
  const double alpha = p.alpha > 0 ? p.alpha : 1.5 * out.cell;
  const double tolerance = p.outlineTolerance > 0 ? p.outlineTolerance : out.cell / 2;
  std::vector<detail::Measured> measured(members.size());
  tbb::parallel_for(std::size_t{0}, members.size(), [&](std::size_t c) {
    measured[c] = detail::measureCluster(
        cloud, R, members[c], isCandidate, p, alpha, tolerance,
        p.rule == CandidateRule::Depth ? std::optional<double>(out.threshold) : std::nullopt, baseline);
    measured[c].d.cluster = static_cast<int>(c);
  });
  Detection& det = out.detection;
  RutSegmentation& seg = det.segmentation;
  seg.pointClass.assign(n, DistressClass::NotRoad);
  seg.pointDistress.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i)
    if (out.road.road[i]) seg.pointClass[i] = DistressClass::Intact;
  for (std::size_t c = 0; c < measured.size(); ++c) {
    Distress& d = measured[c].d;
    if (d.cls == DistressClass::Intact) {
      seg.rejected.push_back(d);
      continue;
    }
    d.id = static_cast<int>(seg.distresses.size()) + 1;
    for (std::uint32_t i : members[c]) seg.pointClass[i] = d.cls, seg.pointDistress[i] = d.id;
    seg.distresses.push_back(d);
    det.severity.push_back(detail::reportSeverity(d));
    out.astm.push_back(measured[c].astm);
  }
  out.timings.measure = since(t);

  det.orientation = Orientation::ZUp;
  det.origin = cloud.origin;
  det.plane.normal = Eigen::Vector3d::UnitZ();
  seg.reference.model = SurfaceModel::Plane;
  seg.reference.coefficients = Eigen::Vector3d::Zero();
  seg.candidates = out.candidates.size();
  seg.dbscan = out.dbscan;
  seg.clusters = cl.count;
  seg.timings = {.reference = out.timings.normals + out.timings.road,
                 .candidates = out.timings.candidates,
                 .choice = 0,
                 .dbscan = out.timings.dbscan,
                 .measure = out.timings.measure,
                 .total = out.timings.total()};
  det.timings.segment = out.timings.total();
  std::snprintf(buf, sizeof buf,
                "UAV cloud (spacing %.1f mm): normals r = %.0f mm, road %zu of %zu points, %s threshold %.4g",
                1e3 * st.spacing, 1e3 * out.normalRadius, out.road.roadPoints, n,
                std::string(candidateRuleName(p.rule)).c_str(), out.threshold);
  det.orientationNote = buf;
  return out;
}

} // namespace pave
