// The footprint's walls and border, the classes (LTPP, ASTM D6433), crack pieces linked, severity.
#include "distress_detail.hpp"
#include "pave/geometry.hpp"
#include "pave/measure.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <tuple>

namespace pave {

namespace detail {

namespace {

// The raster indices of the marked cells of the box [i0, i0 + w) × [j0, j0 + h), in raster order.
std::vector<std::uint32_t> markedCells(const DepthRaster& R, std::int64_t i0, std::int64_t j0, std::int64_t w,
                                       std::int64_t h, const std::vector<std::uint8_t>& mark) {
  std::vector<std::uint32_t> out;
  for (std::int64_t y = 0; y < h; ++y)
    for (std::int64_t x = 0; x < w; ++x)
      if (mark[static_cast<std::size_t>(y * w + x)])
        out.push_back(static_cast<std::uint32_t>(R.index(i0 + x, j0 + y)));
  return out;
}

// Cells marked on their bounding box [i0, i0 + w) × [j0, j0 + h), read back in raster order: sorted
// and distinct in one pass over the box.
struct CellBox {
  std::int64_t i0 = 0, j0 = 0, w = 0, h = 0;
  std::vector<std::uint8_t> mark;

  template <class Cells> CellBox(const DepthRaster& R, const Cells& cells, std::int64_t pad) {
    std::int64_t i1 = -1, j1 = -1;
    i0 = R.cols, j0 = R.rows;
    for (const std::uint32_t k : cells) {
      const std::int64_t i = k % R.cols, j = k / R.cols;
      i0 = std::min(i0, i), i1 = std::max(i1, i), j0 = std::min(j0, j), j1 = std::max(j1, j);
    }
    if (i1 < 0) return;
    i0 = std::max<std::int64_t>(0, i0 - pad), j0 = std::max<std::int64_t>(0, j0 - pad);
    w = std::min(R.cols - 1, i1 + pad) - i0 + 1, h = std::min(R.rows - 1, j1 + pad) - j0 + 1;
    mark.assign(static_cast<std::size_t>(w * h), 0);
  }
  std::uint8_t& at(const DepthRaster& R, std::uint32_t k) {
    return mark[static_cast<std::size_t>((k / R.cols - j0) * w + (k % R.cols - i0))];
  }
  std::vector<std::uint32_t> cells(const DepthRaster& R) const { return markedCells(R, i0, j0, w, h, mark); }
};

} // namespace

std::vector<std::uint32_t> cellsOf(const DepthRaster& R, std::span<const std::uint32_t> members) {
  std::vector<std::uint32_t> own;
  own.reserve(members.size());
  for (const std::uint32_t i : members) own.push_back(R.cellOf[i]);
  CellBox box(R, own, 0);
  // A box much larger than the cells (a long diagonal crack, a sparse cluster) is sorted instead.
  if (box.mark.size() > 16 * own.size() + 4096) {
    std::sort(own.begin(), own.end());
    own.erase(std::unique(own.begin(), own.end()), own.end());
    return own;
  }
  for (const std::uint32_t k : own) box.at(R, k) = 1;
  return box.cells(R);
}

std::vector<std::uint32_t> dilated(const DepthRaster& R, std::span<const std::uint32_t> cells, int r) {
  CellBox box(R, cells, r);
  for (const std::uint32_t k : cells) box.at(R, k) = 1;
  // Separable: a run of r to either side along the rows, then along the columns.
  std::vector<std::uint8_t> row(box.mark.size(), 0);
  const auto spread = [r](const std::uint8_t* in, std::uint8_t* out, std::int64_t n, std::int64_t stride) {
    std::int64_t last = -(std::int64_t{1} << 40); // the last marked position seen
    for (std::int64_t t = 0; t < n; ++t)
      if (in[t * stride])
        last = t;
      else if (t - last <= r)
        out[t * stride] = 1;
    last = std::int64_t{1} << 40;
    for (std::int64_t t = n; t-- > 0;)
      if (in[t * stride])
        out[t * stride] = 1, last = t;
      else if (last - t <= r)
        out[t * stride] = 1;
  };
  for (std::int64_t y = 0; y < box.h; ++y)
    spread(box.mark.data() + y * box.w, row.data() + y * box.w, box.w, 1);
  std::fill(box.mark.begin(), box.mark.end(), 0);
  for (std::int64_t x = 0; x < box.w; ++x) spread(row.data() + x, box.mark.data() + x, box.h, box.w);
  return box.cells(R);
}

Footprint footprintOf(const DepthRaster& R, std::span<const std::uint32_t> own) {
  Footprint f;
  CellBox box(R, own, 0);
  if (box.mark.empty()) return f;
  for (const std::uint32_t k : own) box.at(R, k) = 1;
  f.i0 = box.i0, f.j0 = box.j0, f.w = box.w, f.h = box.h;
  f.occupied = std::move(box.mark);
  std::vector<std::uint8_t> bridged(f.occupied.size(), 0);
  for (std::int64_t y = 0; y < f.h; ++y)
    for (std::int64_t x = 0; x < f.w; ++x)
      bridged[static_cast<std::size_t>(y * f.w + x)] =
          !f.at(x, y) && std::isnan(R.mean[R.index(f.i0 + x, f.j0 + y)]) &&
          ((f.at(x - 1, y) && f.at(x + 1, y)) || (f.at(x, y - 1) && f.at(x, y + 1)));
  for (std::size_t k = 0; k < bridged.size(); ++k) f.occupied[k] |= bridged[k];
  // Holes in the cloud that the footprint encloses, with the cloud's border (cells without any
  // point, not outside the cloud, out of reach of the box's edge through the rest) are the
  // distress's too: a pothole's dark floor, also where it meets the frame's edge.
  {
    const auto exterior = [&](std::int64_t x, std::int64_t y) {
      return R.exterior[R.index(f.i0 + x, f.j0 + y)] != 0;
    };
    const std::vector<std::uint8_t> outside = detail::floodFromEdge(f.w, f.h, [&](std::size_t q) {
      return f.occupied[q] != 0 ||
             exterior(static_cast<std::int64_t>(q) % f.w, static_cast<std::int64_t>(q) / f.w);
    });
    for (std::int64_t y = 0; y < f.h; ++y)
      for (std::int64_t x = 0; x < f.w; ++x) {
        const std::size_t q = static_cast<std::size_t>(y * f.w + x);
        if (!f.occupied[q] && !outside[q] && R.empty[R.index(f.i0 + x, f.j0 + y)] && !exterior(x, y))
          f.occupied[q] = 1;
      }
  }
  f.cells = markedCells(R, f.i0, f.j0, f.w, f.h, f.occupied);
  return f;
}

void addDarkFloor(const DepthRaster& R, Footprint& f) {
  if (f.cells.size() < 3 || R.hull.size() < 3) return;
  std::vector<Eigen::Vector2d> centres;
  for (const std::uint32_t k : f.cells)
    centres.emplace_back(static_cast<double>(k % R.cols), static_cast<double>(k / R.cols));
  const std::vector<Eigen::Vector2d> own = convexHull(std::move(centres));
  if (own.size() < 3) return;
  bool added = false;
  for (std::int64_t y = 0; y < f.h; ++y)
    for (std::int64_t x = 0; x < f.w; ++x) {
      const std::size_t q = static_cast<std::size_t>(y * f.w + x);
      const std::int64_t i = f.i0 + x, j = f.j0 + y;
      if (f.occupied[q] || !R.empty[R.index(i, j)]) continue;
      const Eigen::Vector2d c(static_cast<double>(i), static_cast<double>(j));
      if (insideConvex(own, c) && insideConvex(R.hull, c)) f.occupied[q] = 1, added = true;
    }
  if (added) f.cells = markedCells(R, f.i0, f.j0, f.w, f.h, f.occupied);
}

double wallSlope(const DepthRaster& R, const Footprint& f) {
  const auto value = [&](std::int64_t i, std::int64_t j) {
    if (i < 0 || j < 0 || i >= R.cols || j >= R.rows) return std::numeric_limits<float>::quiet_NaN();
    return R.filtered[R.index(i, j)];
  };
  const auto derivative = [&](float lo, float mid, float hi) {
    if (!std::isnan(lo) && !std::isnan(hi)) return (hi - lo) / (2 * R.cell);
    if (!std::isnan(hi)) return (hi - mid) / R.cell;
    if (!std::isnan(lo)) return (mid - lo) / R.cell;
    return 0.0;
  };
  std::vector<float> slopes;
  for (std::int64_t y = -1; y <= f.h; ++y)
    for (std::int64_t x = -1; x <= f.w; ++x) {
      const bool in = f.at(x, y);
      const bool boundary =
          in != f.at(x - 1, y) || in != f.at(x + 1, y) || in != f.at(x, y - 1) || in != f.at(x, y + 1);
      if (!boundary) continue;
      const std::int64_t i = f.i0 + x, j = f.j0 + y;
      const float c = value(i, j);
      if (std::isnan(c)) continue;
      const double gx = derivative(value(i - 1, j), c, value(i + 1, j));
      const double gy = derivative(value(i, j - 1), c, value(i, j + 1));
      slopes.push_back(static_cast<float>(std::hypot(gx, gy)));
    }
  if (slopes.empty()) return 0.0;
  const auto q = slopes.begin() + static_cast<std::ptrdiff_t>(0.9 * static_cast<double>(slopes.size() - 1));
  std::nth_element(slopes.begin(), q, slopes.end());
  return *q;
}

double deepAtRim(const DepthRaster& R, const Footprint& f, double deep) {
  // Chamfer distances (cells) inside the footprint from its rim: the cells around it that hold points;
  // a box one cell wider than the footprint.
  const std::int64_t w = f.w + 2, h = f.h + 2;
  std::vector<float> dist(static_cast<std::size_t>(w * h), INFINITY);
  for (std::int64_t y = 0; y < h; ++y)
    for (std::int64_t x = 0; x < w; ++x) {
      if (f.at(x - 1, y - 1)) continue;
      const std::int64_t i = f.i0 + x - 1, j = f.j0 + y - 1;
      // Road the sensor saw: not the cloud's border, nor a hole in it (a pothole's dark floor).
      const bool road = i >= 0 && j >= 0 && i < R.cols && j < R.rows && !R.empty[R.index(i, j)];
      if (road) dist[static_cast<std::size_t>(y * w + x)] = 0;
    }
  detail::chamferDistances(w, h, dist);
  float inradius = 0;
  for (std::int64_t y = 0; y < f.h; ++y)
    for (std::int64_t x = 0; x < f.w; ++x)
      if (f.at(x, y)) {
        const float v = dist[static_cast<std::size_t>((y + 1) * w + x + 1)];
        if (std::isfinite(v)) inradius = std::max(inradius, v);
      }
  const float near = std::max(2.0f, 0.1f * inradius);
  std::size_t deepCells = 0, atRim = 0;
  for (std::int64_t y = 0; y < f.h; ++y)
    for (std::int64_t x = 0; x < f.w; ++x) {
      if (!f.at(x, y)) continue;
      const float v = R.filtered[R.index(f.i0 + x, f.j0 + y)];
      if (std::isnan(v) || v < deep) continue;
      ++deepCells;
      atRim += dist[static_cast<std::size_t>((y + 1) * w + x + 1)] <= near;
    }
  return deepCells ? static_cast<double>(atRim) / static_cast<double>(deepCells) : 0.0;
}

double fillEmpty(const DepthRaster& R, const Footprint& f, const RobustPlane& rim) {
  std::vector<double> depth(f.occupied.size(), std::numeric_limits<double>::quiet_NaN());
  std::vector<std::int64_t> empty;
  for (std::int64_t y = 0; y < f.h; ++y)
    for (std::int64_t x = 0; x < f.w; ++x) {
      if (!f.at(x, y)) continue;
      const std::int64_t i = f.i0 + x, j = f.j0 + y;
      const float m = R.mean[R.index(i, j)];
      if (std::isnan(m)) {
        empty.push_back(y * f.w + x);
        continue;
      }
      const Eigen::Vector2d c = R.centre(i, j);
      depth[static_cast<std::size_t>(y * f.w + x)] = m + rim.height(c.x(), c.y());
    }
  double total = 0;
  while (!empty.empty()) {
    std::vector<std::int64_t> left;
    std::vector<std::pair<std::int64_t, double>> given;
    for (const std::int64_t q : empty) {
      const std::int64_t x = q % f.w, y = q / f.w;
      double sum = 0;
      int n = 0;
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dx = -1; dx <= 1; ++dx)
          if (f.at(x + dx, y + dy)) {
            const double v = depth[static_cast<std::size_t>((y + dy) * f.w + x + dx)];
            if (!std::isnan(v)) sum += v, ++n;
          }
      if (n)
        given.emplace_back(q, sum / n);
      else
        left.push_back(q);
    }
    if (given.empty()) break; // a footprint of empty cells only
    for (const auto& [q, v] : given) depth[static_cast<std::size_t>(q)] = v, total += v;
    empty = std::move(left);
  }
  return total;
}

double connectedShare(const Footprint& f) {
  std::vector<std::uint8_t> seen(f.occupied.size(), 0);
  std::size_t total = 0, largest = 0;
  std::vector<std::int64_t> todo;
  for (std::int64_t start = 0; start < f.w * f.h; ++start) {
    if (!f.occupied[static_cast<std::size_t>(start)] || seen[static_cast<std::size_t>(start)]) continue;
    std::size_t size = 0;
    todo.assign(1, start);
    seen[static_cast<std::size_t>(start)] = 1;
    while (!todo.empty()) {
      const std::int64_t q = todo.back();
      todo.pop_back();
      ++size;
      const std::int64_t x = q % f.w, y = q / f.w;
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dx = -1; dx <= 1; ++dx)
          if (f.at(x + dx, y + dy) && !seen[static_cast<std::size_t>((y + dy) * f.w + x + dx)]) {
            seen[static_cast<std::size_t>((y + dy) * f.w + x + dx)] = 1;
            todo.push_back((y + dy) * f.w + x + dx);
          }
    }
    total += size;
    largest = std::max(largest, size);
  }
  return total ? static_cast<double>(largest) / static_cast<double>(total) : 1.0;
}

