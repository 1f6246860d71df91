// The dominant plane of any cloud, in any orientation (RANSAC in point–normal form).
#include "pave/level.hpp"

#include "pave/geometry.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace pave {

DominantPlane dominantPlane(const PointCloud& cloud, const DominantPlaneParams& p) {
  if (cloud.size() < 3) throw Error("level", {}, {}, "a plane needs at least 3 points");
  const std::size_t step = std::max<std::size_t>(1, cloud.size() / std::max<std::size_t>(3, p.maxSamples));
  std::vector<Eigen::Vector3d> pts;
  for (std::size_t i = 0; i < cloud.size(); i += step) pts.push_back(cloud.local(i));
  Eigen::AlignedBox3d box;
  for (const auto& q : pts) box.extend(q);
  const double threshold =
      std::clamp(p.relativeThreshold * box.diagonal().norm(), p.minThreshold, p.maxThreshold);
  const RansacPlane best =
      ransacPlane(pts, {.iterations = p.iterations, .threshold = threshold, .seed = p.seed});
  // Least squares (PCA) on the consensus.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  for (const auto& q : pts)
    if (best.distanceTo(q) <= threshold) mean += q, ++n;
  DominantPlane out;
  if (n < 3) return out;
  mean /= static_cast<double>(n);
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& q : pts)
    if (best.distanceTo(q) <= threshold) C += (q - mean) * (q - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(C);
  Eigen::Vector3d normal = eig.eigenvectors().col(0);
  if (normal.z() < 0) normal = -normal;
  out.normal = normal;
  out.point = mean + cloud.origin;
  out.inlierFraction = static_cast<double>(n) / static_cast<double>(pts.size());
  out.threshold = threshold;
  out.tilt = std::acos(std::clamp(normal.z(), -1.0, 1.0));
  return out;
}

} // namespace pave
