// One cluster of the UAV pipeline outlined, measured and classed (paper §3.3, Figs. 11–13).
#include "uav_detail.hpp"

#include "pave/measure.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace pave::detail {

namespace {

// Rows of a polygon's interior on the raster: the cells whose centres it holds (even–odd rule).
template <class F>
void forEachCellInside(const RoadRaster& R, const std::vector<Eigen::Vector2d>& poly, F&& f) {
  std::vector<Eigen::Vector2d> q(poly.size());
  double bmin = INFINITY, bmax = -INFINITY;
  for (std::size_t k = 0; k < poly.size(); ++k) {
    q[k] = {R.across.dot(poly[k]), R.along.dot(poly[k])};
    bmin = std::min(bmin, q[k].y()), bmax = std::max(bmax, q[k].y());
  }
  const auto j0 = std::max<std::int64_t>(0, static_cast<std::int64_t>((bmin - R.b0) / R.cell) - 1);
  const auto j1 = std::min<std::int64_t>(R.H - 1, static_cast<std::int64_t>((bmax - R.b0) / R.cell) + 1);
  std::vector<double> xs;
  for (std::int64_t j = j0; j <= j1; ++j) {
    const double b = R.b0 + (static_cast<double>(j) + 0.5) * R.cell;
    xs.clear();
    for (std::size_t k = 0; k < q.size(); ++k) {
      const Eigen::Vector2d& u = q[k];
      const Eigen::Vector2d& v = q[(k + 1) % q.size()];
      if ((u.y() <= b) != (v.y() <= b)) xs.push_back(u.x() + (b - u.y()) / (v.y() - u.y()) * (v.x() - u.x()));
    }
    std::sort(xs.begin(), xs.end());
    for (std::size_t k = 0; k + 1 < xs.size(); k += 2) {
      const auto i0 =
          std::max<std::int64_t>(0, static_cast<std::int64_t>(std::ceil((xs[k] - R.a0) / R.cell - 0.5)));
      const auto i1 = std::min<std::int64_t>(
          R.W - 1, static_cast<std::int64_t>(std::floor((xs[k + 1] - R.a0) / R.cell - 0.5)));
      for (std::int64_t i = i0; i <= i1; ++i) f(static_cast<std::uint32_t>(j * R.W + i));
    }
  }
}

// The sample points, a `sub`-th of a cell apart, where the depth field (the cells' medians, bilinear
// between cell centres) is at least `level`, in the cells next to the cluster's cells `own` (sorted):
// their boundary is the contour at that level, not the outer edges of whole cells.
std::vector<Eigen::Vector2d> contourSamples(const RoadRaster& R, const std::vector<std::uint32_t>& own,
                                            double level, int sub) {
  std::vector<Eigen::Vector2d> out;
  const auto field = [&](std::int64_t i, std::int64_t j) {
    if (i < 0 || j < 0 || i >= R.W || j >= R.H) return 0.0;
    const float v = R.median[static_cast<std::size_t>(j * R.W + i)];
    return std::isnan(v) ? 0.0 : static_cast<double>(v);
  };
  std::vector<std::uint32_t> cells;
  for (std::uint32_t k : own) {
    const std::int64_t ci = k % R.W, cj = k / R.W;
    for (std::int64_t dj = -1; dj <= 1; ++dj)
      for (std::int64_t di = -1; di <= 1; ++di) {
        const std::int64_t a = ci + di, b = cj + dj;
        if (a >= 0 && b >= 0 && a < R.W && b < R.H) cells.push_back(static_cast<std::uint32_t>(b * R.W + a));
      }
  }
  std::sort(cells.begin(), cells.end());
  cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
  for (std::uint32_t k : cells) {
    const auto a = static_cast<std::int64_t>(k % R.W), b = static_cast<std::int64_t>(k / R.W);
    for (int sj = 0; sj < sub; ++sj)
      for (int si = 0; si < sub; ++si) {
        // In cell units from the centre of cell (0, 0).
        const double fa = static_cast<double>(a) - 0.5 + (si + 0.5) / sub;
        const double fb = static_cast<double>(b) - 0.5 + (sj + 0.5) / sub;
        const auto ia = static_cast<std::int64_t>(std::floor(fa)),
                   ib = static_cast<std::int64_t>(std::floor(fb));
        const double u = fa - static_cast<double>(ia), v = fb - static_cast<double>(ib);
        const double z = (1 - u) * (1 - v) * field(ia, ib) + u * (1 - v) * field(ia + 1, ib) +
                         (1 - u) * v * field(ia, ib + 1) + u * v * field(ia + 1, ib + 1);
        if (z >= level)
          out.push_back(R.across * (R.a0 + (fa + 0.5) * R.cell) + R.along * (R.b0 + (fb + 0.5) * R.cell));
      }
  }
  return out;
}

// A rut's length along its axis where the depth of its middle (the central half of its width,
// mean of the cells' mean depths, over 3 bins of a cell, above the road's median depth) is at least
// `endDepth`, searched up to 0.5 m beyond the footprint's ends: a rut tapers out, and the candidate threshold
// cuts its ends short.
double rutLength(const RoadRaster& R, const std::vector<std::uint32_t>& foot, const Eigen::Vector2d& axis,
                 double endDepth, double baseline) {
  const Eigen::Vector2d across(-axis.y(), axis.x());
  double smin = INFINITY, smax = -INFINITY;
  std::int64_t i0 = R.W, i1 = -1, j0 = R.H, j1 = -1;
  for (std::uint32_t k : foot) {
    const std::int64_t i = k % R.W, j = k / R.W;
    const double s = axis.dot(R.centre(i, j));
    smin = std::min(smin, s), smax = std::max(smax, s);
    i0 = std::min(i0, i), i1 = std::max(i1, i), j0 = std::min(j0, j), j1 = std::max(j1, j);
  }
  const double reach = 0.5;
  const auto E = static_cast<std::int64_t>(std::ceil(reach / R.cell));
  const double s0 = smin - reach;
  const auto bins = static_cast<std::size_t>((smax - smin + 2 * reach) / R.cell) + 1;
  const auto binOf = [&](double s) {
    return static_cast<std::size_t>(std::clamp((s - s0) / R.cell, 0.0, static_cast<double>(bins - 1)));
  };
  std::vector<double> lo(bins, INFINITY), hi(bins, -INFINITY);
  for (std::uint32_t k : foot) {
    const Eigen::Vector2d q = R.centre(k % R.W, k / R.W);
    const std::size_t b = binOf(axis.dot(q));
    lo[b] = std::min(lo[b], across.dot(q)), hi[b] = std::max(hi[b], across.dot(q));
  }
  const std::size_t first = binOf(smin), last = binOf(smax);
  // Bins without footprint take the band of the nearest bin with one.
  for (std::size_t b = first + 1; b <= last; ++b)
    if (!std::isfinite(lo[b])) lo[b] = lo[b - 1], hi[b] = hi[b - 1];
  for (std::size_t b = 0; b < first; ++b) lo[b] = lo[first], hi[b] = hi[first];
  for (std::size_t b = last + 1; b < bins; ++b) lo[b] = lo[last], hi[b] = hi[last];
  std::vector<double> sum(bins, 0.0), count(bins, 0.0);
  for (std::int64_t j = std::max<std::int64_t>(0, j0 - E); j <= std::min(R.H - 1, j1 + E); ++j)
    for (std::int64_t i = std::max<std::int64_t>(0, i0 - E); i <= std::min(R.W - 1, i1 + E); ++i) {
      const float v = R.mean[static_cast<std::size_t>(j * R.W + i)];
      if (std::isnan(v)) continue;
      const Eigen::Vector2d q = R.centre(i, j);
      const double s = axis.dot(q);
      if (s < s0 || s > smax + reach) continue;
      const std::size_t b = binOf(s);
      const double mid = (lo[b] + hi[b]) / 2, quarter = (hi[b] - lo[b]) / 4;
      if (std::abs(across.dot(q) - mid) > quarter) continue;
      sum[b] += v, count[b] += 1;
    }
  const auto depthAt = [&](std::size_t b) { // mean over bins b − 1 … b + 1
    double s = 0, c = 0;
    for (std::size_t k = b >= 1 ? b - 1 : 0; k <= std::min(bins - 1, b + 1); ++k) s += sum[k], c += count[k];
    return c > 0 ? s / c : 0.0;
  };
  std::size_t a = first, e = last;
  while (a > 0 && depthAt(a - 1) >= baseline + endDepth) --a;
  while (e + 1 < bins && depthAt(e + 1) >= baseline + endDepth) ++e;
  return (smax - smin) + static_cast<double>((first - a) + (e - last)) * R.cell;
}

} // namespace

