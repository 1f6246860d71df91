// What a detection returns, whichever method ran (pipeline.hpp, uav.hpp): the distresses and
// every point's class, how the cloud was oriented, the rut depths per profile and interval.
// Units: metres. Results are in the frame the detection worked in (z up, metres): `toLevelled`
// maps the input's world coordinates there, and the reports map them back.
#pragma once

#include "pave/level.hpp"
#include "pave/profile.hpp"
#include "pave/rut.hpp"
#include "pave/severity.hpp"

#include <Eigen/Geometry>

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace pave {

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

} // namespace pave
