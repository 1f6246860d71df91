// One cluster of candidates measured against the intact surface at its rim, outlined and classed
// (see measure.hpp): the one measurement every detection path uses.
#include "pave/measure.hpp"

#include "core/outline.hpp"
#include "distress_detail.hpp"
#include "pave/geometry.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>

namespace pave {

namespace detail {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

float quantile(std::vector<float>& v, double q) {
  const auto k = static_cast<std::size_t>(std::lround(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

} // namespace

// The candidate field the outline is the contour of: the filtered depth, or the mean where that is
// deeper than the strong depth (a narrow crack's cells, which the median removes); 0 where empty.
double candidateField(const DistressScene& s, std::int64_t i, std::int64_t j) {
  const DepthRaster& R = *s.raster;
  if (i < 0 || j < 0 || i >= R.cols || j >= R.rows) return 0.0;
  const std::size_t k = R.index(i, j);
  const float f = R.filtered[k], m = R.mean[k];
  if (std::isnan(f)) return 0.0;
  return m > s.strongDepth ? std::max<double>(f, m) : f;
}

// Sample points a `sub`-th of a cell apart, near the footprint's cells (sorted), where the candidate
// field (bilinear between cell centres) is at least `level`: their boundary is the contour at that
// level, not the outer edges of whole cells. A cell whose every neighbour within 3 cells has its
// centre at `level` gives none: its samples, and all those of the two rings of cells around it, would
// pass, so they only fill the inside of what alphaShape closes, and its outer rings stay the same.
std::vector<Eigen::Vector2d> contourSamples(const DistressScene& s, std::span<const std::uint32_t> own,
                                            double level, int sub) {
  const DepthRaster& R = *s.raster;
  const std::vector<std::uint32_t> cells = dilated(R, own, 1);
  std::vector<Eigen::Vector2d> out;
  if (cells.empty()) return out;
  // The field on the cells' box and 3 cells around it.
  constexpr std::int64_t kPad = 3;
  std::int64_t i0 = R.cols, i1 = -1;
  for (const std::uint32_t k : cells)
    i0 = std::min<std::int64_t>(i0, k % R.cols), i1 = std::max<std::int64_t>(i1, k % R.cols);
  i0 -= kPad, i1 += kPad;
  const std::int64_t j0 = cells.front() / R.cols - kPad, j1 = cells.back() / R.cols + kPad;
  const std::int64_t w = i1 - i0 + 1, h = j1 - j0 + 1;
  std::vector<double> field(static_cast<std::size_t>(w * h));
  for (std::int64_t y = 0; y < h; ++y)
    for (std::int64_t x = 0; x < w; ++x)
      field[static_cast<std::size_t>(y * w + x)] = candidateField(s, i0 + x, j0 + y);
  const auto box = [&](std::int64_t i, std::int64_t j) {
    return static_cast<std::size_t>((j - j0) * w + (i - i0));
  };
  std::vector<std::uint8_t> inner(field.size(), 0); // of `cells`, at `level`: then eroded by kPad
  for (const std::uint32_t k : cells) {
    const std::size_t q = box(k % R.cols, k / R.cols);
    inner[q] = field[q] >= level;
  }
  // Eroded by kPad cells along the rows, then along the columns: all 1 over [t − kPad, t + kPad].
  std::vector<int> run;
  const auto erode = [&](std::uint8_t* line, std::int64_t n, std::int64_t stride) {
    run.assign(static_cast<std::size_t>(n) + 1, 0); // run[t + 1]: ones in line[0 … t]
    for (std::int64_t t = 0; t < n; ++t) run[t + 1] = run[t] + line[t * stride];
    for (std::int64_t t = 0; t < n; ++t)
      line[t * stride] = t >= kPad && t + kPad < n && run[t + kPad + 1] - run[t - kPad] == 2 * kPad + 1;
  };
  for (std::int64_t y = 0; y < h; ++y) erode(inner.data() + y * w, w, 1);
  for (std::int64_t x = 0; x < w; ++x) erode(inner.data() + x, h, w);
  // Samples enclosed by skipped cells (around an island of shallower cells inside the footprint)
  // would be rings of their own inside the hole the skipped cells leave: then none is skipped.
  const std::vector<std::uint8_t> outside = floodFromEdge(w, h, [&](std::size_t q) { return inner[q] != 0; });
  for (std::size_t q = 0; q < inner.size(); ++q)
    if (!outside[q] && !inner[q]) {
      std::fill(inner.begin(), inner.end(), 0);
      break;
    }
  const auto at = [&](std::int64_t i, std::int64_t j) { return field[box(i, j)]; };
  for (const std::uint32_t k : cells) {
    const auto a = static_cast<std::int64_t>(k % R.cols), b = static_cast<std::int64_t>(k / R.cols);
    if (inner[box(a, b)]) continue;
    for (int sj = 0; sj < sub; ++sj)
      for (int si = 0; si < sub; ++si) {
        // In cell units from the centre of cell (0, 0).
        const double fa = static_cast<double>(a) - 0.5 + (si + 0.5) / sub;
        const double fb = static_cast<double>(b) - 0.5 + (sj + 0.5) / sub;
        const auto ia = static_cast<std::int64_t>(std::floor(fa)),
                   ib = static_cast<std::int64_t>(std::floor(fb));
        const double u = fa - static_cast<double>(ia), v = fb - static_cast<double>(ib);
        const double z = (1 - u) * (1 - v) * at(ia, ib) + u * (1 - v) * at(ia + 1, ib) +
                         (1 - u) * v * at(ia, ib + 1) + u * v * at(ia + 1, ib + 1);
        if (z >= level)
          out.push_back(R.across * (R.a0 + (fa + 0.5) * R.cell) + R.along * (R.b0 + (fb + 0.5) * R.cell));
      }
  }
  return out;
}

Outline outlineAt(const DistressScene& s, std::span<const std::uint32_t> own, double level,
                  double tolerance) {
  constexpr int kSub = 4;
  const double cell = s.raster->cell, step = cell / kSub;
  Outline o;
  const std::vector<std::vector<Eigen::Vector2d>> rings =
      alphaShape(contourSamples(s, own, level, kSub), {.alpha = step, .cell = step / 2});
  std::vector<Eigen::Vector2d> all;
  for (const auto& ring : rings) {
    std::vector<Eigen::Vector2d> q = simplifyRing(smoothRing(ring, cell), tolerance);
    if (q.size() < 3) continue;
    o.perimeter += polygonPerimeter(q);
    o.area += polygonArea(q);
    all.insert(all.end(), q.begin(), q.end());
    if (o.polygon.empty()) o.polygon = std::move(q); // the largest first
  }
  if (all.empty()) return o;
  o.diameter = feretDiameter(all);
  o.caliper = minimumWidth(all);
  return o;
}

// The rim: the bisquare plane of the intact points' heights above the reference (−depth) in the
// buffer around the footprint (chamfer distance, within `buffer`).
RobustPlane rimPlane(const DistressScene& s, std::span<const std::uint32_t> foot, const MeasureParams& p) {
  const DepthRaster& R = *s.raster;
  std::int64_t i0 = R.cols, i1 = -1, j0 = R.rows, j1 = -1;
  for (std::uint32_t k : foot) {
    const std::int64_t i = k % R.cols, j = k / R.cols;
    i0 = std::min(i0, i), i1 = std::max(i1, i), j0 = std::min(j0, j), j1 = std::max(j1, j);
  }
  const auto B = static_cast<std::int64_t>(std::ceil(p.buffer / R.cell));
  i0 = std::max<std::int64_t>(0, i0 - B), i1 = std::min(R.cols - 1, i1 + B);
  j0 = std::max<std::int64_t>(0, j0 - B), j1 = std::min(R.rows - 1, j1 + B);
  const std::int64_t w = i1 - i0 + 1, h = j1 - j0 + 1;
  std::vector<float> dist(static_cast<std::size_t>(w * h), INFINITY);
  for (std::uint32_t k : foot) dist[static_cast<std::size_t>((k / R.cols - j0) * w + (k % R.cols - i0))] = 0;
  detail::chamferDistances(w, h, dist);
  std::vector<std::uint32_t> buffer;
  const auto limit = static_cast<float>(p.buffer / R.cell);
  for (std::int64_t j = 0; j < h; ++j)
    for (std::int64_t i = 0; i < w; ++i) {
      const float dd = dist[static_cast<std::size_t>(j * w + i)];
      if (dd == 0 || dd > limit) continue;
      const std::size_t k = R.index(i + i0, j + j0);
      for (std::uint32_t t = R.cellStart[k]; t != R.cellStart[k + 1]; ++t)
        if (!s.candidate[R.order[t]]) buffer.push_back(R.order[t]);
    }
  const std::size_t stride =
      std::max<std::size_t>(1, buffer.size() / static_cast<std::size_t>(p.maxBufferPoints));
  std::vector<double> bx, by, bz;
  for (std::size_t t = 0; t < buffer.size(); t += stride) {
    bx.push_back(s.points.x[buffer[t]]);
    by.push_back(s.points.y[buffer[t]]);
    bz.push_back(-static_cast<double>(s.depth[buffer[t]]));
  }
  RobustPlane plane = fitBisquarePlane(bx, by, bz);
  // A rim seen from one side only (a distress filling the cloud to its border) tilts the plane
  // freely: there the level of the rim alone, its median.
  if (!plane.valid || buffer.size() < 30) {
    RobustPlane flat;
    if (!bz.empty()) {
      std::vector<double> v = bz;
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
      flat.coefficients[0] = v[v.size() / 2];
      flat.valid = true;
    }
    flat.points = bz.size();
    return flat;
  }
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (std::size_t t = 0; t < bx.size(); ++t) {
    const Eigen::Vector2d q(bx[t] - plane.centre.x(), by[t] - plane.centre.y());
    cov += q * q.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov / static_cast<double>(bx.size()));
  // Less than 5 cm of spread across: a line of rim, not a ring; keep its level.
  if (!(eig.eigenvalues()[0] > 0.05 * 0.05)) {
    plane.coefficients[1] = plane.coefficients[2] = 0;
    plane.coefficients[0] = plane.height(plane.centre.x(), plane.centre.y());
  }
  return plane;
}

// A rut's length along its axis where the depth of its middle (the central half of its width, mean
// of the cells' mean depths over 3 bins of a cell) stays at least `endDepth`, searched up to `reach`
// beyond the footprint's ends: a rut tapers out, and the candidate threshold cuts its ends short.
double rutLength(const DepthRaster& R, std::span<const std::uint32_t> foot, const Eigen::Vector2d& axis,
                 double endDepth, double reach, const RobustPlane& rim) {
  const Eigen::Vector2d across(-axis.y(), axis.x());
  double smin = kInf, smax = -kInf;
  std::int64_t i0 = R.cols, i1 = -1, j0 = R.rows, j1 = -1;
  for (std::uint32_t k : foot) {
    const std::int64_t i = k % R.cols, j = k / R.cols;
    const double t = axis.dot(R.centre(i, j));
    smin = std::min(smin, t), smax = std::max(smax, t);
    i0 = std::min(i0, i), i1 = std::max(i1, i), j0 = std::min(j0, j), j1 = std::max(j1, j);
  }
  const auto E = static_cast<std::int64_t>(std::ceil(reach / R.cell));
  const double s0 = smin - reach;
  const auto bins = static_cast<std::size_t>((smax - smin + 2 * reach) / R.cell) + 1;
  const auto binOf = [&](double t) {
    return static_cast<std::size_t>(std::clamp((t - s0) / R.cell, 0.0, static_cast<double>(bins - 1)));
  };
  std::vector<double> lo(bins, kInf), hi(bins, -kInf);
  for (std::uint32_t k : foot) {
    const Eigen::Vector2d q = R.centre(k % R.cols, k / R.cols);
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
  for (std::int64_t j = std::max<std::int64_t>(0, j0 - E); j <= std::min(R.rows - 1, j1 + E); ++j)
    for (std::int64_t i = std::max<std::int64_t>(0, i0 - E); i <= std::min(R.cols - 1, i1 + E); ++i) {
      const float v = R.mean[R.index(i, j)];
      if (std::isnan(v)) continue;
      const Eigen::Vector2d q = R.centre(i, j);
      const double t = axis.dot(q);
      if (t < s0 || t > smax + reach) continue;
      const std::size_t b = binOf(t);
      const double mid = (lo[b] + hi[b]) / 2, quarter = (hi[b] - lo[b]) / 4;
      if (std::abs(across.dot(q) - mid) > quarter) continue;
      sum[b] += v + rim.height(q.x(), q.y()), count[b] += 1;
    }
  const auto depthAt = [&](std::size_t b) { // mean over bins b − 1 … b + 1
    double s = 0, c = 0;
    for (std::size_t k = b >= 1 ? b - 1 : 0; k <= std::min(bins - 1, b + 1); ++k) s += sum[k], c += count[k];
    return c > 0 ? s / c : 0.0;
  };
  std::size_t a = first, e = last;
  while (a > 0 && depthAt(a - 1) >= endDepth) --a;
  while (e + 1 < bins && depthAt(e + 1) >= endDepth) ++e;
  return (smax - smin) + static_cast<double>((first - a) + (e - last)) * R.cell;
}

// The section's extent along `axis` where it lies across [lo, hi] (`across`·xy), and its extent
// across through the point `through`: of the raster's cells inside the cloud.
std::pair<double, double> cloudExtents(const DepthRaster& R, const Eigen::Vector2d& axis, double lo,
                                       double hi, const Eigen::Vector2d& through) {
  const Eigen::Vector2d across(-axis.y(), axis.x());
  double tLo = kInf, tHi = -kInf, uLo = kInf, uHi = -kInf;
  const double t0 = axis.dot(through);
  for (std::int64_t j = 0; j < R.rows; ++j)
    for (std::int64_t i = 0; i < R.cols; ++i) {
      if (R.exterior[R.index(i, j)]) continue;
      const Eigen::Vector2d c = R.centre(i, j);
      const double a = across.dot(c), t = axis.dot(c);
      if (a >= lo && a <= hi) tLo = std::min(tLo, t), tHi = std::max(tHi, t);
      if (std::abs(t - t0) <= R.cell) uLo = std::min(uLo, a), uHi = std::max(uHi, a);
    }
  return {tHi >= tLo ? tHi - tLo + R.cell : 0.0, uHi >= uLo ? uHi - uLo + R.cell : 0.0};
}

// A pothole's wall where it is shallower than the candidate depth (the raster's cells and its median
// filter smear a wall over a cell or two, and the noise hides its top): the signed depth below the
// rim of the cells within `margin` cells of the footprint (Chebyshev), outside it, seen; summed over
// cell areas, at least 0. Signed, so that the intact road in the ring adds nothing on average.
constexpr int kPotholeMargin = 2; // cells

double marginVolume(const DepthRaster& R, std::span<const std::uint32_t> foot, const RobustPlane& rim,
                    int margin) {
  double volume = 0;
  for (const std::uint32_t q : detail::dilated(R, foot, margin)) {
    if (std::isnan(R.mean[q]) || std::binary_search(foot.begin(), foot.end(), q)) continue;
    const Eigen::Vector2d c = R.centre(q % R.cols, q / R.cols);
    volume += R.mean[q] + rim.height(c.x(), c.y());
  }
  return std::max(0.0, volume * R.cell * R.cell);
}

namespace {

// Continuity (the rut rules' §2.3): the longest run of bins (of `bin` m along the axis) narrower
// than the rut width `minWidth`, between wide-enough bins, and the rut on either side of it (bins wide
// enough before and after); no bin wide enough: a gap the whole `extentAlong`.
void continuity(std::span<const double> binArea, double bin, double minWidth, double extentAlong,
                DepthMeasures& m) {
  const std::size_t bins = binArea.size();
  std::size_t first = bins, last = 0;
  for (std::size_t b = 0; b < bins; ++b)
    if (binArea[b] / bin >= minWidth) first = std::min(first, b), last = b;
  if (first == bins) {
    m.maxGap = extentAlong;
    return;
  }
  std::size_t run = 0, longest = 0, wide = 0, wideBefore = 0;
  for (std::size_t b = first; b <= last; ++b) {
    const bool narrow = binArea[b] / bin < minWidth;
    run = narrow ? run + 1 : 0;
    if (run > longest) longest = run, wideBefore = wide;
    wide += !narrow;
  }
  m.maxGap = static_cast<double>(longest) * bin;
  m.gapFlank = longest ? static_cast<double>(std::min(wideBefore, wide - wideBefore)) * bin : 0.0;
}

} // namespace

// The depth measures of a footprint below the reference surface raised by the rim plane `rim`
// (its heights above the reference), and the shape the rut rules look at.
DepthMeasures depthMeasures(const DepthRaster& R, const Footprint& f, const Distress& d, double sLo,
                            double sHi, const RobustPlane& rim, const MeasureParams& P) {
  DepthMeasures m;
  const std::vector<std::uint32_t>& foot = f.cells;
  const Eigen::Vector2d across(-d.axis.y(), d.axis.x());
  double tLo = kInf;
  for (const std::uint32_t k : foot) tLo = std::min(tLo, d.axis.dot(R.centre(k % R.cols, k / R.cols)));
  const double cellArea = R.cell * R.cell;
  const double bin = P.rut.continuityBin;
  const auto bins = static_cast<std::size_t>(std::floor(d.extentAlong / bin)) + 2;
  std::vector<double> binArea(bins, 0.0), binDeepest(bins, -kInf);
  double volume = 0, maxDepth = -kInf, maxCellDepth = -kInf;
  std::size_t measured = 0;
  const double centreAcross = across.dot(d.centroid.head<2>());
  const double third = (sHi - sLo) / 3;
  double middleDepth = 0, outerDepth = 0;
  std::size_t middleCells = 0, outerCells = 0;
  for (const std::uint32_t k : foot) {
    const std::int64_t i = k % R.cols, j = k / R.cols;
    const Eigen::Vector2d c = R.centre(i, j);
    const double offset = rim.height(c.x(), c.y());
    const double depth = R.mean[k] + offset; // NaN for an empty cell: filled below
    const auto b = static_cast<std::size_t>(std::clamp((d.axis.dot(c) - tLo) / bin, 0.0, double(bins - 1)));
    binArea[b] += cellArea;
    if (std::isnan(depth)) continue;
    ++measured;
    volume += cellArea * depth;
    const double filtered = R.filtered[k] + offset;
    maxDepth = std::max(maxDepth, filtered);
    maxCellDepth = std::max(maxCellDepth, depth);
    binDeepest[b] = std::max(binDeepest[b], filtered);
    // The shape across, against the reference alone (an offset would flatten the ratio).
    const double a = across.dot(c) - centreAcross, shape = std::max(0.0, static_cast<double>(R.mean[k]));
    if (a >= sLo + third && a <= sHi - third)
      middleDepth += shape, ++middleCells;
    else
      outerDepth += shape, ++outerCells;
  }
  m.bowl = middleCells && outerDepth > 0
               ? (middleDepth / double(middleCells)) / (outerDepth / double(outerCells))
               : std::numeric_limits<double>::infinity();
  // Empty cells (bridged, holes) take the depth of their measured neighbours, inwards.
  if (measured < foot.size()) volume += cellArea * fillEmpty(R, f, rim);
  const double area = static_cast<double>(foot.size()) * cellArea;
  m.volume = measured ? std::max(0.0, volume) : 0.0;
  m.maxDepth = std::isfinite(maxDepth) ? std::max(0.0, maxDepth) : 0.0;
  m.maxCellDepth = std::isfinite(maxCellDepth) ? std::max(0.0, maxCellDepth) : 0.0;
  m.meanDepth = area > 0 ? m.volume / area : 0.0;
  double total = 0;
  std::size_t n = 0;
  for (const double v : binDeepest)
    if (std::isfinite(v)) total += v, ++n;
  m.rutDepth = n ? std::max(0.0, total / static_cast<double>(n)) : 0.0;
  continuity(binArea, bin, P.rut.minWidth, d.extentAlong, m);
  return m;
}

void setDepths(Distress& d, const DepthMeasures& m) {
  d.maxDepth = m.maxDepth, d.maxCellDepth = m.maxCellDepth, d.meanDepth = m.meanDepth;
  d.volume = m.volume, d.rutDepth = m.rutDepth, d.bowl = m.bowl, d.maxGap = m.maxGap;
  d.gapFlank = m.gapFlank;
}

namespace {

// The reference surface itself as a rim plane (no offset): the depths every rule first looks at.
RobustPlane referencePlane() {
  RobustPlane p;
  p.valid = true;
  return p;
}

// The members' spread across the axis, from the centroid: their 2nd and 98th percentile (m).
struct Spread {
  double lo = 0, hi = 0;
};

// Centroid and principal axis (the major eigenvector of the xy covariance, pointing +y), the axis
// the measures run along (the lane's where given), and the extents along and across it.
Spread placeAxis(Distress& d, const PointsView& p, std::span<const std::uint32_t> members,
                 const MeasureParams& P) {
  const std::size_t count = members.size();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const std::uint32_t i : members) sum += Eigen::Vector3d(p.x[i], p.y[i], p.z[i]);
  d.centroid = sum / static_cast<double>(count);
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const std::uint32_t i : members) {
    const Eigen::Vector2d q(p.x[i] - d.centroid.x(), p.y[i] - d.centroid.y());
    cov += q * q.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  Eigen::Vector2d major = eig.eigenvectors().col(1);
  if (major.y() < 0 || (major.y() == 0 && major.x() < 0)) major = -major;
  d.principalAxis = major.normalized();
  d.axis = P.laneAxis ? P.laneAxis->normalized() : d.principalAxis;
  const Eigen::Vector2d across(-d.axis.y(), d.axis.x());

  std::vector<float> sAcross(count); // m, across, from the centroid
  double tLo = kInf, tHi = -kInf;
  for (std::size_t j = 0; j < count; ++j) {
    const Eigen::Vector2d q(p.x[members[j]], p.y[members[j]]);
    const double t = d.axis.dot(q);
    tLo = std::min(tLo, t), tHi = std::max(tHi, t);
    sAcross[j] = static_cast<float>(across.dot(q - d.centroid.head<2>()));
  }
  d.extentAlong = tHi - tLo;
  const Spread s{.lo = count > 1 ? quantile(sAcross, 0.02) : 0.0,
                 .hi = count > 1 ? quantile(sAcross, 0.98) : 0.0};
  d.extentAcross = s.hi - s.lo;
  return s;
}

// One cluster as it is measured: what it reads, its own cells and its footprint.
struct Measuring {
  const DistressScene& s;
  const MeasureParams& P;
  Spread across;
  std::vector<std::uint32_t> own; // the members' cells, sorted
  // The members' cells, and empty cells between two of them along a row or a column (where the
  // spacing is near the cell, whole rows of cells fall between the points).
  Footprint f;
  double tolerance = 0; // m, the outlines' simplification
};

// The footprint's measures against the reference surface: holes, area, depths, walls, its share in
// one piece, how deep it is at its rim, its contact with the cloud's border.
void measureFootprint(Distress& d, const Measuring& m) {
  const DepthRaster& R = *m.s.raster;
  // Holes: inside the footprint's outer rings and not in it (before the outline fills them).
  for (const CellRing& ring : traceCellBoundary(m.f.occupied, m.f.w, m.f.h))
    if (ring.area < 0) d.holes -= ring.area * R.cell * R.cell;
  d.area = static_cast<double>(m.f.cells.size()) * R.cell * R.cell;
  setDepths(d, depthMeasures(R, m.f, d, m.across.lo, m.across.hi, referencePlane(), m.P));
  d.wallSlope = wallSlope(R, m.f);
  d.connected = connectedShare(m.f);
  d.deepAtRim = deepAtRim(R, m.f, 0.5 * d.maxDepth);
  const auto [truncated, edge] = borderContact(R, m.f.cells, std::max(2.0, m.P.crack.edgeBand / R.cell));
  d.truncated = truncated;
  d.edgeFraction = edge;
}

// The outline's polygon and measures; the elongation `otherwise` where it has no width.
void takeOutline(Distress& d, const Outline& o, double otherwise) {
  d.polygon = o.polygon;
  d.perimeter = o.perimeter;
  d.diameter = o.diameter;
  d.caliperWidth = o.caliper;
  d.elongation = o.caliper > 0 ? o.diameter / o.caliper : otherwise;
}

// The outline at the candidate depth; too small for a contour, the hull of its cells' centres.
void outlineAtCandidateDepth(Distress& d, const Measuring& m) {
  const DepthRaster& R = *m.s.raster;
  Outline o = outlineAt(m.s, m.own, m.s.candidateDepth, m.tolerance);
  if (o.polygon.empty()) {
    std::vector<Eigen::Vector2d> centres;
    for (const std::uint32_t k : m.own) centres.push_back(R.centre(k % R.cols, k / R.cols));
    o.polygon = convexHull(centres);
    o.perimeter = polygonPerimeter(o.polygon);
    o.diameter = feretDiameter(o.polygon);
    o.caliper = minimumWidth(o.polygon);
  }
  d.outlineLevel = m.s.candidateDepth;
  takeOutline(d, o, std::numeric_limits<double>::infinity());
}

// A pothole's and a crack's depth and volume against the intact road at their own rim (UAV paper
// Figs. 12–13), where the reference surface may sit a little off; a rut's against the reference,
// which its heave and the other wheel path's rut would pull a rim plane off. No longer deeper than
// the noise allows against its rim, it is none. Returns the plane the depths are measured against.
RobustPlane measureAgainstRim(Distress& d, Measuring& m) {
  const DepthRaster& R = *m.s.raster;
  if (d.cls == DistressClass::Pothole) {
    addDarkFloor(R, m.f);
    d.area = static_cast<double>(m.f.cells.size()) * R.cell * R.cell;
  }
  if (d.cls != DistressClass::Pothole && d.cls != DistressClass::Crack) return referencePlane();
  const RobustPlane rim = rimPlane(m.s, m.f.cells, m.P);
  d.rimPoints = rim.points;
  d.rimSigma = rim.scale;
  d.rimOffset = rim.height(d.centroid.x(), d.centroid.y());
  const double bowl = d.bowl;
  setDepths(d, depthMeasures(R, m.f, d, m.across.lo, m.across.hi, rim, m.P));
  d.bowl = bowl;
  if (!(d.maxDepth >= m.s.candidateDepth || d.maxCellDepth >= m.s.strongDepth)) d.cls = DistressClass::Intact;
  return rim;
}

// A pothole's walls are steep: the contour at the threshold runs outside them by up to half a cell
// (a cell's mean mixes the wall's top and foot); at a fraction of the depth it runs on them. (The
// field is the depth below the reference; the rim lies rimOffset above it.)
void potholeShape(Distress& d, const Measuring& m, const RobustPlane& rim) {
  const double level = std::max(m.s.candidateDepth, m.P.pothole.outlineLevel * d.maxDepth - d.rimOffset);
  const Outline w = outlineAt(m.s, m.own, level, m.tolerance);
  d.outlineLevel = level;
  if (!w.polygon.empty()) takeOutline(d, w, d.elongation);
  d.length = d.diameter;
  d.width = d.caliperWidth;
  d.volume += marginVolume(*m.s.raster, m.f.cells, rim, kPotholeMargin);
}

// A crack's cells are those deeper than the strong depth (which the median would flatten): its
// outline is at that depth.
void crackShape(Distress& d, const Measuring& m) {
  if (d.maxCellDepth > m.s.strongDepth + d.rimOffset) {
    d.outlineLevel = std::max(m.s.candidateDepth, m.s.strongDepth);
    const Outline w = outlineAt(m.s, m.own, d.outlineLevel, m.tolerance);
    if (!w.polygon.empty()) d.polygon = w.polygon, d.perimeter = w.perimeter, d.area = w.area;
  }
  d.length = d.perimeter / 2;
  d.width = d.perimeter > 0 ? 2 * d.area / d.perimeter : 0.0;
  d.maxDepth = d.maxCellDepth; // narrower than the median filter, which would flatten it
}

} // namespace

} // namespace detail

double intactSlopeNoise(const DepthRaster& R, double band) {
  std::vector<float> g;
  const std::size_t step = std::max<std::size_t>(1, R.cells() / 200000);
  for (std::size_t k = 0; k < R.cells(); k += step) {
    const std::int64_t i = static_cast<std::int64_t>(k) % R.cols, j = static_cast<std::int64_t>(k) / R.cols;
    if (i < 1 || j < 1 || i + 1 >= R.cols || j + 1 >= R.rows) continue;
    const float c = R.filtered[k];
    if (std::isnan(c) || std::abs(c) > band) continue;
    const float l = R.filtered[R.index(i - 1, j)], r = R.filtered[R.index(i + 1, j)];
    const float d = R.filtered[R.index(i, j - 1)], u = R.filtered[R.index(i, j + 1)];
    if (std::isnan(l) || std::isnan(r) || std::isnan(d) || std::isnan(u)) continue;
    g.push_back(static_cast<float>(std::hypot(r - l, u - d) / (2 * R.cell)));
  }
  if (g.empty()) return 0.0;
  return static_cast<double>(detail::quantile(g, 0.9));
}

Distress measureDistress(const DistressScene& s, std::span<const std::uint32_t> members,
                         const MeasureParams& P) {
  using namespace detail;
  const DepthRaster& R = *s.raster;
  Distress d;
  d.points = members.size();
  if (members.empty()) return d;

  Measuring m{.s = s,
              .P = P,
              .across = placeAxis(d, s.points, members, P),
              .own = cellsOf(R, members),
              .f = {},
              .tolerance = P.outlineTolerance > 0 ? P.outlineTolerance : R.cell / 2};
  m.f = footprintOf(R, m.own);
  measureFootprint(d, m);
  outlineAtCandidateDepth(d, m);
  classify(d, s, P, referencePlane(), m.f.cells, m.across.lo, m.across.hi);
  const RobustPlane rim = measureAgainstRim(d, m);
  if (d.cls == DistressClass::Pothole) {
    potholeShape(d, m, rim);
  } else if (d.cls == DistressClass::Rut) {
    const double endDepth = std::max(P.rut.endDepth, 0.25 * s.candidateDepth);
    d.length =
        std::max(d.extentAlong, rutLength(R, m.f.cells, d.axis, endDepth, P.rut.endReach, referencePlane()));
    d.width = d.length > 0 ? d.area / d.length : 0.0;
  } else if (d.cls == DistressClass::Crack) {
    crackShape(d, m);
  } else {
    d.length = d.extentAlong;
    d.width = d.extentAcross;
  }
  return d;
}

std::vector<std::uint32_t> potholePoints(const DistressScene& s, std::span<const std::uint32_t> members,
                                         const Distress& d) {
  using namespace detail;
  const DepthRaster& R = *s.raster;
  const std::vector<std::uint32_t> own = cellsOf(R, members);
  const auto field = [&](std::uint32_t k) { return candidateField(s, k % R.cols, k / R.cols); };
  // Chebyshev steps from the hole through the walls' cells, at most `reach`.
  const double run = (d.outlineLevel - s.candidateDepth) / std::max(d.wallSlope, 0.05);
  const auto reach = static_cast<int>(std::ceil(std::max(0.0, run) / R.cell)) + 1;
  std::vector<int> steps(own.size(), -1);
  std::vector<std::size_t> frontier;
  for (std::size_t q = 0; q < own.size(); ++q)
    if (field(own[q]) >= d.outlineLevel) steps[q] = 0, frontier.push_back(q);
  if (frontier.empty()) return {members.begin(), members.end()};
  const auto find = [&](std::int64_t i, std::int64_t j) -> std::ptrdiff_t {
    if (i < 0 || j < 0 || i >= R.cols || j >= R.rows) return -1;
    const auto k = static_cast<std::uint32_t>(R.index(i, j));
    const auto it = std::lower_bound(own.begin(), own.end(), k);
    return it != own.end() && *it == k ? it - own.begin() : -1;
  };
  for (int step = 1; step <= reach && !frontier.empty(); ++step) {
    std::vector<std::size_t> next;
    for (const std::size_t q : frontier) {
      const std::int64_t i = own[q] % R.cols, j = own[q] / R.cols;
      for (std::int64_t dj = -1; dj <= 1; ++dj)
        for (std::int64_t di = -1; di <= 1; ++di) {
          const std::ptrdiff_t n = find(i + di, j + dj);
          if (n < 0 || steps[static_cast<std::size_t>(n)] >= 0) continue;
          if (field(own[static_cast<std::size_t>(n)]) < s.candidateDepth) continue;
          steps[static_cast<std::size_t>(n)] = step;
          next.push_back(static_cast<std::size_t>(n));
        }
    }
    frontier = std::move(next);
  }
  std::vector<std::uint32_t> out;
  for (const std::uint32_t i : members) {
    const auto it = std::lower_bound(own.begin(), own.end(), R.cellOf[i]);
    if (steps[static_cast<std::size_t>(it - own.begin())] >= 0) out.push_back(i);
  }
  return out;
}

std::vector<std::uint32_t> rutPoints(const DistressScene& s, std::span<const std::uint32_t> members,
                                     double reach) {
  const DepthRaster& R = *s.raster;
  const std::vector<std::uint32_t> own = detail::cellsOf(R, members);
  if (!(s.extentDepth < s.candidateDepth) || own.empty()) return {members.begin(), members.end()};
  // Breadth-first from the footprint through cells at least extentDepth deep, `steps` rings at most.
  const auto steps = static_cast<int>(std::ceil(reach / R.cell));
  std::vector<std::uint8_t> in(R.cells(), 0);
  for (const std::uint32_t k : own) in[k] = 1;
  std::vector<std::uint32_t> frontier = own, added;
  for (int step = 0; step < steps && !frontier.empty(); ++step) {
    std::vector<std::uint32_t> next;
    for (const std::uint32_t k : frontier) {
      const std::int64_t i = k % R.cols, j = k / R.cols;
      for (std::int64_t dj = -1; dj <= 1; ++dj)
        for (std::int64_t di = -1; di <= 1; ++di) {
          const std::int64_t a = i + di, b = j + dj;
          if (a < 0 || b < 0 || a >= R.cols || b >= R.rows) continue;
          const std::size_t q = R.index(a, b);
          if (in[q] || !(R.filtered[q] >= s.extentDepth)) continue;
          in[q] = 1;
          next.push_back(static_cast<std::uint32_t>(q));
          added.push_back(static_cast<std::uint32_t>(q));
        }
    }
    frontier = std::move(next);
  }
  std::vector<std::uint32_t> out(members.begin(), members.end());
  if (added.empty()) return out;
  for (const std::uint32_t k : added)
    for (std::uint32_t t = R.cellStart[k]; t != R.cellStart[k + 1]; ++t) out.push_back(R.order[t]);
  // The added cells' points are none of the members (their cells were outside the footprint).
  const auto grown = out.begin() + static_cast<std::ptrdiff_t>(members.size());
  std::sort(grown, out.end());
  std::inplace_merge(out.begin(), grown, out.end());
  return out;
}

} // namespace pave