std::pair<bool, double> borderContact(const DepthRaster& R, std::span<const std::uint32_t> foot,
                                      double band) {
  const auto outside = [&](std::int64_t i, std::int64_t j) {
    return i < 0 || j < 0 || i >= R.cols || j >= R.rows || R.exterior[R.index(i, j)];
  };
  const auto reach = static_cast<std::int64_t>(std::ceil(band));
  bool touches = false;
  std::size_t near = 0;
  for (const std::uint32_t k : foot) {
    const std::int64_t i = k % R.cols, j = k / R.cols;
    bool close = false;
    for (std::int64_t dj = -reach; dj <= reach && !close; ++dj)
      for (std::int64_t di = -reach; di <= reach && !close; ++di)
        if (outside(i + di, j + dj)) {
          close = true;
          touches = touches || (std::abs(di) <= 1 && std::abs(dj) <= 1);
        }
    if (close && !touches) // a nearer exterior cell may lie beside this one
      for (std::int64_t dj = -1; dj <= 1; ++dj)
        for (std::int64_t di = -1; di <= 1; ++di) touches = touches || outside(i + di, j + dj);
    near += close;
  }
  return {touches, foot.empty() ? 0.0 : static_cast<double>(near) / static_cast<double>(foot.size())};
}

void classify(Distress& d, const DistressScene& s, const MeasureParams& p, const RobustPlane& /*rim*/,
              std::span<const std::uint32_t> /*foot*/, double sLo, double sHi) {
  const DepthRaster& R = *s.raster;
  const RutFilter& U = p.rut;
  const PotholeFilter& H = p.pothole;
  const CrackFilter& C = p.crack;
  const double fill = d.maxDepth > 0 ? d.meanDepth / d.maxDepth : 0.0;
  const double crackWidth = d.perimeter > 0 ? 2 * d.area / d.perimeter : 0.0;
  const double crackLength = d.perimeter / 2;
  const double crackFill = d.maxCellDepth > 0 ? d.meanDepth / d.maxCellDepth : 0.0;
  const bool rutShaped = d.extentAcross >= U.minWidth && d.extentAcross <= U.maxWidth &&
                         d.maxDepth >= U.minDepth && (d.maxGap <= U.maxGap || d.gapFlank >= U.minLength) &&
                         fill >= U.minFill;
  const bool elongated = d.extentAlong >= U.minLength && d.extentAlong >= U.minElongation * d.extentAcross;
  bool spans = false;
  if (rutShaped && !elongated) { // looked at only where it decides (a scan of the raster)
    const Eigen::Vector2d across(-d.axis.y(), d.axis.x());
    const double centre = across.dot(d.centroid.head<2>());
    std::tie(d.sectionSpan, d.cloudAcross) =
        cloudExtents(R, d.axis, centre + sLo, centre + sHi, d.centroid.head<2>());
    // Long only because the section is short, a cluster must also look like a rut across (a bowl),
    // in a section long enough and wide enough to show one.
    spans = d.sectionSpan >= U.minSpanLength && d.extentAlong >= U.minSpan * d.sectionSpan &&
            d.bowl >= U.minBowl && d.cloudAcross >= U.minCloudWidths * d.extentAcross;
  }
  const double minDiameter = d.truncated ? H.minTruncatedDiameter : H.minDiameter;
  // The outline runs at the candidate depth, inside the rim by the walls' run to it.
  const double rimDiameter = d.diameter + 2 * s.candidateDepth / std::max(d.wallSlope, 0.05);
  const double steep = std::max(H.minWallSlope, H.wallNoise * s.slopeNoise);
  const double crackMaxWidth = std::max(C.maxWidth, C.maxWidthCells * R.cell);
  // Deeper than the noise allows against its own rim (the candidates were picked against the
  // reference surface), over its whole footprint for a crack, at its deepest for the rest.
  const bool significant = d.maxDepth >= s.candidateDepth || d.maxCellDepth >= s.strongDepth;
  if (!significant) {
    d.cls = DistressClass::Intact;
  } else if (rutShaped && (elongated || spans)) {
    d.cls = DistressClass::Rut;
  } else if (rimDiameter >= minDiameter && d.diameter <= H.maxDiameter && d.maxDepth >= H.minDepth &&
             (d.elongation <= H.maxElongation || d.truncated) && fill >= H.minFill &&
             d.holes <= H.maxHoles * d.area && d.wallSlope >= steep && d.deepAtRim <= H.maxDeepAtRim) {
    d.cls = DistressClass::Pothole;
  } else if (crackWidth <= crackMaxWidth && crackLength >= C.minLength &&
             crackLength >= C.minElongation * crackWidth && d.holes <= C.maxHoles * d.area &&
             crackFill >= C.minFill && d.edgeFraction <= C.maxEdgeFraction &&
             d.meanDepth >= s.candidateDepth && d.connected >= C.minConnected) {
    d.cls = DistressClass::Crack;
  } else {
    d.cls = DistressClass::Intact;
  }
}

