// FPFH registration baseline (Rusu et al. 2009) as Open3D 0.16 computes it.
#include "../core/cloud_tree.hpp"
#include "pave/registration.hpp"

#include <Eigen/Eigenvalues>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>

namespace pave {

namespace {

[[noreturn]] void fail(const std::string& message) { throw Error("fpfh", {}, {}, message); }

using detail::CloudSet;
using Tree = detail::CloudTree;

// Open3D's KDTreeFlann builds its nanoflann tree with leaves of 15 points; the same here keeps the
// order of equidistant neighbours as close to Open3D's as the tree allows.
constexpr std::size_t kLeafSize = 15;

// A k-d tree over a cloud's local coordinates; radii in metres. Queries are thread-safe.
class CloudIndex {
public:
  explicit CloudIndex(const PointCloud& cloud)
      : set_{&cloud}, tree_(3, set_, nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize)) {}

  // KDTreeFlann::SearchHybrid of Open3D 0.16: the maxNeighbours nearest, then those with squared
  // distance below radius². Fills idx/d2 (squared distances, ascending); returns the count.
  std::size_t hybrid(const Eigen::Vector3d& q, const NeighbourSearch& s, std::vector<std::uint32_t>& idx,
                     std::vector<double>& d2) const {
    const auto want = static_cast<std::size_t>(s.maxNeighbours);
    idx.resize(want);
    d2.resize(want);
    std::size_t k = tree_.knnSearch(q.data(), want, idx.data(), d2.data());
    k = static_cast<std::size_t>(
        std::lower_bound(d2.begin(), d2.begin() + static_cast<std::ptrdiff_t>(k), s.radius * s.radius) -
        d2.begin());
    idx.resize(k);
    d2.resize(k);
    return k;
  }

private:
  CloudSet set_;
  Tree tree_;
};

void checkSearch(const NeighbourSearch& s, int minNeighbours, const char* what) {
  if (!(s.radius > 0) || !std::isfinite(s.radius))
    fail(std::string(what) + ": search radius must be a positive length, got " + std::to_string(s.radius));
  if (s.maxNeighbours < minNeighbours)
    fail(std::string(what) + ": maxNeighbours must be at least " + std::to_string(minNeighbours) + ", got " +
         std::to_string(s.maxNeighbours));
}

// ComputePairFeatures of Open3D 0.16: (α, φ, θ) of the Darboux frame u = n₁, v = d × u / ‖·‖,
// w = u × v at the point whose normal is nearer the line joining them (the paper's source choice).
// All zero for coincident points or a normal along the joining line.
Eigen::Vector3d pairFeatures(const Eigen::Vector3d& p1, const Eigen::Vector3d& n1, const Eigen::Vector3d& p2,
                             const Eigen::Vector3d& n2) {
  Eigen::Vector3d d = p2 - p1;
  const double length = d.norm();
  if (length == 0.0) return Eigen::Vector3d::Zero();
  Eigen::Vector3d u = n1, other = n2;
  const double angle1 = n1.dot(d) / length, angle2 = n2.dot(d) / length;
  double theta = angle1;
  if (std::acos(std::fabs(angle1)) > std::acos(std::fabs(angle2))) {
    u = n2;
    other = n1;
    d *= -1.0;
    theta = -angle2;
  }
  Eigen::Vector3d v = d.cross(u);
  const double vNorm = v.norm();
  if (vNorm == 0.0) return Eigen::Vector3d::Zero();
  v /= vNorm;
  const Eigen::Vector3d w = u.cross(v);
  const double phi = v.dot(other);
  const double alpha = std::atan2(w.dot(other), u.dot(other));
  return {alpha, phi, theta};
}

int bin(double scaled) {
  return std::clamp(static_cast<int>(std::floor(scaled)), 0, FpfhDescriptors::kBins - 1);
}

// Simplified point feature histograms (the paper's SPFH), Open3D's ComputeSPFHFeature.
std::vector<double> spfh(const PointCloud& cloud, std::span<const Eigen::Vector3d> normals,
                         const CloudIndex& index, const NeighbourSearch& search) {
  constexpr int D = FpfhDescriptors::kDims, B = FpfhDescriptors::kBins;
  std::vector<double> out(cloud.size() * D, 0.0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cloud.size()), [&](const auto& range) {
    std::vector<std::uint32_t> idx;
    std::vector<double> d2;
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const Eigen::Vector3d p = cloud.local(i);
      const std::size_t k = index.hybrid(p, search, idx, d2);
      if (k <= 1) continue;
      double* h = &out[i * D];
      const double increment = 100.0 / static_cast<double>(k - 1);
      // idx[0] is the point itself (nearest, at distance 0)
      for (std::size_t m = 1; m < k; ++m) {
        const Eigen::Vector3d f = pairFeatures(p, normals[i], cloud.local(idx[m]), normals[idx[m]]);
        h[bin(B * (f[0] + std::numbers::pi) / (2.0 * std::numbers::pi))] += increment;
        h[B + bin(B * (f[1] + 1.0) * 0.5)] += increment;
        h[2 * B + bin(B * (f[2] + 1.0) * 0.5)] += increment;
      }
    }
  });
  return out;
}

