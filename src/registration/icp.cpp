// Point-to-plane ICP of one height grid onto another (2.5D: the partner of a point is the target
// surface under it), coarse to fine over a grid pyramid.
#include "pave/registration.hpp"

#include <Eigen/Dense>

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

namespace pave {

HeightGrid coarsen(const HeightGrid& g, int factor) {
  if (factor <= 1) return g;
  HeightGrid out(g.x0, g.y0, g.cell * factor, (g.rows + factor - 1) / factor, (g.cols + factor - 1) / factor);
  for (int r = 0; r < out.rows; ++r)
    for (int c = 0; c < out.cols; ++c) {
      double sum = 0;
      int n = 0, inside = 0;
      for (int dr = 0; dr < factor; ++dr)
        for (int dc = 0; dc < factor; ++dc) {
          const int rr = r * factor + dr, cc = c * factor + dc;
          if (!g.inside(rr, cc)) continue;
          ++inside;
          if (g.filled(rr, cc)) {
            sum += g.at(rr, cc);
            ++n;
          }
        }
      // Only blocks without holes: a block at a hole's edge would bias the height.
      if (n == inside) out.at(r, c) = static_cast<float>(sum / n);
    }
  return out;
}

namespace {

using Vector6 = Eigen::Matrix<double, 6, 1>;

// The normal equations of the point-to-plane error, summed over the used samples: the upper
// triangle of JᵀJ row by row (21 terms), Jᵀr and the squared residuals.
struct Normal6 {
  std::array<double, 21> A{};
  std::array<double, 6> b{};
  double ss = 0;
  std::size_t used = 0, over = 0, steep = 0;
  void add(const Normal6& o) {
    for (std::size_t k = 0; k < A.size(); ++k) A[k] += o.A[k];
    for (std::size_t k = 0; k < b.size(); ++k) b[k] += o.b[k];
    ss += o.ss;
    used += o.used;
    over += o.over;
    steep += o.steep;
  }
  Eigen::Matrix<double, 6, 6> matrix() const {
    Eigen::Matrix<double, 6, 6> m;
    for (int i = 0, k = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j, ++k) m(i, j) = m(j, i) = A[static_cast<std::size_t>(k)];
    return m;
  }
};

// Every stride-th filled cell of a pyramid level's source grid, as a point at its cell centre.
std::vector<Eigen::Vector3d> sourceSamples(const HeightGrid& src, int stride) {
  std::vector<Eigen::Vector3d> pts;
  for (int r = 0; r < src.rows; r += stride)
    for (int c = 0; c < src.cols; c += stride)
      if (src.filled(r, c)) {
        const Eigen::Vector2d xy = src.cellCentre(r, c);
        pts.emplace_back(xy.x(), xy.y(), src.at(r, c));
      }
  return pts;
}

// One sample q (moved) against the target surface under it, height z and gradient (gx, gy): its
// residual along the surface normal, trimmed beyond `limit` and off walls steeper than maxSlope,
// linearised about c (small turns).
inline void addSample(Normal6& acc, const Eigen::Vector3d& q, double z, double gx, double gy,
                      const Eigen::Vector3d& c, double limit, double maxSlope2) {
  ++acc.over;
  const double g2 = gx * gx + gy * gy;
  if (g2 > maxSlope2) {
    ++acc.steep;
    return;
  }
  const double nz = 1.0 / std::sqrt(1.0 + g2);
  const Eigen::Vector3d n(-gx * nz, -gy * nz, nz);
  const double res = (q.z() - z) * nz;
  if (std::abs(res) > limit) return;
  const Eigen::Vector3d m = (q - c).cross(n);
  const std::array<double, 6> J{m.x(), m.y(), m.z(), n.x(), n.y(), n.z()};
  for (std::size_t a = 0, k = 0; a < 6; ++a) {
    for (std::size_t e = a; e < 6; ++e, ++k) acc.A[k] += J[a] * J[e];
    acc.b[a] += J[a] * res;
  }
  acc.ss += res * res;
  ++acc.used;
}

// The normal equations of samples 0 .. n under T, `surface(q, z, gx, gy)` giving the target surface
// under a moved sample q (false: none). Deterministic: the samples are split and their sums joined in
// the same order whatever the threads do, so that a stitch gives the same bits every time.
template <class Sample, class Surface>
Normal6 normalEquations(std::size_t n, const Sample& sample, const Surface& surface, const RigidTransform& T,
                        const Eigen::Vector3d& c, double limit, double maxSlope) {
  return tbb::parallel_deterministic_reduce(
      tbb::blocked_range<std::size_t>(0, n, 4096), Normal6{},
      [&](const tbb::blocked_range<std::size_t>& range, Normal6 acc) {
        const Eigen::Matrix3d R = T.linear();
        const Eigen::Vector3d t = T.translation();
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
          const Eigen::Vector3d q = R * sample(i) + t;
          double z, gx, gy;
          if (surface(q, z, gx, gy)) addSample(acc, q, z, gx, gy, c, limit, maxSlope * maxSlope);
        }
        return acc;
      },
      [](Normal6 a, const Normal6& b) {
        a.add(b);
        return a;
      });
}

// The update (rotation vector, translation) that solves the normal equations.
Vector6 update(const Normal6& sum) {
  Eigen::Matrix<double, 6, 6> A = sum.matrix();
  // A little damping: on smooth pavement the in-plane motion is weakly constrained.
  A.diagonal().array() += 1e-9 * A.diagonal().maxCoeff();
  return -A.ldlt().solve(Eigen::Map<const Vector6>(sum.b.data()));
}

// The update as a motion: the turn about c, then the translation.
RigidTransform motionOf(const Vector6& x, const Eigen::Vector3d& c) {
  RigidTransform step = RigidTransform::Identity();
  const double angle = x.head<3>().norm();
  if (angle > 0) step.rotate(Eigen::AngleAxisd(angle, x.head<3>() / angle));
  step.pretranslate(c - step.linear() * c + x.tail<3>());
  return step;
}

// The most a motion moves a point within `radius` of c: its translation there plus its turn's arc.
double largestMove(const RigidTransform& M, const Eigen::Vector3d& c, double radius) {
  return (M * c - c).norm() + Eigen::AngleAxisd(M.linear()).angle() * radius;
}

// Gauss–Newton iterations from result.transform over n samples about `centre` (all within `radius`),
// `equations(T, c)` summing them under T about c; with `finest`, they also give the fit's
// RMS, overlap and samples. They stop when a step moves no sample by more than `convergence`, or when
// a step returns to where the one before last was: the trimmed samples then flip between two sets,
// each giving the other's solution, and no step brings them closer.
template <class Equations>
void iterate(IcpResult& result, std::size_t n, const Eigen::Vector3d& centre, double radius,
             const Equations& equations, bool finest, int iterations, double convergence) {
  RigidTransform beforeLast = result.transform;
  for (int it = 0; it < iterations; ++it) {
    const RigidTransform T = result.transform;
    const Eigen::Vector3d c = T * centre;
    const Normal6 sum = equations(T, c);
    ++result.iterations;
    if (finest) {
      result.rms = sum.used ? std::sqrt(sum.ss / static_cast<double>(sum.used))
                            : std::numeric_limits<double>::infinity();
      result.overlap = static_cast<double>(sum.over) / static_cast<double>(n);
      result.samples = sum.used;
      const std::size_t planar = sum.over - sum.steep;
      result.agreement = planar ? static_cast<double>(sum.used) / static_cast<double>(planar) : 0;
    }
    if (sum.used < 6) break;
    const Vector6 x = update(sum);
    if (!x.allFinite()) break;
    const RigidTransform step = motionOf(x, c);
    result.transform = step * T;
    if (largestMove(step, c, radius) < convergence) break;
    if (it > 0 && largestMove(result.transform * beforeLast.inverse(), c, radius) < convergence) break;
    beforeLast = T;
  }
}

// The centre of samples 0 .. n and the radius about it that holds them all.
template <class Sample> std::pair<Eigen::Vector3d, double> extent(std::size_t n, const Sample& sample) {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) centre += sample(i);
  centre /= static_cast<double>(n);
  double radius = 0;
  for (std::size_t i = 0; i < n; ++i) radius = std::max(radius, (sample(i) - centre).squaredNorm());
  return {centre, std::sqrt(radius)};
}

