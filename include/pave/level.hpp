// Levelling (structured-light paper §2.1, eq. 1–2): fit the road plane z = b0 + b1·x + b2·y by
// multiple linear regression, robust to ruts and outliers (fit, reject, refit), and turn a frame
// into z-up heights above that plane.
//
// The paper subtracts the fitted plane from z (a shear). pavecloud applies the rigid motion that
// takes the fitted plane to z = 0 with its normal up instead: for the few degrees of tilt of a
// hand-held camera the heights are the same to within cos(tilt), and the motion stays rigid, so a
// frame's levelling composes with its registration into one pose (POSES.json maps raw frame
// coordinates to the section by a rigid transform).
//
// Units: metres. Input: any frame, e.g. a camera frame with z = range along the optical axis
// toward the road (the side the sensor is on is taken as "up"). Thread-safe: pure functions.
#pragma once

#include "pave/core.hpp"

#include <cstdint>

namespace pave {

struct LevelParams {
  // A RANSAC start (pave::ransacPlane, vertical distances, planes within 60° of level, scored on
  // about 4000 points): ruts cover a large part of a frame, so a least-squares start is pulled into
  // them; the plane with the most points within `ransacThreshold` is not.
  int ransacIterations = 200;     // random triples tried
  double ransacThreshold = 0.003; // m, inlier distance for the start (above texture depth)
  std::uint64_t seed = 1;         // RANSAC sampling
  int iterations = 4;             // fit–reject–refit rounds after the start
  double rejectSigma = 2.5;       // a point is rejected when |residual| > rejectSigma · σ (σ from the MAD)
  double minRejectDistance = 0.0005; // m, never reject closer than this (sensor noise floor)
  std::size_t maxSamples = 200000;   // points used for the fit (a seeded, regular subsample beyond)
  // Residuals that give the rejection band's σ (a regular subsample of the fit's points beyond):
  // the median of 50 000 is within 0.6 % of the whole's (its standard error, 1.25 σ/√n, over σ).
  std::size_t scaleSamples = 50000;
  // Which side of the plane is up: the side of this point (m, input frame); by default the camera
  // centre, the origin of a camera frame.
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();
};

struct Levelling {
  Eigen::Vector3d coefficients = Eigen::Vector3d::Zero(); // eq. (1): b0, b1, b2 of z = b0 + b1 x + b2 y
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();      // unit plane normal, toward the viewpoint
  RigidTransform transform =
      RigidTransform::Identity(); // input frame → levelled frame (plane at z = 0, z up)
  double residualRms = 0;         // m, RMS distance of the inliers to the plane
  double inlierFraction = 0;      // of the points used for the fit
  double tilt = 0;                // rad, angle between the input z axis and the plane normal
};

// Fits the road plane of `cloud` (local coordinates) and the rigid levelling transform.
// Throws pave::Error when fewer than 3 points or the points are collinear or vertical to the fit.
Levelling levelPlane(const PointCloud& cloud, const LevelParams& params = {});

// The cloud in the levelled frame: `transformed(cloud, levelling.transform)`.
PointCloud levelled(const PointCloud& cloud, const Levelling& levelling);

// The largest plane of a cloud in any orientation (a road, or a wall when there is no road), by
// RANSAC in point–normal form (pave::ransacPlane) on a regular subsample, refitted by PCA on its inliers.
struct DominantPlaneParams {
  int iterations = 300;             // random triples tried
  std::size_t maxSamples = 50000;   // points used (a regular subsample beyond)
  double relativeThreshold = 0.002; // inlier distance as a fraction of the cloud's bounding diagonal,
  double minThreshold = 0.003;      // m, clamped to [min, max]: above texture, below a kerb
  double maxThreshold = 0.05;       // m
  std::uint64_t seed = 1;
};

struct DominantPlane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ(); // unit, with n_z ≥ 0
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   // m, world coordinates, the inliers' mean
  double inlierFraction = 0;                         // of the sampled points within `threshold`
  double threshold = 0;                              // m, the inlier distance used
  double tilt = 0;                                   // rad, between the normal and the z axis
};

// Throws pave::Error when the cloud has fewer than 3 points.
DominantPlane dominantPlane(const PointCloud& cloud, const DominantPlaneParams& params = {});

} // namespace pave