namespace {

// A crack or a piece of one: narrow, deep enough, not a ribbon along the border.
bool crackLike(const Distress& d, const CrackFilter& C, double cell, double depth) {
  if (d.cls == DistressClass::Crack) return true;
  if (d.cls != DistressClass::Intact || !(d.perimeter > 0) || d.meanDepth < depth) return false;
  const double width = 2 * d.area / d.perimeter, length = d.perimeter / 2;
  const double fill = d.maxCellDepth > 0 ? d.meanDepth / d.maxCellDepth : 0.0;
  return width <= std::max(C.maxWidth, C.maxWidthCells * cell) && length >= C.minPieceElongation * width &&
         fill >= C.minFill && d.edgeFraction <= C.maxEdgeFraction && d.holes <= C.maxHoles * d.area &&
         d.connected >= C.minConnected;
}

// The two ends of a piece: its outline's extreme points along its principal axis.
std::array<Eigen::Vector2d, 2> endsOf(const Distress& d) {
  std::array<Eigen::Vector2d, 2> e{d.centroid.head<2>(), d.centroid.head<2>()};
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const Eigen::Vector2d& q : d.polygon) {
    const double t = d.principalAxis.dot(q);
    if (t < lo) lo = t, e[0] = q;
    if (t > hi) hi = t, e[1] = q;
  }
  return e;
}

} // namespace

} // namespace detail

