// Units → orientation → method → profiles: what `pavecloud detect` runs.
#include "pave/pipeline.hpp"

#include "pave/geometry.hpp"
#include "pave/raster.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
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
  return rotationToZ(v);
}

void refuseWall(const DominantPlane& plane, const DetectParams& p, const char* why) {
  if (plane.tilt <= p.maxRoadTilt) return;
  fail(fmt::format(
      "no dominant road surface: the largest plane ({:.0f} % of the points) is {:.0f}° from level "
      "with z up ({}), a wall or a facade rather than a road",
      100 * plane.inlierFraction, degrees(plane.tilt), why));
}

void requireRoadPlane(const DominantPlane& plane, const DetectParams& p) {
  if (plane.inlierFraction >= p.minRoadFraction) return;
  fail(fmt::format("no dominant road surface: the largest plane holds {:.0f} % of the points (need {:.0f} %)",
                   100 * plane.inlierFraction, 100 * p.minRoadFraction));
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

// The cloud on its way to the levelled frame: the input until the first transform, then its own
// transformed copy; every transform is also composed into `toLevelled`.
class WorkingCloud {
public:
  WorkingCloud(const PointCloud& input, Eigen::Affine3d& toLevelled)
      : cloud_(&input), toLevelled_(toLevelled) {}
  WorkingCloud(const WorkingCloud&) = delete;
  WorkingCloud& operator=(const WorkingCloud&) = delete;

  const PointCloud& cloud() const { return *cloud_; }
  void apply(const Eigen::Affine3d& T) { replace(transformed(*cloud_, T), T); }
  // `moved` is the cloud taken by T (in a frame of its own choosing, as the camera frame's levelling).
  void replace(PointCloud moved, const Eigen::Affine3d& T) {
    copy_ = std::move(moved);
    cloud_ = &copy_;
    toLevelled_ = T * toLevelled_;
  }

private:
  const PointCloud* cloud_;
  PointCloud copy_;
  Eigen::Affine3d& toLevelled_;
};

// The dominant plane of a turned cloud is the plane turned (normal kept n_z ≥ 0).
void turnPlane(DominantPlane& plane, const Eigen::Matrix3d& R) {
  plane.point = R * plane.point;
  plane.normal = R * plane.normal;
  if (plane.normal.z() < 0) plane.normal = -plane.normal;
  plane.tilt = std::acos(std::clamp(plane.normal.z(), -1.0, 1.0));
}

// A camera frame levelled in the sensor's own frame (the sensor at the origin), its side up.
std::string levelCameraFrame(WorkingCloud& w, const DetectParams& p, Detection& out) {
  out.orientation = Orientation::CameraFrame;
  PointCloud sensor = w.cloud();
  sensor.setOrigin(Eigen::Vector3d::Zero());
  const Levelling lv = levelPlane(sensor, p.level);
  w.replace(levelled(sensor, lv), Eigen::Affine3d(lv.transform));
  return fmt::format(
      "camera frame (sensor at the origin, road {:.3f} m away, tilt {:.1f}°): levelled, the sensor's side up",
      std::abs(out.plane.normal.dot(out.plane.point)), degrees(lv.tilt));
}

// Turned so that the plane's up side is +z, then levelled by regression (LevelParams).
std::string levelTiltedScan(WorkingCloud& w, const DetectParams& p, Detection& out) {
  out.orientation = Orientation::Levelled;
  bool fromOrigin = false;
  const Eigen::Vector3d up = upOf(out.plane, fromOrigin);
  const Eigen::Matrix3d R = rotationToZ(up);
  w.apply(Eigen::Affine3d(R));
  LevelParams level = p.level;
  level.viewpoint = R * out.plane.point + Eigen::Vector3d(0, 0, 1e3); // far above: up stays up
  const Levelling lv = levelPlane(w.cloud(), level);
  w.apply(Eigen::Affine3d(lv.transform));
  return fmt::format(
      "levelled: the road plane was {:.1f}° from level with z up; up taken as ({:.3f}, {:.3f}, "
      "{:.3f}), {}",
      degrees(out.plane.tilt), up.x(), up.y(), up.z(),
      fromOrigin ? "the side of a sensor at the origin" : "the side of the axis nearest the normal");
}

// Up as named, or z by a CRS, or found from the dominant plane (a camera frame, a tilted scan): the
// cloud turned or levelled accordingly; returns the orientation note. `units`: the note's suffix on
// the CRS's units.
std::string orient(WorkingCloud& w, bool hasCrs, const std::string& units, const DetectParams& p,
                   Detection& out) {
  if (p.up != UpAxis::Auto) {
    const Eigen::Matrix3d R = axisToZ(p.up);
    if (p.up != UpAxis::PlusZ) {
      out.orientation = Orientation::AxisUp;
      w.apply(Eigen::Affine3d(R));
      turnPlane(out.plane, R);
    }
    return fmt::format("{} up as given (road plane {:.1f}° from level){}", upAxisName(p.up),
                       degrees(out.plane.tilt), units);
  }
  if (hasCrs)
    return fmt::format("z up by its CRS (road plane {:.1f}° from level): used as it is{}",
                       degrees(out.plane.tilt), units);
  if (looksLikeCameraFrame(w.cloud(), out.plane, p)) return levelCameraFrame(w, p, out);
  if (out.plane.tilt <= p.levelAbove)
    return fmt::format("z up (road plane {:.1f}° from level): used as it is", degrees(out.plane.tilt));
  return levelTiltedScan(w, p, out);
}

// Transverse profiles on the height raster (Detection::grid): rut depth by straightedge and wire per
// wheel path, and the per-interval summaries.
void measureProfiles(const PointCloud& cloud, const DetectParams& p, Detection& out) {
  const HeightGrid grid = profileGrid(cloud, p.profileCell, out.segmentation.spacing);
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

Detection detectDistresses(const PointCloud& input, const DetectParams& p) {
  if (input.size() == 0) fail("the cloud has no points");
  input.validate();
  Detection out;
  Stopwatch t;

  // Into metres: a CRS in feet is scaled, its world coordinates with it.
  const Eigen::Vector3d unit(input.crs.horizontalUnit, input.crs.horizontalUnit, input.crs.verticalUnit);
  WorkingCloud w(input, out.toLevelled);
  std::string units;
  if (!unit.isApproxToConstant(1.0, 1e-12)) {
    w.apply(Eigen::Affine3d(unit.asDiagonal()));
    units = fmt::format("; the CRS's units taken to metres (× {:.10g} horizontal, × {:.10g} vertical)",
                        unit.x(), unit.z());
  }

  out.plane = dominantPlane(w.cloud(), p.plane);
  // Up is known (named, or z by a CRS), or found from the dominant plane, which must then be one.
  const bool upKnown = p.up != UpAxis::Auto || input.crs.known();
  if (!upKnown) requireRoadPlane(out.plane, p);
  out.orientationNote = orient(w, input.crs.known(), units, p, out);
  out.timings.orient = t.seconds();

  // The method: the UAV paper's for a survey with more than road in it, the structured-light paper's
  // for a patch or section of road.
  t.restart();
  const PointCloud& cloud = w.cloud();
  out.method = p.method != DetectMethod::Auto ? p.method
               : looksLikeUavCloud(cloud)     ? DetectMethod::Verticality
                                              : DetectMethod::RansacDbscan;
  out.origin = cloud.origin;
  if (out.method == DetectMethod::RansacDbscan && upKnown) {
    // The verticality method finds its road among walls and verges; this one needs the road to be it.
    requireRoadPlane(out.plane, p);
    refuseWall(out.plane, p, p.up != UpAxis::Auto ? "--up" : "a CRS");
  }
  if (out.method == DetectMethod::Verticality) {
    UavDetection uav = detectByVerticality(cloud, p.uav);
    out.segmentation = std::move(uav.detection.segmentation);
    out.severity = std::move(uav.detection.severity);
    out.orientationNote += "; " + uav.detection.orientationNote;
    out.timings.segment = t.seconds();
    return out;
  }
  out.segmentation = segmentRuts(cloud, p.ruts);
  for (const Distress& d : out.segmentation.distresses) out.severity.push_back(distressSeverity(d));
  out.timings.segment = t.seconds();

  t.restart();
  measureProfiles(cloud, p, out);
  out.timings.profiles = t.seconds();
  return out;
}

} // namespace pave
