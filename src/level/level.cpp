#include "pave/level.hpp"

#include "pave/geometry.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

namespace pave {

namespace {

// Least squares fit of eq. (1) to the flagged points; returns false when degenerate.
bool fitPlane(const std::vector<Eigen::Vector3d>& pts, const std::vector<char>& use, Eigen::Vector3d& b) {
  // Centred normal equations keep the 3×3 system well conditioned far from the origin.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (use[i]) {
      mean += pts[i];
      ++n;
    }
  if (n < 3) return false;
  mean /= static_cast<double>(n);
  Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
  Eigen::Vector2d r = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (use[i]) {
      const Eigen::Vector3d d = pts[i] - mean;
      A += d.head<2>() * d.head<2>().transpose();
      r += d.head<2>() * d.z();
    }
  if (std::abs(A.determinant()) <= 1e-12 * A.trace() * A.trace()) return false;
  const Eigen::Vector2d slope = A.ldlt().solve(r);
  b = {mean.z() - slope.dot(mean.head<2>()), slope.x(), slope.y()};
  return true;
}

// The RANSAC start: the plane z = b0 + b1 x + b2 y through a random triple with the most points near
// it, by vertical distance (within 60° of level it orders planes like the true one), scored on about
// 4000 of the points.
RansacPlane ransacStart(const std::vector<Eigen::Vector3d>& pts, const LevelParams& params) {
  return ransacPlane(pts, {.iterations = params.ransacIterations,
                           .threshold = params.ransacThreshold,
                           .distance = PlaneDistance::Vertical,
                           .minNormalZ = 0.5,
                           .scoreStride = std::max<std::size_t>(1, pts.size() / 4000),
                           .seed = params.seed});
}

} // namespace

Levelling levelPlane(const PointCloud& cloud, const LevelParams& params) {
  if (cloud.size() < 3) throw Error("level", {}, {}, "need at least 3 points to fit the road plane");
  // A regular subsample keeps the fit cheap on million-point frames and is deterministic.
  const std::size_t step =
      std::max<std::size_t>(1, cloud.size() / std::max<std::size_t>(params.maxSamples, 3));
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(cloud.size() / step + 1);
  for (std::size_t i = 0; i < cloud.size(); i += step) pts.push_back(cloud.local(i));

  std::vector<char> use(pts.size(), 1);
  if (const RansacPlane start = ransacStart(pts, params); start.inliers >= 3)
    for (std::size_t i = 0; i < pts.size(); ++i) use[i] = start.distanceTo(pts[i]) <= params.ransacThreshold;
  Eigen::Vector3d b;
  std::vector<double> residual(pts.size()), absResidual;
  const std::size_t scaleStep =
      std::max<std::size_t>(1, pts.size() / std::max<std::size_t>(params.scaleSamples, 1));
  for (int it = 0; it < std::max(1, params.iterations); ++it) {
    if (!fitPlane(pts, use, b))
      throw Error("level", {}, {}, "the points do not span a plane that is a height function of x and y");
    if (it + 1 == params.iterations) break;
    for (std::size_t i = 0; i < pts.size(); ++i)
      residual[i] = pts[i].z() - (b[0] + b[1] * pts[i].x() + b[2] * pts[i].y());
    absResidual.clear();
    for (std::size_t i = 0; i < pts.size(); i += scaleStep)
      if (use[i]) absResidual.push_back(std::abs(residual[i]));
    const double limit = rejectionBand(absResidual, params.rejectSigma, params.minRejectDistance);
    for (std::size_t i = 0; i < pts.size(); ++i) use[i] = std::abs(residual[i]) <= limit;
  }

  Levelling out;
  out.coefficients = b;
  Eigen::Vector3d n(-b[1], -b[2], 1.0);
  n.normalize();
  // The plane point at the foot of the viewpoint (local coordinates).
  const Eigen::Vector3d view = params.viewpoint - cloud.origin;
  const Eigen::Vector3d onPlane(view.x(), view.y(), b[0] + b[1] * view.x() + b[2] * view.y());
  const Eigen::Vector3d foot = view - n * n.dot(view - onPlane);
  if (n.dot(view - foot) < 0) n = -n;
  out.normal = n;
  out.tilt = std::acos(std::clamp(std::abs(n.z()), 0.0, 1.0));

  // A camera looking down at the road has its normal near −z: turn it over about x first (camera
  // y down becomes y up), so that the remaining minimal rotation is small and its axis stable.
  const Eigen::Matrix3d flip =
      n.z() < 0 ? Eigen::Matrix3d(Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()))
                : Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d R = rotationToZ(flip * n) * flip;
  out.transform = RigidTransform::Identity();
  out.transform.linear() = R;
  out.transform.translation() = -R * (cloud.origin + foot); // acts on world coordinates

  double ss = 0;
  std::size_t inliers = 0;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (use[i]) {
      const double d = n.dot(pts[i] - foot);
      ss += d * d;
      ++inliers;
    }
  out.residualRms = std::sqrt(ss / static_cast<double>(std::max<std::size_t>(inliers, 1)));
  out.inlierFraction = static_cast<double>(inliers) / static_cast<double>(pts.size());
  return out;
}

PointCloud levelled(const PointCloud& cloud, const Levelling& levelling) {
  return transformed(cloud, levelling.transform);
}

} // namespace pave