std::vector<std::vector<std::size_t>> crackChains(std::span<const Distress> ds, const DistressScene& s,
                                                  const CrackFilter& C) {
  const double cell = s.raster->cell;
  using namespace detail;
  std::vector<std::size_t> parent(ds.size());
  std::iota(parent.begin(), parent.end(), std::size_t{0});
  const auto root = [&](std::size_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  std::vector<std::size_t> pieces;
  for (std::size_t k = 0; k < ds.size(); ++k)
    if (crackLike(ds[k], C, cell, s.candidateDepth)) pieces.push_back(k);
  std::vector<std::array<Eigen::Vector2d, 2>> ends(ds.size());
  for (const std::size_t k : pieces) ends[k] = endsOf(ds[k]);
  const double cosLimit = std::cos(C.linkAngle);
  for (std::size_t x = 0; x < pieces.size(); ++x)
    for (std::size_t y = x + 1; y < pieces.size(); ++y) {
      const std::size_t a = pieces[x], b = pieces[y];
      bool link = false;
      for (int ea = 0; ea < 2 && !link; ++ea)
        for (int eb = 0; eb < 2 && !link; ++eb) {
          const Eigen::Vector2d gap = ends[b][eb] - ends[a][ea];
          const double g = gap.norm();
          if (g > C.linkGap) continue;
          if (g < 1e-9) {
            link = true;
            continue;
          }
          // Each piece points, out of its end, along the line to the other.
          const Eigen::Vector2d outA = (ends[a][ea] - ends[a][1 - ea]).normalized();
          const Eigen::Vector2d outB = (ends[b][eb] - ends[b][1 - eb]).normalized();
          const Eigen::Vector2d dir = gap / g;
          link = outA.dot(dir) >= cosLimit && outB.dot(-dir) >= cosLimit;
        }
      if (link) parent[root(a)] = root(b);
    }
  std::vector<std::vector<std::size_t>> groups(ds.size());
  for (const std::size_t k : pieces) groups[root(k)].push_back(k);
  std::vector<std::vector<std::size_t>> chains;
  for (auto& g : groups) {
    if (g.size() < 2) continue;
    // Along the chain's principal direction.
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const std::size_t k : g) mean += ds[k].centroid.head<2>();
    mean /= static_cast<double>(g.size());
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (const std::size_t k : g) {
      const Eigen::Vector2d q = ds[k].centroid.head<2>() - mean;
      cov += q * q.transpose();
    }
    const Eigen::Vector2d dir = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvectors().col(1);
    std::sort(g.begin(), g.end(), [&](std::size_t a, std::size_t b) {
      return dir.dot(ds[a].centroid.head<2>()) < dir.dot(ds[b].centroid.head<2>());
    });
    chains.push_back(std::move(g));
  }
  return chains;
}

