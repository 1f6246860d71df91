// The road raster of the UAV pipeline: road points by cell, depth below the local surface, cell means
// and their 3 × 3 medians.
#include "uav_detail.hpp"

#include "pave/measure.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace pave::detail {

RoadRaster makeRaster(const PointCloud& cloud, const RoadExtraction& road, const LocalSurface& surface,
                      double cell) {
  RoadRaster R;
  R.cell = cell;
  minimumWidth(road.hull, &R.across);
  R.along = Eigen::Vector2d(-R.across.y(), R.across.x());
  double amin = INFINITY, amax = -INFINITY, bmin = INFINITY, bmax = -INFINITY;
  const std::size_t n = cloud.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (!road.road[i]) continue;
    const Eigen::Vector2d q(cloud.x[i], cloud.y[i]);
    amin = std::min(amin, R.across.dot(q)), amax = std::max(amax, R.across.dot(q));
    bmin = std::min(bmin, R.along.dot(q)), bmax = std::max(bmax, R.along.dot(q));
  }
  R.a0 = amin, R.b0 = bmin;
  R.W = static_cast<std::int64_t>((amax - amin) / cell) + 1;
  R.H = static_cast<std::int64_t>((bmax - bmin) / cell) + 1;
  if (R.W * R.H > 400'000'000)
    throw Error("detect", {}, {}, "the road raster would exceed 400 M cells: split the cloud into tiles");
  const auto cells = static_cast<std::size_t>(R.W * R.H);
  R.cellOf.assign(n, kNone);
  R.depth.assign(n, 0.0f);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 8192),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i != r.end(); ++i) {
                        if (!road.road[i]) continue;
                        const std::int64_t a = std::min(R.ia(cloud.x[i], cloud.y[i]), R.W - 1),
                                           b = std::min(R.ib(cloud.x[i], cloud.y[i]), R.H - 1);
                        R.cellOf[i] = static_cast<std::uint32_t>(b * R.W + a);
                        R.depth[i] = static_cast<float>(surface.height(cloud.x[i], cloud.y[i]) - cloud.z[i]);
                      }
                    });
  R.cellStart.assign(cells + 1, 0);
  for (std::size_t i = 0; i < n; ++i)
    if (R.cellOf[i] != kNone) ++R.cellStart[R.cellOf[i] + 1];
  for (std::size_t k = 0; k < cells; ++k) R.cellStart[k + 1] += R.cellStart[k];
  R.order.resize(R.cellStart.back());
  {
    std::vector<std::uint32_t> at(R.cellStart.begin(), R.cellStart.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      if (R.cellOf[i] != kNone) R.order[at[R.cellOf[i]]++] = static_cast<std::uint32_t>(i);
  }
  R.mean.assign(cells, NAN);
  R.median.assign(cells, NAN);
  tbb::parallel_for(std::size_t{0}, cells, [&](std::size_t k) {
    const std::uint32_t s = R.cellStart[k], e = R.cellStart[k + 1];
    if (s == e) return;
    double sum = 0;
    for (std::uint32_t t = s; t != e; ++t) sum += R.depth[R.order[t]];
    R.mean[k] = static_cast<float>(sum / (e - s));
  });
  tbb::parallel_for(std::int64_t{0}, R.H, [&](std::int64_t j) {
    float v[9];
    for (std::int64_t i = 0; i < R.W; ++i) {
      if (std::isnan(R.mean[static_cast<std::size_t>(j * R.W + i)])) continue;
      int m = 0;
      for (std::int64_t dj = -1; dj <= 1; ++dj)
        for (std::int64_t di = -1; di <= 1; ++di) {
          const std::int64_t a = i + di, b = j + dj;
          if (a < 0 || b < 0 || a >= R.W || b >= R.H) continue;
          const float x = R.mean[static_cast<std::size_t>(b * R.W + a)];
          if (!std::isnan(x)) v[m++] = x;
        }
      if (m < 3) continue;
      std::nth_element(v, v + m / 2, v + m);
      R.median[static_cast<std::size_t>(j * R.W + i)] = v[m / 2];
    }
  });
  return R;
}

std::pair<double, double> robustSpread(const std::vector<float>& values) {
  std::vector<float> v;
  const std::size_t step = std::max<std::size_t>(1, values.size() / 1000000);
  for (std::size_t k = 0; k < values.size(); k += step)
    if (!std::isnan(values[k])) v.push_back(values[k]);
  if (v.empty()) return {0.0, 0.0};
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  const float med = *mid;
  for (float& x : v) x = std::abs(x - med);
  std::nth_element(v.begin(), mid, v.end());
  return {1.4826 * *mid, med};
}

} // namespace pave::detail
