// Registration errors against ground truth (structured-light paper §3.2): P-P, P-Pl, section error.
#include "../core/cloud_tree.hpp"
#include "pave/eval.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <string>

namespace pave {

namespace {

using detail::CloudSet;
using Tree = detail::CloudTree;

// A k-d tree over one frame's points; queries in world coordinates. Queries are thread-safe.
class FrameIndex {
public:
  explicit FrameIndex(const PointCloud& cloud)
      : cloud_(&cloud), set_{&cloud}, tree_(3, set_, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {}

  // m, distance from `world` to the nearest point.
  double nearest(const Eigen::Vector3d& world) const {
    const Eigen::Vector3d q = world - cloud_->origin;
    std::uint32_t idx = 0;
    double d2 = 0;
    if (tree_.knnSearch(q.data(), 1, &idx, &d2) < 1) return INFINITY;
    return std::sqrt(d2);
  }

  // m, distance from `world` to the least-squares plane of its k nearest points; NaN below 3.
  double planeDistance(const Eigen::Vector3d& world, int k) const {
    const Eigen::Vector3d q = world - cloud_->origin;
    std::uint32_t idx[64];
    double d2[64];
    const std::size_t want = static_cast<std::size_t>(std::clamp(k, 3, 64));
    const std::size_t n = tree_.knnSearch(q.data(), want, idx, d2);
    if (n < 3) return NAN;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (std::size_t j = 0; j < n; ++j) centroid += cloud_->local(idx[j]);
    centroid /= static_cast<double>(n);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (std::size_t j = 0; j < n; ++j) {
      const Eigen::Vector3d d = cloud_->local(idx[j]) - centroid;
      cov += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    // The normal is the direction of least spread (eigenvalues ascending).
    return std::abs(eig.eigenvectors().col(0).dot(q - centroid));
  }

private:
  const PointCloud* cloud_;
  CloudSet set_;
  Tree tree_;
};

// A regular subsample of a frame's point indices (frames from the sensor are disordered, so this
// is also a spatially uniform one).
std::vector<std::size_t> sample(std::size_t n, std::size_t maxPoints) {
  const std::size_t stride = maxPoints == 0 || n <= maxPoints ? 1 : (n + maxPoints - 1) / maxPoints;
  std::vector<std::size_t> out;
  out.reserve(n / stride + 1);
  for (std::size_t i = 0; i < n; i += stride) out.push_back(i);
  return out;
}

double mean(const std::vector<double>& v) {
  if (v.empty()) return NAN;
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  if (v.size() % 2 == 1) return *mid;
  return 0.5 * (*mid + *std::max_element(v.begin(), mid));
}

PairError pairError(const FrameIndex& index, const PointCloud& frame, const RigidTransform& estimated,
                    const RigidTransform& truth, bool registered, const RegistrationEvalParams& p) {
  PairError out;
  out.registered = registered;
  const std::vector<std::size_t> picked = sample(frame.size(), p.maxPoints);
  std::vector<std::uint8_t> inOverlap(picked.size(), 0);
  tbb::parallel_for(std::size_t{0}, picked.size(), [&](std::size_t j) {
    inOverlap[j] = index.nearest(truth * frame.world(picked[j])) <= p.overlapRadius ? 1 : 0;
  });
  std::vector<std::size_t> used;
  for (std::size_t j = 0; j < picked.size(); ++j)
    if (inOverlap[j]) used.push_back(picked[j]);
  out.overlap = picked.empty() ? 0.0 : static_cast<double>(used.size()) / static_cast<double>(picked.size());
  // Frames that do not overlap at all in truth: their rigid error is still scored, on every point.
  if (used.empty()) used = picked;
  out.points = used.size();

  std::vector<double> floor(used.size());
  tbb::parallel_for(std::size_t{0}, used.size(), [&](std::size_t j) {
    floor[j] = index.planeDistance(truth * frame.world(used[j]), p.planeNeighbours);
  });
  out.pointToPlaneTruth = mean(floor);
  if (!registered) return out;

  std::vector<double> pp(used.size()), ppl(used.size());
  tbb::parallel_for(std::size_t{0}, used.size(), [&](std::size_t j) {
    const Eigen::Vector3d w = frame.world(used[j]);
    const Eigen::Vector3d e = estimated * w;
    pp[j] = (e - truth * w).norm();
    ppl[j] = index.planeDistance(e, p.planeNeighbours);
  });
  out.pointToPoint = mean(pp);
  out.pointToPointMax = pp.empty() ? NAN : *std::max_element(pp.begin(), pp.end());
  out.pointToPlane = mean(ppl);
  out.pointToPlaneMedian = median(ppl);
  const RigidTransform delta = truth.inverse() * estimated;
  out.rotationError = Eigen::AngleAxisd(delta.linear()).angle();
  out.success = out.pointToPoint <= p.successDistance;
  return out;
}

SectionError sectionError(int section, const std::vector<int>& members, const std::vector<PointCloud>& frames,
                          const EstimatedPoses& estimated, const std::vector<RigidTransform>& truth,
                          const RegistrationEvalParams& p) {
  SectionError out;
  out.section = section;
  out.frames = members;
  std::vector<std::vector<std::size_t>> picked;
  std::size_t total = 0;
  for (int f : members) {
    picked.push_back(sample(frames[static_cast<std::size_t>(f)].size(), p.maxPoints));
    total += picked.back().size();
  }
  out.points = total;
  if (members.size() < 2) return out;
  Eigen::Matrix3Xd a(3, static_cast<Eigen::Index>(total)), b(3, static_cast<Eigen::Index>(total));
  Eigen::Index col = 0;
  for (std::size_t m = 0; m < members.size(); ++m) {
    const auto f = static_cast<std::size_t>(members[m]);
    for (std::size_t i : picked[m]) {
      const Eigen::Vector3d w = frames[f].world(i);
      a.col(col) = estimated.poses[f] * w;
      b.col(col) = truth[f] * w;
      ++col;
    }
  }
  // Kabsch (Umeyama without scale): the section's best rigid placement in the lane, so that only
  // the frames' disagreement with each other remains.
  RigidTransform align;
  align.matrix() = Eigen::umeyama(a, b, false);
  double sum = 0;
  for (Eigen::Index c = 0; c < a.cols(); ++c) {
    const double e = (align * Eigen::Vector3d(a.col(c)) - b.col(c)).norm();
    sum += e;
    out.max = std::max(out.max, e);
  }
  out.mean = sum / static_cast<double>(a.cols());
  return out;
}

} // namespace

std::vector<double> localPlaneDistances(const PointCloud& reference, std::span<const Eigen::Vector3d> queries,
                                        int neighbours) {
  std::vector<double> out(queries.size(), NAN);
  if (reference.size() < 3) return out;
  const FrameIndex index(reference);
  tbb::parallel_for(std::size_t{0}, queries.size(),
                    [&](std::size_t j) { out[j] = index.planeDistance(queries[j], neighbours); });
  return out;
}

RegistrationErrors registrationErrors(const std::vector<PointCloud>& frames, const EstimatedPoses& estimated,
                                      const std::vector<RigidTransform>& truth,
                                      const RegistrationEvalParams& params) {
  const std::size_t n = frames.size();
  if (estimated.poses.size() != n)
    throw Error("eval", {}, {},
                std::to_string(estimated.poses.size()) + " estimated poses for " + std::to_string(n) +
                    " frames");
  if (truth.size() != n)
    throw Error("eval", {}, {},
                std::to_string(truth.size()) + " true poses for " + std::to_string(n) + " frames");
  if (!estimated.sectionOf.empty() && estimated.sectionOf.size() != n)
    throw Error("eval", {}, {},
                std::to_string(estimated.sectionOf.size()) + " section indices for " + std::to_string(n) +
                    " frames");
  for (std::size_t i = 0; i < n; ++i)
    if (frames[i].empty()) throw Error("eval", {}, "frame " + std::to_string(i), "the frame has no points");
  if (params.planeNeighbours < 3 || params.planeNeighbours > 64)
    throw Error("eval", {}, {}, "planeNeighbours must be within 3..64");
  const auto sectionOf = [&](std::size_t i) {
    return estimated.sectionOf.empty() ? 0 : estimated.sectionOf[i];
  };

  RegistrationErrors out;
  if (n >= 2) out.pairs.resize(n - 1);
  tbb::parallel_for(std::size_t{1}, n, [&](std::size_t i) {
    const FrameIndex index(frames[i - 1]);
    const RigidTransform e = estimated.poses[i - 1].inverse() * estimated.poses[i];
    const RigidTransform g = truth[i - 1].inverse() * truth[i];
    PairError r = pairError(index, frames[i], e, g, sectionOf(i) == sectionOf(i - 1), params);
    r.frame = static_cast<int>(i);
    out.pairs[i - 1] = r;
  });

  std::map<int, std::vector<int>> members;
  for (std::size_t i = 0; i < n; ++i) members[sectionOf(i)].push_back(static_cast<int>(i));
  for (const auto& [section, frameList] : members)
    out.sections.push_back(sectionError(section, frameList, frames, estimated, truth, params));

  RegistrationSummary& s = out.summary;
  s.pairs = out.pairs.size();
  std::vector<double> pp, ppl, floor;
  for (const PairError& r : out.pairs) {
    if (!std::isnan(r.pointToPlaneTruth)) floor.push_back(r.pointToPlaneTruth);
    if (!r.registered) continue;
    ++s.registered;
    if (r.success) ++s.succeeded;
    pp.push_back(r.pointToPoint);
    if (!std::isnan(r.pointToPlane)) ppl.push_back(r.pointToPlane);
    if (s.worstPair < 0 || r.pointToPoint > s.worstPointToPoint) {
      s.worstPair = r.frame;
      s.worstPointToPoint = r.pointToPoint;
    }
    s.maxPointToPoint =
        std::isnan(s.maxPointToPoint) ? r.pointToPointMax : std::max(s.maxPointToPoint, r.pointToPointMax);
  }
  if (s.pairs > 0) {
    s.registeredFraction = static_cast<double>(s.registered) / static_cast<double>(s.pairs);
    s.successFraction = static_cast<double>(s.succeeded) / static_cast<double>(s.pairs);
  }
  s.meanPointToPoint = mean(pp);
  s.meanPointToPlane = mean(ppl);
  s.meanPointToPlaneTruth = mean(floor);
  // Sections of one frame have no error to show; they would only dilute the mean.
  double sum = 0;
  std::size_t count = 0;
  for (const SectionError& sec : out.sections) {
    if (sec.frames.size() < 2) continue;
    sum += sec.mean * static_cast<double>(sec.points);
    count += sec.points;
    s.sectionMax = std::isnan(s.sectionMax) ? sec.max : std::max(s.sectionMax, sec.max);
  }
  if (count > 0) s.sectionMean = sum / static_cast<double>(count);
  return out;
}

} // namespace pave