// ICP at one pyramid level: the source grid's samples against the target grid's bilinear surface.
void iterateLevel(IcpResult& result, const std::vector<Eigen::Vector3d>& pts, const HeightGrid& tgt,
                  double limit, bool finest, const IcpParams& p) {
  const auto sample = [&](std::size_t i) { return pts[i]; };
  const auto surface = [&](const Eigen::Vector3d& q, double& z, double& gx, double& gy) {
    return tgt.bilinear(q.x(), q.y(), z, &gx, &gy);
  };
  const auto [centre, radius] = extent(pts.size(), sample);
  iterate(
      result, pts.size(), centre, radius,
      [&](const RigidTransform& T, const Eigen::Vector3d& c) {
        return normalEquations(pts.size(), sample, surface, T, c, limit, p.maxSlope);
      },
      finest, p.iterations, p.convergence);
}

} // namespace

double noiseFloor(const HeightGrid& g, double maxSlope) {
  // Per block of kBlock × kBlock cells with half its cells or more measured, the mean square; the
  // frame's floor is the lower quartile of the blocks', its plainest quarter: a cover's ribs or a
  // grating's bars, over part of the frame, are structure, not noise.
  constexpr int kBlock = 32;
  const int br = (g.rows + kBlock - 1) / kBlock, bc = (g.cols + kBlock - 1) / kBlock;
  std::vector<double> ss(static_cast<std::size_t>(br) * bc, 0.0), n(ss.size(), 0.0);
  for (int r = 1; r + 1 < g.rows; ++r)
    for (int c = 1; c + 1 < g.cols; ++c) {
      const float z = g.at(r, c), n0 = g.at(r - 1, c), n1 = g.at(r + 1, c), w = g.at(r, c - 1),
                  e = g.at(r, c + 1);
      if (std::isnan(z) || std::isnan(n0) || std::isnan(n1) || std::isnan(w) || std::isnan(e)) continue;
      const double gx = (e - w) / (2 * g.cell), gy = (n1 - n0) / (2 * g.cell);
      if (gx * gx + gy * gy > maxSlope * maxSlope) continue;
      const double d = z - 0.25 * (double(n0) + n1 + w + e);
      const std::size_t b = static_cast<std::size_t>(r / kBlock) * bc + static_cast<std::size_t>(c / kBlock);
      ss[b] += d * d;
      n[b] += 1;
    }
  std::vector<double> blocks;
  for (std::size_t b = 0; b < ss.size(); ++b)
    if (n[b] >= 0.5 * kBlock * kBlock) blocks.push_back(ss[b] / n[b]);
  if (blocks.empty()) return 0.0;
  const auto q = blocks.begin() + static_cast<std::ptrdiff_t>(blocks.size() / 4);
  std::nth_element(blocks.begin(), q, blocks.end());
  return std::sqrt(*q);
}

