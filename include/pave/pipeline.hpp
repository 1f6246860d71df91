// The end-to-end runs the commands call: a cloud in, every result out, no files.
//
// detectDistresses (structured-light paper §2.3 and the rut depths engineers report): the cloud is
// oriented (a camera frame is levelled, a z-up cloud kept as it is, anything else refused), the
// improved RANSAC–DBSCAN segments and measures its distresses, and transverse profiles give rut
// depth by straightedge and wire per wheel path with per-interval summaries. Results are in the
// levelled frame; `toLevelled` maps the input's world coordinates there.
// Units: metres. Thread-safety: pure functions (TBB inside).
#pragma once

#include "pave/level.hpp"
#include "pave/profile.hpp"
#include "pave/rut.hpp"
#include "pave/severity.hpp"

#include <string>
#include <vector>

namespace pave {

enum class Orientation : std::uint8_t {
  ZUp,         // the cloud's dominant plane is within maxRoadTilt of level: used as it is
  CameraFrame, // z = ±range of a sensor at the origin: levelled, the sensor's side up
};

struct DetectParams {
  DominantPlaneParams plane;
  double maxRoadTilt = 0.5236;   // rad (30°): a steeper dominant plane is no road (a wall)
  double minRoadFraction = 0.2;  // of the points on the dominant plane, at least (else a tree, rubble)
  double cameraMinRange = 0.1;   // m, a camera frame's plane lies this far from the origin, at least,
  double cameraMaxRange = 20;    // m, and at most, and the optical axis meets it inside the cloud
  double cameraMaxTilt = 0.7854; // rad (45°), between the optical axis and the road's normal, at most
  LevelParams level;             // levelling of a camera frame
  RutParams ruts;
  double profileCell = 0.002; // m, raster for the transverse profiles
  ProfileParams profiles;     // along = ruts.laneAxis when that is given
  RutDepthParams rutDepth;
  RutSummaryParams summary;
};

struct DetectTimings {
  double orient = 0, segment = 0, profiles = 0; // s
  double total() const { return orient + segment + profiles; }
};

struct Detection {
  Orientation orientation = Orientation::ZUp;
  std::string orientationNote;                            // what was done to the cloud, for the report
  DominantPlane plane;                                    // of the input
  RigidTransform toLevelled = RigidTransform::Identity(); // input world → the frame of the results
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();       // m, results' world = origin + their local xyz
  RutSegmentation segmentation;                           // per input point, in input order
  std::vector<Severity> severity;                         // per segmentation.distresses entry
  std::vector<ProfileRuts> profiles;                      // straightedge and wire per profile
  std::vector<RutInterval> intervals;
  // What the profiles were taken from, for maps and plots: the height raster of the results' frame
  // (x0, y0 in its world xy; heights local, world z = origin.z + z), the profiles themselves, and
  // the lane frame they were taken in (origin resolved, `along` a unit vector).
  HeightGrid grid;
  std::vector<TransverseProfile> transverse;
  ProfileParams lane;
  DetectTimings timings;
};

// The height raster transverse profiles are taken from (Detection::grid): median heights in cells of
// `cell`, or 1.5 point spacings where the points are sparser; the cloud z up, the grid in its world xy.
HeightGrid profileGrid(const PointCloud& cloud, double cell = 0.002);

// Throws pave::Error for an empty cloud, non-finite coordinates, or a cloud without a dominant road
// surface (the message says what was found instead).
Detection detectDistresses(const PointCloud& cloud, const DetectParams& params = {});

} // namespace pave