// The voxel index of a point, Open3D's floor((p − (min − voxel/2)) / voxel).
using VoxelKey = std::array<std::int64_t, 3>;

} // namespace

PointCloud voxelDownsample(const PointCloud& cloud, double voxel) {
  if (!(voxel > 0) || !std::isfinite(voxel))
    fail("voxel must be a positive length, got " + std::to_string(voxel));
  PointCloud out;
  out.origin = cloud.origin;
  out.crs = cloud.crs;
  out.coordinateType = cloud.coordinateType;
  if (cloud.empty()) return out;
  const std::size_t n = cloud.size();
  Eigen::Vector3d lo = cloud.local(0), hi = lo;
  for (std::size_t i = 0; i < n; ++i) {
    if (!cloud.local(i).allFinite()) fail("point " + std::to_string(i) + " has a non-finite coordinate");
    lo = lo.cwiseMin(cloud.local(i));
    hi = hi.cwiseMax(cloud.local(i));
  }
  const Eigen::Vector3d minBound = lo - Eigen::Vector3d::Constant(0.5 * voxel);
  if ((hi - lo).maxCoeff() + voxel > voxel * static_cast<double>(std::numeric_limits<std::int32_t>::max()))
    fail("voxel " + std::to_string(voxel) + " m is too small for the cloud's extent");
  std::vector<std::pair<VoxelKey, std::uint32_t>> keyed(n);
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) {
    const Eigen::Vector3d r = (cloud.local(i) - minBound) / voxel;
    keyed[i] = {VoxelKey{static_cast<std::int64_t>(std::floor(r.x())),
                         static_cast<std::int64_t>(std::floor(r.y())),
                         static_cast<std::int64_t>(std::floor(r.z()))},
                static_cast<std::uint32_t>(i)};
  });
  // (key, index) pairs are distinct, so the order, and each voxel's summation order, is unique.
  tbb::parallel_sort(keyed.begin(), keyed.end());
  std::vector<std::size_t> starts;
  for (std::size_t i = 0; i < n; ++i)
    if (i == 0 || keyed[i].first != keyed[i - 1].first) starts.push_back(i);
  starts.push_back(n);
  const std::size_t voxels = starts.size() - 1;
  out.resize(voxels);
  tbb::parallel_for(std::size_t{0}, voxels, [&](std::size_t v) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (std::size_t j = starts[v]; j < starts[v + 1]; ++j) sum += cloud.local(keyed[j].second);
    const Eigen::Vector3d c = sum / static_cast<double>(starts[v + 1] - starts[v]);
    out.x[v] = c.x();
    out.y[v] = c.y();
    out.z[v] = c.z();
  });
  return out;
}

std::vector<Eigen::Vector3d> estimateNormals(const PointCloud& cloud, const NormalParams& p) {
  checkSearch(p.search, 3, "normals");
  if (!(p.up.norm() > 0) || !p.up.allFinite()) fail("normals: the up direction must be a non-zero vector");
  std::vector<Eigen::Vector3d> normals(cloud.size(), p.up.normalized());
  if (cloud.empty()) return normals;
  const CloudIndex index(cloud);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cloud.size()), [&](const auto& range) {
    std::vector<std::uint32_t> idx;
    std::vector<double> d2;
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const std::size_t k = index.hybrid(cloud.local(i), p.search, idx, d2);
      if (k < 3) continue;
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (std::size_t m = 0; m < k; ++m) centroid += cloud.local(idx[m]);
      centroid /= static_cast<double>(k);
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (std::size_t m = 0; m < k; ++m) {
        const Eigen::Vector3d d = cloud.local(idx[m]) - centroid;
        cov += d * d.transpose();
      }
      if (!(cov.trace() > 0)) continue; // coincident points: no direction of least spread
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
      Eigen::Vector3d n = eig.eigenvectors().col(0); // least spread: eigenvalues ascending
      if (n.dot(p.up) < 0) n = -n;
      normals[i] = n;
    }
  });
  return normals;
}

