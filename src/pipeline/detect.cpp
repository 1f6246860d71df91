// Orient → segment → profiles: what `pavecloud detect --method ransac-dbscan` runs.
#include "pave/pipeline.hpp"

#include "pave/raster.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace pave {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

double degrees(double rad) { return rad * 180.0 / std::numbers::pi; }

// A sensor at the origin looking at the plane: the plane lies at a camera's working range, and the
// foot of the perpendicular from the origin falls inside the cloud's footprint on that plane.
bool looksLikeCameraFrame(const PointCloud& cloud, const DominantPlane& plane, const DetectParams& p) {
  if (plane.tilt > p.cameraMaxTilt) return false; // the optical axis (z) looks at the road
  const double range = std::abs(plane.normal.dot(plane.point));
  if (range < p.cameraMinRange || range > p.cameraMaxRange) return false;
  const Eigen::Vector3d foot = plane.normal * plane.normal.dot(plane.point); // world
  const Bounds b = bounds(cloud);
  const Eigen::Vector3d margin = 0.05 * (b.max - b.min);
  return (foot.head<2>().array() >= (b.min - margin).head<2>().array()).all() &&
         (foot.head<2>().array() <= (b.max + margin).head<2>().array()).all();
}

Severity severityOf(const Distress& d) {
  switch (d.cls) {
  case DistressClass::Rut: return rutSeverity(d.maxDepth);
  case DistressClass::Pothole: return potholeSeverity(d.maxDepth);
  case DistressClass::Crack: return crackSeverity(d.width);
  default: return Severity::None;
  }
}

} // namespace

HeightGrid profileGrid(const PointCloud& cloud, double cell) {
  RasterParams raster;
  // A cell finer than the points leaves whole rows and columns empty, which no fill along rows or
  // columns reaches: at least 1.5 point spacings.
  raster.cell = std::max(cell, 1.5 * cloudStats(cloud).spacing);
  return rasterize(cloud, raster).grid;
}

Detection detectDistresses(const PointCloud& input, const DetectParams& p) {
  if (input.size() == 0) throw Error("detect", {}, {}, "the cloud has no points");
  input.validate();
  Detection out;
  auto t = Clock::now();
  out.plane = dominantPlane(input, p.plane);
  PointCloud levelledCloud;
  const PointCloud* cloud = &input;
  char buf[256];
  if (out.plane.inlierFraction < p.minRoadFraction) {
    std::snprintf(buf, sizeof buf,
                  "no dominant road surface: the largest plane holds %.0f %% of the points (need %.0f %%)",
                  100 * out.plane.inlierFraction, 100 * p.minRoadFraction);
    throw Error("detect", {}, {}, buf);
  }
  if (looksLikeCameraFrame(input, out.plane, p)) {
    out.orientation = Orientation::CameraFrame;
    PointCloud sensor = input;
    sensor.setOrigin(Eigen::Vector3d::Zero()); // the sensor at the origin: levelling in its frame
    const Levelling lv = levelPlane(sensor, p.level);
    out.toLevelled = lv.transform;
    levelledCloud = levelled(sensor, lv);
    cloud = &levelledCloud;
    std::snprintf(buf, sizeof buf,
                  "camera frame (sensor at the origin, road %.3f m away, tilt %.1f°): levelled, the sensor's "
                  "side up",
                  std::abs(out.plane.normal.dot(out.plane.point)), degrees(lv.tilt));
    out.orientationNote = buf;
  } else if (out.plane.tilt > p.maxRoadTilt) {
    std::snprintf(
        buf, sizeof buf,
        "no dominant road surface: the largest plane (%.0f %% of the points) is %.0f° from level, a "
        "wall or a facade rather than a road",
        100 * out.plane.inlierFraction, degrees(out.plane.tilt));
    throw Error("detect", {}, {}, buf);
  } else {
    std::snprintf(buf, sizeof buf, "z up (road plane %.1f° from level): used as it is",
                  degrees(out.plane.tilt));
    out.orientationNote = buf;
  }
  out.timings.orient = since(t);

  t = Clock::now();
  out.origin = cloud->origin;
  out.segmentation = segmentRuts(*cloud, p.ruts);
  for (const Distress& d : out.segmentation.distresses) out.severity.push_back(severityOf(d));
  out.timings.segment = since(t);

  t = Clock::now();
  const HeightGrid grid = profileGrid(*cloud, p.profileCell);
  ProfileParams profiles = p.profiles;
  if (p.ruts.laneAxis) profiles.along = *p.ruts.laneAxis;
  if (!profiles.origin) profiles.origin = Eigen::Vector2d(grid.x0, grid.y0);
  const std::vector<TransverseProfile> lines = transverseProfiles(grid, profiles);
  out.profiles = profileRuts(lines, p.rutDepth);
  profiles.along.normalize();
  out.lane = profiles;
  out.grid = grid;
  out.transverse = lines;
  out.intervals = rutSummaries(out.profiles, p.summary);
  out.timings.profiles = since(t);
  return out;
}

} // namespace pave
