// Kabsch (§2.2.3) and RANSAC over matched pairs.
#include "pave/registration.hpp"

#include <Eigen/SVD>

#include <random>

namespace pave {

RigidTransform kabsch(std::span<const Eigen::Vector3d> source, std::span<const Eigen::Vector3d> target) {
  if (source.size() != target.size() || source.size() < 3)
    throw Error("registration", {}, {}, "Kabsch needs at least 3 matched pairs");
  // (1) decentralise
  Eigen::Vector3d cs = Eigen::Vector3d::Zero(), ct = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < source.size(); ++i) {
    cs += source[i];
    ct += target[i];
  }
  cs /= static_cast<double>(source.size());
  ct /= static_cast<double>(source.size());
  // (2) covariance H = Σ (s − cs)(t − ct)ᵀ
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < source.size(); ++i) H += (source[i] - cs) * (target[i] - ct).transpose();
  // (3) SVD, (4) R = V Uᵀ with the sign fixed so that det R = +1, (5) t = ct − R cs
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  if (svd.singularValues()(1) <= 1e-12 * std::max(1.0, svd.singularValues()(0)))
    throw Error("registration", {}, {}, "matched points are collinear; the rotation is undetermined");
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
  RigidTransform T = RigidTransform::Identity();
  T.linear() = svd.matrixV() * D * svd.matrixU().transpose();
  T.translation() = ct - T.linear() * cs;
  return T;
}

namespace {

double rotationAngle(const RigidTransform& T) {
  return std::acos(std::clamp((T.linear().trace() - 1.0) / 2.0, -1.0, 1.0));
}

std::vector<int> inliersOf(const RigidTransform& T, std::span<const Eigen::Vector3d> s,
                           std::span<const Eigen::Vector3d> t, double limit) {
  std::vector<int> in;
  const double limit2 = limit * limit;
  for (std::size_t i = 0; i < s.size(); ++i)
    if ((T * s[i] - t[i]).squaredNorm() <= limit2) in.push_back(static_cast<int>(i));
  return in;
}

RigidTransform kabschOf(const std::vector<int>& idx, std::span<const Eigen::Vector3d> s,
                        std::span<const Eigen::Vector3d> t) {
  std::vector<Eigen::Vector3d> a, b;
  a.reserve(idx.size());
  b.reserve(idx.size());
  for (int i : idx) {
    a.push_back(s[static_cast<std::size_t>(i)]);
    b.push_back(t[static_cast<std::size_t>(i)]);
  }
  return kabsch(a, b);
}

} // namespace

RigidEstimate ransacRigid(std::span<const Eigen::Vector3d> source, std::span<const Eigen::Vector3d> target,
                          const RansacRigidParams& p) {
  RigidEstimate best;
  const std::size_t n = std::min(source.size(), target.size());
  if (n < 3) return best;
  std::mt19937_64 rng(p.seed);
  std::uniform_int_distribution<std::size_t> pick(0, n - 1);
  std::vector<int> bestInliers;
  for (int it = 0; it < p.iterations && p.planarHypotheses; ++it) {
    const std::size_t i = pick(rng), j = pick(rng);
    if (i == j) continue;
    const Eigen::Vector2d u = (source[j] - source[i]).head<2>(), v = (target[j] - target[i]).head<2>();
    if (u.norm() < 5 * p.inlierDistance || std::abs(u.norm() - v.norm()) > 2 * p.inlierDistance) continue;
    const double yaw = std::atan2(v.y(), v.x()) - std::atan2(u.y(), u.x());
    const Eigen::Rotation2Dd R(yaw);
    if (std::abs(R.smallestAngle()) > p.maxRotation) continue;
    const Eigen::Vector2d t =
        0.5 * (target[i].head<2>() + target[j].head<2>() - R * (source[i].head<2>() + source[j].head<2>()));
    std::vector<int> in;
    const double limit2 = p.inlierDistance * p.inlierDistance;
    for (std::size_t k = 0; k < n; ++k)
      if ((R * source[k].head<2>() + t - target[k].head<2>()).squaredNorm() <= limit2)
        in.push_back(static_cast<int>(k));
    if (in.size() > bestInliers.size()) bestInliers = std::move(in);
  }
  for (int it = 0; it < p.iterations && !p.planarHypotheses; ++it) {
    const std::size_t i = pick(rng), j = pick(rng), k = pick(rng);
    if (i == j || j == k || i == k) continue;
    // Rigid motions keep distances: reject samples whose pair distances disagree before solving.
    const auto close = [&](std::size_t a, std::size_t b) {
      return std::abs((source[a] - source[b]).norm() - (target[a] - target[b]).norm()) <=
             2 * p.inlierDistance;
    };
    if (!close(i, j) || !close(j, k) || !close(i, k)) continue;
    const Eigen::Vector3d u = source[j] - source[i], v = source[k] - source[i];
    if (u.cross(v).norm() < 1e-3 * u.norm() * v.norm() || u.norm() < 5 * p.inlierDistance) continue;
    const std::array<Eigen::Vector3d, 3> s{source[i], source[j], source[k]},
        t{target[i], target[j], target[k]};
    const RigidTransform T = kabsch(s, t);
    if (rotationAngle(T) > p.maxRotation) continue;
    std::vector<int> in = inliersOf(T, source.first(n), target.first(n), p.inlierDistance);
    if (in.size() > bestInliers.size()) bestInliers = std::move(in);
  }
  if (static_cast<int>(bestInliers.size()) < std::max(3, p.minInliers)) return best;
  // Refit on the consensus in 6-DoF, then once more on the refit's own inliers in 3D.
  RigidTransform T = kabschOf(bestInliers, source, target);
  for (int round = 0; round < 2; ++round) {
    std::vector<int> in = inliersOf(T, source.first(n), target.first(n), p.inlierDistance);
    if (static_cast<int>(in.size()) < std::max(3, p.minInliers)) break;
    T = kabschOf(in, source, target);
    bestInliers = std::move(in);
  }
  double ss = 0;
  for (int i : bestInliers)
    ss += (T * source[static_cast<std::size_t>(i)] - target[static_cast<std::size_t>(i)]).squaredNorm();
  best.transform = T;
  best.rms = std::sqrt(ss / static_cast<double>(bestInliers.size()));
  best.inliers = std::move(bestInliers);
  best.found = true;
  return best;
}

} // namespace pave
