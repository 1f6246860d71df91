// The end-to-end run `pavecloud detect` calls: a cloud in, every result out, no files.
//
// detectDistresses: the cloud is taken into metres (a CRS in feet), oriented (DetectParams::up: a
// camera frame or a tilted scan levelled, a y-up phone scan turned z up, a wall refused where up is
// known), its distresses detected by the method (the structured-light paper's improved RANSAC–DBSCAN,
// or the UAV paper's verticality method for a survey with more than road in it) and measured, and
// transverse profiles give rut depth by straightedge and wire per wheel path with per-interval
// summaries. Results are in the levelled frame; `toLevelled` maps the input's world coordinates there.
// Units: metres. Thread-safety: pure functions (TBB inside).
#pragma once

#include "pave/detection.hpp"
#include "pave/uav.hpp"

#include <string>
#include <vector>

namespace pave {

struct DetectParams {
  DetectMethod method = DetectMethod::Auto;
  // Orientation: up as named, or (auto) z up where the cloud has a CRS, else found from its dominant
  // plane: a camera frame is levelled the sensor's side up, a plane tilted more than levelAbove is
  // turned level. The wall refusal (maxRoadTilt) stands where z is up by a CRS or by --up.
  UpAxis up = UpAxis::Auto;
  double levelAbove = 0.1745; // rad (10°): steeper than any road's grade, a dominant plane is not z up
  DominantPlaneParams plane;
  double maxRoadTilt = 0.5236;   // rad (30°): a steeper dominant plane is no road (a wall)
  double minRoadFraction = 0.2;  // of the points on the dominant plane, at least (else a tree, rubble)
  double cameraMinRange = 0.1;   // m, a camera frame's plane lies this far from the origin, at least,
  double cameraMaxRange = 20;    // m, and at most, and the optical axis meets it inside the cloud
  double cameraMaxTilt = 0.7854; // rad (45°), between the optical axis and the road's normal, at most
  LevelParams level;             // levelling of a camera frame
  RutParams ruts;                // method ransac-dbscan
  VerticalityParams uav;         // method verticality
  double profileCell = 0.002;    // m, raster for the transverse profiles
  ProfileParams profiles;        // along = ruts.laneAxis when that is given
  RutDepthParams rutDepth;
  RutSummaryParams summary;
};

// The height raster transverse profiles are taken from (Detection::grid): median heights in cells of
// `cell`, or 1.5 point spacings where the points are sparser (`spacing`, m: the cloud's mean point
// spacing where known, else 0 and found); the cloud z up, the grid in its world xy.
HeightGrid profileGrid(const PointCloud& cloud, double cell = 0.002, double spacing = 0);

// Throws pave::Error for an empty cloud, non-finite coordinates, or a cloud without a dominant road
// surface (the message says what was found instead).
Detection detectDistresses(const PointCloud& cloud, const DetectParams& params = {});

} // namespace pave