Severity reportSeverity(const Distress& d) {
  switch (d.cls) {
  case DistressClass::Rut: return rutSeverity(d.maxDepth);
  case DistressClass::Pothole: return potholeSeverity(d.maxDepth);
  case DistressClass::Crack: return crackSeverity(d.width);
  default: return Severity::None;
  }
}

Measured measureCluster(const PointCloud& cloud, const RoadRaster& R, const std::vector<std::uint32_t>& pts,
                        const std::vector<std::uint8_t>& isCandidate, const VerticalityParams& p,
                        double alpha, double tolerance, std::optional<double> level, double baseline) {
  Measured m;
  Distress& d = m.d;
  d.points = pts.size();
  // Outline: the alpha shape of the cluster's points.
  std::vector<Eigen::Vector2d> xy(pts.size());
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < pts.size(); ++k) {
    xy[k] = {cloud.x[pts[k]], cloud.y[pts[k]]};
    centroid += cloud.local(pts[k]);
  }
  d.centroid = centroid / static_cast<double>(pts.size());
  // Depth rule: the contour at the threshold of the depth field (the cells' medians, bilinear between
  // cell centres), sampled at a quarter cell near the cluster's cells, so that the outline runs where
  // the depth crosses the threshold, not along the outer edges of whole cells. Else the alpha shape
  // of the points.
  std::vector<std::uint32_t> own;
  for (std::uint32_t i : pts) own.push_back(R.cellOf[i]);
  std::sort(own.begin(), own.end());
  own.erase(std::unique(own.begin(), own.end()), own.end());
  constexpr int kSub = 4;
  const double step = R.cell / kSub;
  const auto outlineAt = [&](std::optional<double> at) {
    if (!at) return alphaShape(xy, {.alpha = alpha});
    return alphaShape(contourSamples(R, own, *at, kSub), {.alpha = step, .cell = step / 2});
  };
  const auto setOutline = [&](const std::vector<std::vector<Eigen::Vector2d>>& rings) {
    if (rings.empty()) return false;
    d.polygon = simplifyRing(smoothRing(rings.front(), R.cell), tolerance);
    d.area = polygonArea(d.polygon);
    d.perimeter = polygonPerimeter(d.polygon);
    d.diameter = feretDiameter(d.polygon);
    d.caliperWidth = minimumWidth(d.polygon);
    d.elongation = d.caliperWidth > 0 ? d.diameter / d.caliperWidth : 0;
    return true;
  };
  if (!setOutline(outlineAt(level))) return m;
  // Principal axis of the points, and the extents along and across it.
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& q : xy) mean += q;
  mean /= static_cast<double>(xy.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& q : xy) cov.noalias() += (q - mean) * (q - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
  d.principalAxis = es.eigenvectors().col(1).normalized();
  d.axis = d.principalAxis;
  double lo = INFINITY, hi = -INFINITY, lo2 = INFINITY, hi2 = -INFINITY;
  for (const auto& q : d.polygon) {
    lo = std::min(lo, d.axis.dot(q)), hi = std::max(hi, d.axis.dot(q));
    const double c = d.axis.x() * q.y() - d.axis.y() * q.x();
    lo2 = std::min(lo2, c), hi2 = std::max(hi2, c);
  }
  d.extentAlong = hi - lo;
  d.extentAcross = hi2 - lo2;

  // Footprint cells: those holding a cluster point or whose centre is inside the outline.
  std::vector<std::uint32_t> foot;
  foot.reserve(pts.size());
  for (std::uint32_t i : pts) foot.push_back(R.cellOf[i]);
  forEachCellInside(R, d.polygon, [&](std::uint32_t k) { foot.push_back(k); });
  std::sort(foot.begin(), foot.end());
  foot.erase(std::unique(foot.begin(), foot.end()), foot.end());

  // The buffer (Fig. 12): road cells within `buffer` of the footprint (chamfer distance), outside it;
  // their points that are not distress points fit the bisquare plane (Fig. 13).
  std::int64_t i0 = R.W, i1 = -1, j0 = R.H, j1 = -1;
  for (std::uint32_t k : foot) {
    const std::int64_t i = k % R.W, j = k / R.W;
    i0 = std::min(i0, i), i1 = std::max(i1, i), j0 = std::min(j0, j), j1 = std::max(j1, j);
  }
  const auto B = static_cast<std::int64_t>(std::ceil(p.buffer / R.cell));
  i0 = std::max<std::int64_t>(0, i0 - B), i1 = std::min(R.W - 1, i1 + B);
  j0 = std::max<std::int64_t>(0, j0 - B), j1 = std::min(R.H - 1, j1 + B);
  const std::int64_t w = i1 - i0 + 1, h = j1 - j0 + 1;
  std::vector<float> dist(static_cast<std::size_t>(w * h), INFINITY);
  const auto local = [&](std::uint32_t k) {
    return static_cast<std::size_t>((k / R.W - j0) * w + (k % R.W - i0));
  };
  for (std::uint32_t k : foot) dist[local(k)] = 0;
  const auto relax = [&](std::int64_t i, std::int64_t j, std::int64_t di, std::int64_t dj, float c) {
    const std::int64_t a = i + di, b = j + dj;
    if (a < 0 || b < 0 || a >= w || b >= h) return;
    float& here = dist[static_cast<std::size_t>(j * w + i)];
    here = std::min(here, dist[static_cast<std::size_t>(b * w + a)] + c);
  };
  for (std::int64_t j = 0; j < h; ++j) // chamfer 3-4 (distances in cells, within 8 %)
    for (std::int64_t i = 0; i < w; ++i) {
      relax(i, j, -1, 0, 1.0f), relax(i, j, 0, -1, 1.0f), relax(i, j, -1, -1, 4.0f / 3),
          relax(i, j, 1, -1, 4.0f / 3);
    }
  for (std::int64_t j = h; j-- > 0;)
    for (std::int64_t i = w; i-- > 0;) {
      relax(i, j, 1, 0, 1.0f), relax(i, j, 0, 1, 1.0f), relax(i, j, 1, 1, 4.0f / 3),
          relax(i, j, -1, 1, 4.0f / 3);
    }
  std::vector<std::uint32_t> buffer;
  const float limit = static_cast<float>(p.buffer / R.cell);
  for (std::int64_t j = 0; j < h; ++j)
    for (std::int64_t i = 0; i < w; ++i) {
      const float dd = dist[static_cast<std::size_t>(j * w + i)];
      if (dd == 0 || dd > limit) continue;
      const auto k = static_cast<std::size_t>((j + j0) * R.W + (i + i0));
      for (std::uint32_t t = R.cellStart[k]; t != R.cellStart[k + 1]; ++t)
        if (!isCandidate[R.order[t]]) buffer.push_back(R.order[t]);
    }
  const std::size_t stride =
      std::max<std::size_t>(1, buffer.size() / static_cast<std::size_t>(p.maxBufferPoints));
  std::vector<double> bx, by, bz;
  for (std::size_t t = 0; t < buffer.size(); t += stride) {
    bx.push_back(cloud.x[buffer[t]]);
    by.push_back(cloud.y[buffer[t]]);
    bz.push_back(cloud.z[buffer[t]]);
  }
  const RobustPlane plane = fitBisquarePlane(bx, by, bz);
  if (!plane.valid) return m;

  // Depth below the plane: per footprint cell the mean of its points, the max over 3 × 3 cell means
  // (noise of σ averaged over ≈ 36 points, so that the deepest value is the surface's, not a spike's).
  std::vector<double> sum(foot.size(), 0.0);
  std::vector<std::uint32_t> count(foot.size(), 0);
  for (std::size_t f = 0; f < foot.size(); ++f)
    for (std::uint32_t t = R.cellStart[foot[f]]; t != R.cellStart[foot[f] + 1]; ++t) {
      const std::uint32_t i = R.order[t];
      sum[f] += plane.height(cloud.x[i], cloud.y[i]) - cloud.z[i];
      ++count[f];
    }
  double volume = 0, deepest = -INFINITY, deepestCell = -INFINITY;
  for (std::size_t f = 0; f < foot.size(); ++f) {
    if (count[f] == 0) continue;
    const double cellMean = sum[f] / count[f];
    volume += std::max(0.0, cellMean) * R.cell * R.cell;
    deepestCell = std::max(deepestCell, cellMean);
    const std::int64_t i = foot[f] % R.W, j = foot[f] / R.W;
    double s = 0;
    std::uint32_t c = 0;
    for (std::int64_t dj = -1; dj <= 1; ++dj)
      for (std::int64_t di = -1; di <= 1; ++di) {
        const std::int64_t a = i + di, b = j + dj;
        if (a < 0 || b < 0 || a >= R.W || b >= R.H) continue;
        const auto k = static_cast<std::uint32_t>(b * R.W + a);
        const auto it = std::lower_bound(foot.begin(), foot.end(), k);
        if (it == foot.end() || *it != k) continue;
        const auto g = static_cast<std::size_t>(it - foot.begin());
        s += sum[g], c += count[g];
      }
    if (c > 0) deepest = std::max(deepest, s / c);
  }
  d.maxDepth = std::isfinite(deepest) ? std::max(0.0, deepest) : 0.0;
  d.maxCellDepth = std::isfinite(deepestCell) ? deepestCell : 0.0;
  d.volume = volume;
  const double footArea = static_cast<double>(foot.size()) * R.cell * R.cell;
  d.meanDepth = footArea > 0 ? volume / footArea : 0;

  // Classes from shape (paper §3.3–4: ruts long and slim, potholes circle-like, cracks narrow).
  const UavClassParams& c = p.classes;
  const double crackWidth = d.perimeter > 0 ? 2 * d.area / d.perimeter : 0;
  if (d.area < c.minArea || d.maxDepth < c.minDepth) {
    d.cls = DistressClass::Intact;
  } else if (crackWidth <= c.crackMaxWidth && d.elongation >= c.crackMinElongation) {
    d.cls = DistressClass::Crack;
    d.length = d.perimeter / 2;
    d.width = crackWidth;
  } else if (d.extentAlong >= c.rutMinLength && d.extentAlong >= c.rutMinElongation * d.caliperWidth) {
    d.cls = DistressClass::Rut;
    d.length =
        level ? std::max(d.extentAlong, rutLength(R, foot, d.axis, c.rutEndDepth, baseline)) : d.extentAlong;
    d.width = d.area / d.length;
  } else {
    d.cls = DistressClass::Pothole;
    // A pothole's walls are steep: the contour at the threshold runs outside them by up to half a
    // cell (a cell's mean mixes the wall's top and foot); at a fraction of the depth it runs on them.
    if (level) setOutline(outlineAt(std::max(*level, c.potholeOutlineLevel * d.maxDepth)));
    d.length = d.diameter;
    d.width = d.caliperWidth;
  }
  m.astm = d.cls == DistressClass::Pothole ? potholeSeverityAstm(d.maxDepth, d.diameter) : reportSeverity(d);
  return m;
}

} // namespace pave::detail