FpfhDescriptors computeFpfh(const PointCloud& cloud, std::span<const Eigen::Vector3d> normals,
                            const FpfhFeatureParams& p) {
  checkSearch(p.search, 2, "fpfh");
  if (normals.size() != cloud.size())
    fail(std::to_string(normals.size()) + " normals for " + std::to_string(cloud.size()) + " points");
  constexpr int D = FpfhDescriptors::kDims, B = FpfhDescriptors::kBins;
  FpfhDescriptors out;
  out.values.assign(cloud.size() * D, 0.0);
  if (cloud.empty()) return out;
  const CloudIndex index(cloud);
  const std::vector<double> simple = spfh(cloud, normals, index, p.search);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cloud.size()), [&](const auto& range) {
    std::vector<std::uint32_t> idx;
    std::vector<double> d2;
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const std::size_t k = index.hybrid(cloud.local(i), p.search, idx, d2);
      if (k <= 1) continue;
      double* h = &out.values[i * D];
      std::array<double, 3> sum{0.0, 0.0, 0.0};
      for (std::size_t m = 1; m < k; ++m) {
        if (d2[m] == 0.0) continue;
        // Open3D divides by the squared distance (KDTreeFlann's distance2)
        const double* s = &simple[static_cast<std::size_t>(idx[m]) * D];
        for (int j = 0; j < D; ++j) {
          const double value = s[j] / d2[m];
          sum[static_cast<std::size_t>(j / B)] += value;
          h[j] += value;
        }
      }
      for (double& s : sum)
        if (s != 0.0) s = 100.0 / s;
      const double* own = &simple[i * D];
      for (int j = 0; j < D; ++j) h[j] = h[j] * sum[static_cast<std::size_t>(j / B)] + own[j];
    }
  });
  return out;
}

namespace {

constexpr int kDims = FpfhDescriptors::kDims;
using Descriptor = Eigen::Matrix<double, 1, kDims>;
using DescriptorRows = Eigen::Matrix<double, Eigen::Dynamic, kDims, Eigen::RowMajor>;

Eigen::Map<const DescriptorRows> rows(const FpfhDescriptors& d) {
  return {d.values.data(), static_cast<Eigen::Index>(d.size()), kDims};
}

// nanoflann's dataset concept over row-major 33-D descriptors.
struct DescriptorSet {
  const DescriptorRows* d;
  std::size_t kdtree_get_point_count() const { return static_cast<std::size_t>(d->rows()); }
  double kdtree_get_pt(std::size_t i, std::size_t j) const {
    return (*d)(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
  }
  template <class B> bool kdtree_get_bbox(B&) const { return false; }
};

using DescriptorTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Adaptor<double, DescriptorSet, double>, DescriptorSet,
                                        kDims, std::uint32_t>;

// The k-d tree searches descriptors turned onto their principal axes. A rotation keeps L2 distances
// (up to rounding), but FPFH spreads unevenly (the variance falls by 10⁵ over 30 axes; 3 are empty,
// each sub-histogram summing to 200), and splitting along the principal axes makes a query visit a
// few leaves instead of most: on two 60 000-point pavement frames one direction took 124 s on the
// raw bins (Open3D's way), 3 s turned.
struct PrincipalAxes {
  Descriptor mean;
  Eigen::Matrix<double, kDims, kDims> axes; // columns, by decreasing variance

  PrincipalAxes(const FpfhDescriptors& a, const FpfhDescriptors& b) {
    const auto A = rows(a), B = rows(b);
    mean = (A.colwise().sum() + B.colwise().sum()) / static_cast<double>(A.rows() + B.rows());
    Eigen::Matrix<double, kDims, kDims> scatter = (A.rowwise() - mean).transpose() * (A.rowwise() - mean);
    scatter += (B.rowwise() - mean).transpose() * (B.rowwise() - mean);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, kDims, kDims>> eig(scatter);
    axes = eig.eigenvectors().rowwise().reverse();
  }
  DescriptorRows operator()(const FpfhDescriptors& d) const { return (rows(d).rowwise() - mean) * axes; }
};

// For the rows `which` of `query` (all when empty) the nearest row of `base`; entries not asked
// for are left at 0.
std::vector<std::uint32_t> nearest(const DescriptorRows& base, const DescriptorRows& query,
                                   const std::vector<std::uint32_t>& which) {
  const DescriptorSet set{&base};
  const DescriptorTree tree(kDims, set, nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize));
  std::vector<std::uint32_t> nn(static_cast<std::size_t>(query.rows()), 0);
  const std::size_t count = which.empty() ? nn.size() : which.size();
  tbb::parallel_for(std::size_t{0}, count, [&](std::size_t k) {
    const std::size_t i = which.empty() ? k : which[k];
    std::uint32_t idx = 0;
    double d2 = 0;
    const Descriptor q = query.row(static_cast<Eigen::Index>(i));
    if (tree.knnSearch(q.data(), 1, &idx, &d2) >= 1) nn[i] = idx;
  });
  return nn;
}

} // namespace