GridPyramid::GridPyramid(const HeightGrid& grid, const std::vector<int>& factors) {
  levels_.emplace_back(1, grid);
  for (int f : factors)
    if (f > 1 && !level(f)) levels_.emplace_back(f, coarsen(grid, f));
}

const HeightGrid* GridPyramid::level(int factor) const {
  for (const auto& [f, g] : levels_)
    if (f == std::max(1, factor)) return &g;
  return nullptr;
}

IcpResult icpPointToPlane(const GridPyramid& source, const GridPyramid& target, const RigidTransform& initial,
                          const IcpParams& p) {
  IcpResult result;
  result.transform = initial;
  if (!source.level(1) || !target.level(1)) return result;
  HeightGrid madeSource, madeTarget; // levels the pyramids lack
  for (std::size_t level = 0; level < p.pyramid.size(); ++level) {
    const int f = std::max(1, p.pyramid[level]);
    const HeightGrid* src = source.level(f);
    if (!src) src = &(madeSource = coarsen(*source.level(1), f));
    const HeightGrid* tgt = target.level(f);
    if (!tgt) tgt = &(madeTarget = coarsen(*target.level(1), f));
    // The coarsest level, coarser than the grid, takes all its cells (IcpParams::stride).
    const bool all = f > 1 && f == *std::max_element(p.pyramid.begin(), p.pyramid.end());
    const std::vector<Eigen::Vector3d> pts = sourceSamples(*src, all ? 1 : std::max(1, p.stride));
    if (pts.size() < 6) continue;
    iterateLevel(result, pts, *tgt, p.maxDistance * f, level + 1 == p.pyramid.size(), p);
  }
  return result;
}

IcpResult icpPointToPlane(const HeightGrid& source, const HeightGrid& target, const RigidTransform& initial,
                          const IcpParams& p) {
  return icpPointToPlane(GridPyramid(source, p.pyramid), GridPyramid(target, p.pyramid), initial, p);
}

