// Units → orientation → method → profiles: what `pavecloud detect` runs.
#include "pave/pipeline.hpp"

#include "pave/raster.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

namespace pave {

namespace {

double degrees(double rad) { return rad * 180.0 / std::numbers::pi; }

[[noreturn]] void fail(const std::string& message) { throw Error("detect", {}, {}, message); }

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

// The rotation that takes the named axis to +z (a proper rotation: -z turns about x).
Eigen::Matrix3d axisToZ(UpAxis a) {
  Eigen::Vector3d v = Eigen::Vector3d::UnitZ();
  switch (a) {
  case UpAxis::PlusX: v = Eigen::Vector3d::UnitX(); break;
  case UpAxis::MinusX: v = -Eigen::Vector3d::UnitX(); break;
  case UpAxis::PlusY: v = Eigen::Vector3d::UnitY(); break;
  case UpAxis::MinusY: v = -Eigen::Vector3d::UnitY(); break;
  case UpAxis::MinusZ:
    return Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  default: return Eigen::Matrix3d::Identity();
  }
  return Eigen::Quaterniond::FromTwoVectors(v, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

void refuseWall(const DominantPlane& plane, const DetectParams& p, const char* why) {
  if (plane.tilt <= p.maxRoadTilt) return;
  char buf[256];
  std::snprintf(
      buf, sizeof buf,
      "no dominant road surface: the largest plane (%.0f %% of the points) is %.0f° from level with "
      "z up (%s), a wall or a facade rather than a road",
      100 * plane.inlierFraction, degrees(plane.tilt), why);
  fail(buf);
}

// Up for a plane tilted from every axis's level: the side of a sensor at the origin when it stands
// off the plane (a scan's own frame), else the side of the axis nearest the normal (a phone's y up).
Eigen::Vector3d upOf(const DominantPlane& plane, bool& fromOrigin) {
  Eigen::Vector3d n = plane.normal;
  const double offset = n.dot(-plane.point); // signed distance of the origin above the plane
  fromOrigin = std::abs(offset) >= 0.1;
  if (fromOrigin) return offset < 0 ? Eigen::Vector3d(-n) : n;
  Eigen::Index axis = 0;
  n.cwiseAbs().maxCoeff(&axis);
  return n[axis] < 0 ? Eigen::Vector3d(-n) : n;
}

} // namespace

std::string_view detectMethodName(DetectMethod m) {
  switch (m) {
  case DetectMethod::Auto: return "auto";
  case DetectMethod::RansacDbscan: return "ransac-dbscan";
  case DetectMethod::Verticality: return "verticality";
  }
  return "auto";
}

std::string_view upAxisName(UpAxis a) {
  constexpr std::array<std::string_view, 7> names{"auto", "x", "-x", "y", "-y", "z", "-z"};
  return names[static_cast<std::size_t>(a)];
}

std::string_view orientationName(Orientation o) {
  constexpr std::array<std::string_view, 4> names{"z_up", "camera_frame", "levelled", "axis_up"};
  return names[static_cast<std::size_t>(o)];
}

HeightGrid profileGrid(const PointCloud& cloud, double cell, double spacing) {
  RasterParams raster;
  // A cell finer than the points leaves whole rows and columns empty, which no fill along rows or
  // columns reaches: at least 1.5 point spacings.
  raster.cell = std::max(cell, 1.5 * (spacing > 0 ? spacing : cloudStats(cloud).spacing));
  return rasterize(cloud, raster).grid;
}

Detection detectDistresses(const PointCloud& input, const DetectParams& p) {
  if (input.size() == 0) fail("the cloud has no points");
  input.validate();
  Detection out;
  Stopwatch t;
  char buf[512];

  // Into metres: a CRS in feet is scaled, its world coordinates with it.
  const Eigen::Vector3d unit(input.crs.horizontalUnit, input.crs.horizontalUnit, input.crs.verticalUnit);
  PointCloud work;
  const PointCloud* cloud = &input;
  auto apply = [&](const Eigen::Affine3d& T) {
    work = transformed(*cloud, T);
    cloud = &work;
    out.toLevelled = T * out.toLevelled;
  };
  std::string units;
  if (!unit.isApproxToConstant(1.0, 1e-12)) {
    apply(Eigen::Affine3d(unit.asDiagonal()));
    std::snprintf(buf, sizeof buf, "; the CRS's units taken to metres (× %.10g horizontal, × %.10g vertical)",
                  unit.x(), unit.z());
    units = buf;
  }

  out.plane = dominantPlane(*cloud, p.plane);
  auto requireRoadPlane = [&] {
    if (out.plane.inlierFraction >= p.minRoadFraction) return;
    std::snprintf(buf, sizeof buf,
                  "no dominant road surface: the largest plane holds %.0f %% of the points (need %.0f %%)",
                  100 * out.plane.inlierFraction, 100 * p.minRoadFraction);
    fail(buf);
  };
  // Up is known (named, or z by a CRS), or found from the dominant plane, which must then be one.
  const bool upKnown = p.up != UpAxis::Auto || input.crs.known();
  if (!upKnown) requireRoadPlane();
  // The dominant plane of a turned cloud is the plane turned (normal kept n_z ≥ 0).
  auto turnPlane = [&](const Eigen::Matrix3d& R) {
    out.plane.point = R * out.plane.point;
    out.plane.normal = R * out.plane.normal;
    if (out.plane.normal.z() < 0) out.plane.normal = -out.plane.normal;
    out.plane.tilt = std::acos(std::clamp(out.plane.normal.z(), -1.0, 1.0));
  };
  if (p.up != UpAxis::Auto) {
    const Eigen::Matrix3d R = axisToZ(p.up);
    if (p.up != UpAxis::PlusZ) {
      out.orientation = Orientation::AxisUp;
      apply(Eigen::Affine3d(R));
      turnPlane(R);
    }
    std::snprintf(buf, sizeof buf, "%s up as given (road plane %.1f° from level)%s",
                  std::string(upAxisName(p.up)).c_str(), degrees(out.plane.tilt), units.c_str());
  } else if (input.crs.known()) {
    std::snprintf(buf, sizeof buf, "z up by its CRS (road plane %.1f° from level): used as it is%s",
                  degrees(out.plane.tilt), units.c_str());
  } else if (looksLikeCameraFrame(*cloud, out.plane, p)) {
    out.orientation = Orientation::CameraFrame;
    PointCloud sensor = *cloud;
    sensor.setOrigin(Eigen::Vector3d::Zero()); // the sensor at the origin: levelling in its frame
    const Levelling lv = levelPlane(sensor, p.level);
    work = levelled(sensor, lv);
    cloud = &work;
    out.toLevelled = Eigen::Affine3d(lv.transform) * out.toLevelled;
    std::snprintf(buf, sizeof buf,
                  "camera frame (sensor at the origin, road %.3f m away, tilt %.1f°): levelled, the sensor's "
                  "side up",
                  std::abs(out.plane.normal.dot(out.plane.point)), degrees(lv.tilt));
  } else if (out.plane.tilt <= p.levelAbove) {
    std::snprintf(buf, sizeof buf, "z up (road plane %.1f° from level): used as it is",
                  degrees(out.plane.tilt));
  } else {
    // Turned so that the plane's up side is +z, then levelled by regression (LevelParams).
    out.orientation = Orientation::Levelled;
    bool fromOrigin = false;
    const Eigen::Vector3d up = upOf(out.plane, fromOrigin);
    const Eigen::Matrix3d R =
        Eigen::Quaterniond::FromTwoVectors(up, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const double tilt = out.plane.tilt;
    apply(Eigen::Affine3d(R));
    LevelParams level = p.level;
    level.viewpoint = R * out.plane.point + Eigen::Vector3d(0, 0, 1e3); // far above: up stays up
    const Levelling lv = levelPlane(*cloud, level);
    apply(Eigen::Affine3d(lv.transform));
    std::snprintf(
        buf, sizeof buf,
        "levelled: the road plane was %.1f° from level with z up; up taken as (%.3f, %.3f, %.3f), %s",
        degrees(tilt), up.x(), up.y(), up.z(),
        fromOrigin ? "the side of a sensor at the origin" : "the side of the axis nearest the normal");
  }
  out.orientationNote = buf;
  out.timings.orient = t.seconds();

  // The method: the UAV paper's for a survey with more than road in it, the structured-light paper's
  // for a patch or section of road.
  t.restart();
  out.method = p.method != DetectMethod::Auto ? p.method
               : looksLikeUavCloud(*cloud)    ? DetectMethod::Verticality
                                              : DetectMethod::RansacDbscan;
  out.origin = cloud->origin;
  if (out.method == DetectMethod::RansacDbscan && upKnown) {
    // The verticality method finds its road among walls and verges; this one needs the road to be it.
    requireRoadPlane();
    refuseWall(out.plane, p, p.up != UpAxis::Auto ? "--up" : "a CRS");
  }
  if (out.method == DetectMethod::Verticality) {
    UavDetection uav = detectByVerticality(*cloud, p.uav);
    out.segmentation = std::move(uav.detection.segmentation);
    out.severity = std::move(uav.detection.severity);
    out.orientationNote += "; " + uav.detection.orientationNote;
    out.timings.segment = t.seconds();
    return out;
  }
  out.segmentation = segmentRuts(*cloud, p.ruts);
  for (const Distress& d : out.segmentation.distresses) out.severity.push_back(distressSeverity(d));
  out.timings.segment = t.seconds();

  t.restart();
  const HeightGrid grid = profileGrid(*cloud, p.profileCell, out.segmentation.spacing);
  ProfileParams profiles = p.profiles;
  if (p.ruts.measure.laneAxis) profiles.along = *p.ruts.measure.laneAxis;
  if (!profiles.origin) profiles.origin = Eigen::Vector2d(grid.x0, grid.y0);
  const std::vector<TransverseProfile> lines = transverseProfiles(grid, profiles);
  out.profiles = profileRuts(lines, p.rutDepth);
  profiles.along.normalize();
  out.lane = profiles;
  out.grid = grid;
  out.transverse = lines;
  out.intervals = rutSummaries(out.profiles, p.summary);
  out.timings.profiles = t.seconds();
  return out;
}

} // namespace pave