Distress linkCrack(const DistressScene& s, std::span<const Distress> pieces,
                   std::span<const std::uint32_t> members, const MeasureParams& p) {
  Distress d = measureDistress(s, members, p);
  double length = 0, perimeter = 0;
  for (std::size_t k = 0; k < pieces.size(); ++k) {
    length += pieces[k].perimeter / 2;
    perimeter += pieces[k].perimeter;
    if (k + 1 < pieces.size()) {
      const auto a = detail::endsOf(pieces[k]), b = detail::endsOf(pieces[k + 1]);
      double gap = std::numeric_limits<double>::infinity();
      for (const auto& u : a)
        for (const auto& v : b) gap = std::min(gap, (u - v).norm());
      length += gap;
    }
    d.pieces.push_back(pieces[k].cluster);
  }
  // One crack only when the pieces together are as long as one must be.
  d.cls = length >= p.crack.minLength ? DistressClass::Crack : DistressClass::Intact;
  d.cluster = pieces.empty() ? d.cluster : pieces.front().cluster;
  d.length = length;
  d.width = perimeter > 0 ? 2 * d.area / perimeter : 0.0;
  d.maxDepth = d.maxCellDepth;
  return d;
}

Severity distressSeverity(const Distress& d) {
  switch (d.cls) {
  case DistressClass::Rut: return rutSeverity(d.rutDepth);
  case DistressClass::Pothole: return potholeSeverity(d.maxDepth);
  case DistressClass::Crack: return crackSeverity(d.width);
  default: return Severity::None;
  }
}

} // namespace pave