std::vector<Match> matchFpfh(const FpfhDescriptors& source, const FpfhDescriptors& target, bool mutual) {
  std::vector<Match> out;
  if (source.size() == 0 || target.size() == 0) return out;
  const PrincipalAxes turn(source, target);
  const DescriptorRows s = turn(source), t = turn(target);
  const std::vector<std::uint32_t> forward = nearest(t, s, {});
  const auto pair = [&](std::size_t i) {
    const std::size_t j = forward[i];
    double d2 = 0;
    for (std::size_t k = 0; k < std::size_t{kDims}; ++k) d2 += std::pow(source.at(i)[k] - target.at(j)[k], 2);
    return Match{static_cast<int>(i), static_cast<int>(j), static_cast<float>(std::sqrt(d2))};
  };
  if (mutual) {
    // Search back only from the targets some source chose: the others cannot be mutual.
    std::vector<char> chosen(target.size(), 0);
    for (std::uint32_t j : forward) chosen[j] = 1;
    std::vector<std::uint32_t> which;
    for (std::size_t j = 0; j < target.size(); ++j)
      if (chosen[j]) which.push_back(static_cast<std::uint32_t>(j));
    const std::vector<std::uint32_t> back = nearest(s, t, which);
    for (std::size_t i = 0; i < source.size(); ++i)
      if (back[forward[i]] == i) out.push_back(pair(i));
    // Open3D: "mutual correspondence set should not be too small" (3 · ransac_n)
    if (out.size() >= 9) return out;
    out.clear();
  }
  for (std::size_t i = 0; i < source.size(); ++i) out.push_back(pair(i));
  return out;
}

FpfhFrame describeFpfh(const PointCloud& cloud, const FpfhParams& p) {
  if (cloud.empty()) fail("cannot describe an empty cloud");
  FpfhFrame f;
  f.points = voxelDownsample(cloud, p.voxel);
  f.normals = estimateNormals(f.points, p.normals);
  f.descriptors = computeFpfh(f.points, f.normals, p.feature);
  return f;
}

RigidEstimate registerFpfh(const FpfhFrame& source, const FpfhFrame& target, const FpfhParams& p) {
  if (source.points.empty() || target.points.empty()) fail("cannot register an empty frame");
  if (source.descriptors.size() != source.points.size() || target.descriptors.size() != target.points.size())
    fail("a frame's descriptors and points differ in number");
  const std::vector<Match> matches = matchFpfh(source.descriptors, target.descriptors, p.mutual);
  // RANSAC in the target's local frame, so that large (projected) world coordinates keep precision.
  const Eigen::Vector3d shift = source.points.origin - target.points.origin;
  std::vector<Eigen::Vector3d> s, t;
  s.reserve(matches.size());
  t.reserve(matches.size());
  for (const Match& m : matches) {
    s.push_back(shift + source.points.local(static_cast<std::size_t>(m.source)));
    t.push_back(target.points.local(static_cast<std::size_t>(m.target)));
  }
  RigidEstimate e = ransacRigid(s, t, p.ransac);
  // local: t_local = T (s_world − o_t) → world: T_w = Translate(o_t) · T · Translate(−o_t)
  const Eigen::Vector3d& o = target.points.origin;
  e.transform = Eigen::Translation3d(o) * e.transform * Eigen::Translation3d(-o);
  return e;
}

RigidEstimate registerFpfh(const PointCloud& source, const PointCloud& target, const FpfhParams& p) {
  if (source.empty() || target.empty()) fail("cannot register an empty cloud");
  return registerFpfh(describeFpfh(source, p), describeFpfh(target, p), p);
}

} // namespace pave