CellPoints::CellPoints(const PointCloud& cloud, const Raster& raster)
    : x0_(raster.grid.x0), y0_(raster.grid.y0), cell_(raster.grid.cell), rows_(raster.grid.rows),
      cols_(raster.grid.cols) {
  // A counting sort by cell, reading the cloud in order: its points scattered into their cells'
  // places cost half of gathering them through the raster's own buckets.
  start_.assign(static_cast<std::size_t>(rows_) * cols_ + 1, 0);
  for (std::int32_t k : raster.pointCell)
    if (k >= 0) ++start_[static_cast<std::size_t>(k) + 1];
  std::partial_sum(start_.begin(), start_.end(), start_.begin());
  points_.resize(start_.back());
  std::vector<std::uint32_t> next(start_.begin(), start_.end() - 1);
  const Eigen::Vector3d o = cloud.origin;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const std::int32_t k = raster.pointCell[i];
    if (k < 0) continue; // a spike
    points_[next[static_cast<std::size_t>(k)]++] =
        Eigen::Vector3f(static_cast<float>(cloud.x[i] + o.x() - x0_),
                        static_cast<float>(cloud.y[i] + o.y() - y0_), static_cast<float>(cloud.z[i] + o.z()));
  }
}

bool CellPoints::plane(double x, double y, const LocalPlaneParams& p, double& height, double& gx,
                       double& gy) const {
  const double u = (x - x0_) / cell_, v = (y - y0_) / cell_;
  if (!(u >= 0 && v >= 0 && u < cols_ && v < rows_)) return false;
  const int c = static_cast<int>(u), r = static_cast<int>(v);
  // z = a + b·dx + c·dy by least squares, dx and dy from (x, y), z from the first point's: the sums.
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0, sz = 0, sxz = 0, syz = 0, szz = 0;
  const double lx = x - x0_, ly = y - y0_;
  double z0 = NAN;
  for (int rr = std::max(0, r - p.window); rr <= std::min(rows_ - 1, r + p.window); ++rr) {
    const std::size_t row = static_cast<std::size_t>(rr) * cols_;
    const std::uint32_t b = start_[row + static_cast<std::size_t>(std::max(0, c - p.window))],
                        e = start_[row + static_cast<std::size_t>(std::min(cols_ - 1, c + p.window)) + 1];
    if (b < e && std::isnan(z0)) z0 = points_[b].z();
    for (std::uint32_t k = b; k < e; ++k) {
      const Eigen::Vector3f& q = points_[k];
      const double dx = q.x() - lx, dy = q.y() - ly, z = q.z() - z0;
      n += 1;
      sx += dx, sy += dy, sxx += dx * dx, sxy += dx * dy, syy += dy * dy;
      sz += z, sxz += dx * z, syz += dy * z, szz += z * z;
    }
  }
  if (n < p.minPoints) return false;
  const double mx = sx / n, my = sy / n, mz = sz / n;
  const double cxx = sxx - n * mx * mx, cxy = sxy - n * mx * my, cyy = syy - n * my * my;
  const double cxz = sxz - n * mx * mz, cyz = syz - n * my * mz, czz = szz - n * mz * mz;
  // Points along one line fix no plane: the product of their variances across both axes must be
  // at least (0.03 cell)⁴.
  const double det = cxx * cyy - cxy * cxy;
  if (!(det > 1e-6 * n * n * cell_ * cell_ * cell_ * cell_)) return false;
  gx = (cxz * cyy - cyz * cxy) / det;
  gy = (cyz * cxx - cxz * cxy) / det;
  const double rss = czz - gx * cxz - gy * cyz;
  if (rss > p.maxRoughness * p.maxRoughness * (n - 3)) return false;
  height = z0 + mz - gx * mx - gy * my;
  return std::isfinite(height) && std::isfinite(gx) && std::isfinite(gy);
}

IcpResult icpOnPoints(const CellPoints& source, const CellPoints& target, const RigidTransform& initial,
                      const PointIcpParams& p) {
  IcpResult result;
  result.transform = initial;
  const std::size_t stride = static_cast<std::size_t>(std::max(1, p.stride));
  const std::size_t n = source.size() / stride;
  if (n < 6 || target.empty()) return result;
  const auto sample = [&](std::size_t i) { return source.point(i * stride); };
  const auto surface = [&](const Eigen::Vector3d& q, double& z, double& gx, double& gy) {
    return target.plane(q.x(), q.y(), p.plane, z, gx, gy);
  };
  const auto [centre, radius] = extent(n, sample);
  iterate(
      result, n, centre, radius,
      [&](const RigidTransform& T, const Eigen::Vector3d& c) {
        return normalEquations(n, sample, surface, T, c, p.maxDistance, p.maxSlope);
      },
      true, p.iterations, p.convergence);
  return result;
}

} // namespace pave
