// Ground truth: each distress measured on the generated surface by dense numeric integration over
// its footprint, and the truth documents (JSON) and files written beside the data.
#include "detail.hpp"
#include "truth_json.hpp"

#include "pave/io.hpp"

#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <map>

namespace pave::synth {

using namespace detail;
using nlohmann::json;

namespace {

// Node index ranges (inclusive) of a box on the lattice (i·cell, j·cell).
struct Rect {
  long i0, i1, j0, j1;
  bool contains(long i, long j) const { return i >= i0 && i <= i1 && j >= j0 && j <= j1; }
};

struct Integral {
  double area = 0, volume = 0, perimeter = 0, sx = 0, sy = 0, maxDepth = 0;
  Eigen::Vector2d deepest = Eigen::Vector2d::Zero();
};

// Length of the f = 0 contour inside one lattice square (marching squares, linear on the edges).
double contourInSquare(double f00, double f10, double f11, double f01, double cell) {
  const bool b00 = f00 >= 0, b10 = f10 >= 0, b11 = f11 >= 0, b01 = f01 >= 0;
  if (b00 == b10 && b10 == b11 && b11 == b01) return 0;
  auto cross = [](double a, double b) { return a / (a - b); };
  // Crossing points on the bottom, right, top and left edges (unit square coordinates).
  Eigen::Vector2d pts[4];
  bool has[4] = {b00 != b10, b10 != b11, b01 != b11, b00 != b01};
  if (has[0]) pts[0] = {cross(f00, f10), 0};
  if (has[1]) pts[1] = {1, cross(f10, f11)};
  if (has[2]) pts[2] = {cross(f01, f11), 1};
  if (has[3]) pts[3] = {0, cross(f00, f01)};
  double len = 0;
  if (has[0] && has[1] && has[2] && has[3]) { // saddle: pair by the centre's side
    const bool centre = (f00 + f10 + f11 + f01) / 4 >= 0;
    if (centre == b00)
      len = (pts[0] - pts[1]).norm() + (pts[2] - pts[3]).norm();
    else
      len = (pts[0] - pts[3]).norm() + (pts[1] - pts[2]).norm();
  } else {
    Eigen::Vector2d e[2];
    int n = 0;
    for (int k = 0; k < 4; ++k)
      if (has[k] && n < 2) e[n++] = pts[k];
    if (n == 2) len = (e[0] - e[1]).norm();
  }
  return len * cell;
}

// τ: how deep a location must be to belong to a distress's footprint (above zero, so that the intact
// surface never does).
double footprintTau(const SurfaceParams& p) { return std::max(p.footprintDepth, 1e-9); }

DistressTruth truthOf(int id, PointClass cls) {
  DistressTruth t;
  t.id = id;
  t.cls = cls;
  return t;
}

// Integrates a distress over the union of `boxes`, each lattice node counted once (by the first box
// holding it). `own(x, y, k)` is the distress's own depth at a node of box k.
template <class Own>
Integral integrate(const SurfaceData& d, int id, const std::vector<Eigen::AlignedBox2d>& boxes, double cell,
                   const TruthParams& tp, const Own& own) {
  const SurfaceParams& p = d.params;
  const double tau = footprintTau(p);
  const Eigen::AlignedBox2d region(Eigen::Vector2d::Zero(), Eigen::Vector2d(p.width, p.length));
  std::vector<Rect> rects;
  for (const auto& b : boxes) {
    // Grown by two cells so every square the outline crosses has its corner node inside.
    rects.push_back({static_cast<long>(std::floor(b.min().x() / cell)) - 2,
                     static_cast<long>(std::ceil(b.max().x() / cell)) + 2,
                     static_cast<long>(std::floor(b.min().y() / cell)) - 2,
                     static_cast<long>(std::ceil(b.max().y() / cell)) + 2});
  }
  Integral out;
  for (std::size_t k = 0; k < rects.size(); ++k) {
    const Rect& r = rects[k];
    std::vector<std::size_t> earlier;
    for (std::size_t m = 0; m < k; ++m)
      if (rects[m].i0 <= r.i1 && rects[m].i1 >= r.i0 && rects[m].j0 <= r.j1 && rects[m].j1 >= r.j0)
        earlier.push_back(m);
    const long ni = r.i1 - r.i0 + 1, nj = r.j1 - r.j0 + 1;
    // f = own depth − τ where the location belongs to this distress, else below zero.
    std::vector<double> f(static_cast<std::size_t>(ni * nj));
    tbb::parallel_for(0L, nj, [&](long jj) {
      const double y = (r.j0 + jj) * cell;
      for (long ii = 0; ii < ni; ++ii) {
        const double x = (r.i0 + ii) * cell;
        double v = -tau;
        if (region.contains(Eigen::Vector2d(x, y)) && (!tp.region || tp.region(x, y))) {
          const double depth = own(x, y, k);
          v = depth - tau;
          if (v >= 0 && evaluate(d, x, y).bestDistress != id) v = -tau; // another distress or a casting wins
        }
        f[static_cast<std::size_t>(jj * ni + ii)] = v;
      }
    });
    for (long jj = 0; jj < nj; ++jj)
      for (long ii = 0; ii < ni; ++ii) {
        const long i = r.i0 + ii, j = r.j0 + jj;
        bool mine = true;
        for (std::size_t m : earlier)
          if (rects[m].contains(i, j)) {
            mine = false;
            break;
          }
        if (!mine) continue;
        const double v = f[static_cast<std::size_t>(jj * ni + ii)];
        if (v >= 0) {
          const double depth = v + tau;
          out.area += cell * cell;
          out.volume += depth * cell * cell;
          out.sx += i * cell * cell * cell;
          out.sy += j * cell * cell * cell;
          if (depth > out.maxDepth) {
            out.maxDepth = depth;
            out.deepest = {i * cell, j * cell};
          }
        }
        if (ii + 1 < ni && jj + 1 < nj) {
          const auto at = [&](long a, long b) { return f[static_cast<std::size_t>(b * ni + a)]; };
          out.perimeter += contourInSquare(v, at(ii + 1, jj), at(ii + 1, jj + 1), at(ii, jj + 1), cell);
        }
      }
  }
  return out;
}

double feretMax(const std::vector<Eigen::Vector2d>& pts) {
  double best = 0;
  for (std::size_t a = 0; a < pts.size(); ++a)
    for (std::size_t b = a + 1; b < pts.size(); ++b) best = std::max(best, (pts[a] - pts[b]).squaredNorm());
  return std::sqrt(best);
}

double feretMin(const std::vector<Eigen::Vector2d>& pts) {
  if (pts.size() < 2) return 0;
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 720; ++k) { // every 0.25°
    const double a = k * std::numbers::pi / 720;
    const Eigen::Vector2d u(std::cos(a), std::sin(a));
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto& p : pts) {
      lo = std::min(lo, p.dot(u));
      hi = std::max(hi, p.dot(u));
    }
    best = std::min(best, hi - lo);
  }
  return best;
}

void finish(DistressTruth& t, const Integral& in, const SurfaceData& d) {
  t.area = in.area;
  t.volume = in.volume;
  t.perimeter = in.perimeter;
  t.meanDepth = in.area > 0 ? in.volume / in.area : 0;
  if (in.maxDepth > t.maxDepth) {
    t.maxDepth = in.maxDepth;
    t.deepest = {in.deepest.x(), in.deepest.y(), 0};
  }
  const Eigen::Vector2d c =
      in.area > 0 ? Eigen::Vector2d(in.sx / in.area, in.sy / in.area) : Eigen::Vector2d(t.deepest.head<2>());
  t.centroid = {c.x(), c.y(), baseHeight(d.params, c.x(), c.y()) - t.meanDepth};
  t.deepest.z() = evaluate(d, t.deepest.x(), t.deepest.y()).z;
  constexpr double h = 0.01;
  const double gx =
      (baseHeight(d.params, c.x() + h, c.y()) - baseHeight(d.params, c.x() - h, c.y())) / (2 * h);
  const double gy =
      (baseHeight(d.params, c.x(), c.y() + h) - baseHeight(d.params, c.x(), c.y() - h)) / (2 * h);
  t.slope = std::atan(std::hypot(gx, gy));
}

double cellFor(double cell, const std::vector<Eigen::AlignedBox2d>& boxes, double maxCells) {
  double area = 0;
  for (const auto& b : boxes) area += b.volume();
  return std::max(cell, std::sqrt(area / std::max(maxCells, 1.0)));
}

// The footprint's integrals (on a lattice of `cell`, coarser where it would pass tp.maxCells nodes) and
// the measures that follow from them.
template <class Own>
void measureFootprint(DistressTruth& t, const SurfaceData& d, const std::vector<Eigen::AlignedBox2d>& boxes,
                      double cell, const TruthParams& tp, const Own& own) {
  finish(t, integrate(d, t.id, boxes, cellFor(cell, boxes, tp.maxCells), tp, own), d);
}

DistressTruth measureRut(const SurfaceData& d, std::size_t k, const TruthParams& tp) {
  const SurfaceParams& p = d.params;
  const Rut& rut = p.ruts[k];
  const RutTable& table = d.rutTables[k];
  const double tau = footprintTau(p);
  DistressTruth t = truthOf(rut.id, PointClass::Rut);
  // The outline from the tables: |u| = (w/2)·√(1 − √(τ/D)) where D·(1 − (2u/w)²)² = τ.
  std::vector<Eigen::Vector2d> left, right;
  const double yA = std::max(0.0, rut.start), yB = std::min(p.length, rut.end);
  double y0 = std::numeric_limits<double>::infinity(), y1 = -y0;
  for (std::size_t i = 0; i < table.depth.size(); ++i) {
    const double y = table.y0 + static_cast<double>(i) * table.step;
    if (y < yA - 1e-12 || y > yB + 1e-12) continue;
    const double D = table.depth[i];
    if (D < tau) continue;
    const double c = table.centre[i];
    if (evaluate(d, c, y).bestDistress == rut.id && D > t.maxDepth) { // the deepest point: on the centre line
      t.maxDepth = D;
      t.deepest = {c, y, 0};
    }
    const double half = table.width[i] / 2 * std::sqrt(1 - std::sqrt(tau / D));
    left.emplace_back(std::clamp(c - half, 0.0, p.width), y);
    right.emplace_back(std::clamp(c + half, 0.0, p.width), y);
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
  }
  // Thin the outline to ~1 cm vertex spacing; keep both ends.
  const std::size_t every = std::max<std::size_t>(1, static_cast<std::size_t>(0.01 / table.step));
  for (std::size_t i = 0; i < left.size(); ++i)
    if (i % every == 0 || i + 1 == left.size()) t.polygon.push_back(left[i]);
  for (std::size_t i = right.size(); i-- > 0;)
    if (i % every == 0 || i + 1 == right.size()) t.polygon.push_back(right[i]);
  if (left.empty()) return t;
  const std::vector<Eigen::AlignedBox2d> boxes{
      Eigen::AlignedBox2d(Eigen::Vector2d(table.minCentre - table.maxHalfWidth, y0),
                          Eigen::Vector2d(table.maxCentre + table.maxHalfWidth, y1))};
  measureFootprint(t, d, boxes, tp.cell, tp, [&](double x, double y, std::size_t) {
    double own = 0;
    rutDelta(table, x, y, &own);
    return own;
  });
  t.length = y1 - y0;
  t.width = t.length > 0 ? t.area / t.length : 0;
  t.diameter = feretMax(t.polygon);
  return t;
}

DistressTruth measurePothole(const SurfaceData& d, std::size_t k, const TruthParams& tp) {
  const SurfaceParams& p = d.params;
  const Pothole& h = p.potholes[k];
  const double tau = footprintTau(p);
  DistressTruth t = truthOf(h.id, PointClass::Pothole);
  if (potholeDepth(h, h.centre.x(), h.centre.y()) < tau) return t;
  if (evaluate(d, h.centre.x(), h.centre.y()).bestDistress == h.id) {
    t.maxDepth = potholeDepth(h, h.centre.x(), h.centre.y());
    t.deepest = {h.centre.x(), h.centre.y(), 0};
  }
  // Outline: along 360 rays from the centre, the radius where the depth falls to τ (monotone in r).
  for (int a = 0; a < 360; ++a) {
    const Eigen::Vector2d u(std::cos(a * std::numbers::pi / 180), std::sin(a * std::numbers::pi / 180));
    double lo = 0, hi = h.diameter;
    for (int it = 0; it < 50; ++it) {
      const double m = 0.5 * (lo + hi);
      const Eigen::Vector2d q = h.centre + m * u;
      (potholeDepth(h, q.x(), q.y()) >= tau ? lo : hi) = m;
    }
    t.polygon.push_back(h.centre + lo * u);
  }
  measureFootprint(t, d, {reach(h)}, tp.cell, tp,
                   [&](double x, double y, std::size_t) { return potholeDepth(h, x, y); });
  // The outline's length: exact also for vertical walls, where marching squares on a jump overestimates.
  t.perimeter = 0;
  for (std::size_t i = 0; i < t.polygon.size(); ++i)
    t.perimeter += (t.polygon[(i + 1) % t.polygon.size()] - t.polygon[i]).norm();
  t.diameter = feretMax(t.polygon);
  t.length = t.diameter;
  t.width = feretMin(t.polygon);
  return t;
}

DistressTruth measureCrack(const SurfaceData& d, std::size_t k, const TruthParams& tp) {
  const SurfaceParams& p = d.params;
  const Crack& c = p.cracks[k];
  const double tau = footprintTau(p);
  DistressTruth t = truthOf(c.id, PointClass::Crack);
  std::vector<std::size_t> segs;
  std::vector<Eigen::AlignedBox2d> boxes;
  for (std::size_t s = 0; s < d.segments.size(); ++s)
    if (d.segments[s].crack == static_cast<int>(k)) {
      const CrackSegment& g = d.segments[s];
      const Eigen::Vector2d e = Eigen::Vector2d::Constant(c.width * g.scale / 2);
      segs.push_back(s);
      boxes.emplace_back(g.a.cwiseMin(g.b) - e, g.a.cwiseMax(g.b) + e);
    }
  // Along the centre lines: the length where the crack is at least τ deep, and its deepest point.
  std::vector<Eigen::Vector2d> inside;
  const Eigen::AlignedBox2d region(Eigen::Vector2d::Zero(), Eigen::Vector2d(p.width, p.length));
  for (std::size_t s : segs) {
    const CrackSegment& g = d.segments[s];
    const int n = std::max(1, static_cast<int>(std::ceil(g.len / 0.0005)));
    for (int q = 0; q < n; ++q) {
      const Eigen::Vector2d pt = g.a + (q + 0.5) / n * (g.b - g.a);
      if (!region.contains(pt) || (tp.region && !tp.region(pt.x(), pt.y()))) continue;
      const double depth = segmentDepth(p, g, pt.x(), pt.y());
      if (depth < tau) continue;
      t.length += g.len / n;
      if (inside.empty() || (pt - inside.back()).norm() > 0.002 || q + 1 == n) inside.push_back(pt);
      if (depth > t.maxDepth && evaluate(d, pt.x(), pt.y()).bestDistress == c.id) {
        t.maxDepth = depth;
        t.deepest = {pt.x(), pt.y(), 0};
      }
    }
  }
  for (const auto& b : c.branches) t.centreLines.push_back(b.points);
  if (segs.empty()) return t;
  double minWidth = c.width;
  for (const auto& b : c.branches) minWidth = std::min(minWidth, c.width * b.widthScale);
  const double cell = cellFor(std::min(tp.cell, minWidth / 12), boxes, tp.maxCells);
  // Each box's node sees the segments whose boxes overlap it (every segment that can reach it).
  std::vector<std::vector<std::size_t>> near(boxes.size());
  for (std::size_t a = 0; a < boxes.size(); ++a) {
    const Eigen::Vector2d g = Eigen::Vector2d::Constant(3 * cell);
    const Eigen::AlignedBox2d grown(boxes[a].min() - g, boxes[a].max() + g);
    for (std::size_t b = 0; b < boxes.size(); ++b)
      if (grown.intersects(boxes[b])) near[a].push_back(segs[b]);
  }
  const Integral in = integrate(d, c.id, boxes, cell, tp, [&](double x, double y, std::size_t box) {
    double depth = 0;
    for (std::size_t s : near[box]) depth = std::max(depth, segmentDepth(p, d.segments[s], x, y));
    return depth;
  });
  finish(t, in, d);
  t.width = t.length > 0 ? t.area / t.length : 0;
  t.diameter = feretMax(inside);
  return t;
}

} // namespace

// ---- JSON (truth_json.hpp)

namespace detail {

json vec(const Eigen::Vector2d& v) { return json::array({v.x(), v.y()}); }
json vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
json matrix(const RigidTransform& T) { return matrix(Eigen::Affine3d(T)); }
json matrix(const Eigen::Affine3d& T) {
  json m = json::array();
  for (int r = 0; r < 4; ++r)
    m.push_back(json::array({T.matrix()(r, 0), T.matrix()(r, 1), T.matrix()(r, 2), T.matrix()(r, 3)}));
  return m;
}
json polyline(const std::vector<Eigen::Vector2d>& pts) {
  json a = json::array();
  for (const auto& p : pts) a.push_back(vec(p));
  return a;
}

namespace {

json shapeJson(const SurfaceParams& p, const DistressTruth& t) {
  const DistressRef ref = findDistress(p, t.id);
  json s = json::object();
  if (ref.index < 0) return s;
  const auto i = static_cast<std::size_t>(ref.index);
  if (ref.cls == PointClass::Rut) {
    const Rut& r = p.ruts[i];
    s = {{"wheel_path_m", r.wheelPath},
         {"depth_m", r.depth},
         {"width_m", r.width},
         {"heave_m", r.heave},
         {"heave_width_m", r.heaveWidth},
         {"start_m", r.start},
         {"end_m", r.end},
         {"taper_m", r.taper},
         {"depth_variation", r.depthVariation},
         {"width_variation", r.widthVariation},
         {"wander_m", r.wander},
         {"variation_wavelength_m", r.variationWavelength},
         {"phase_rad", r.phase}};
  } else if (ref.cls == PointClass::Pothole) {
    const Pothole& h = p.potholes[i];
    s = {{"centre", vec(h.centre)},        {"diameter_m", h.diameter}, {"depth_m", h.depth},
         {"wall_width_m", h.wallWidth},    {"bowl", h.bowl},           {"lobes", h.lobes},
         {"lobe_phases_rad", h.lobePhases}};
  } else {
    const Crack& c = p.cracks[i];
    json branches = json::array();
    for (const auto& b : c.branches)
      branches.push_back(
          {{"points", polyline(b.points)}, {"width_scale", b.widthScale}, {"start_free", b.startFree}});
    s = {{"width_m", c.width}, {"depth_m", c.depth}, {"taper_m", c.taper}, {"branches", branches}};
  }
  return s;
}

} // namespace

json distressJson(const SurfaceParams& p, const DistressTruth& t, const RigidTransform& T) {
  auto xy = [&](const Eigen::Vector2d& v) {
    return Eigen::Vector2d((T * Eigen::Vector3d(v.x(), v.y(), 0)).head<2>());
  };
  json poly = json::array();
  for (const auto& v : t.polygon) poly.push_back(vec(xy(v)));
  json lines = json::array();
  for (const auto& line : t.centreLines) {
    json l = json::array();
    for (const auto& v : line) l.push_back(vec(xy(v)));
    lines.push_back(l);
  }
  return {{"id", t.id},
          {"class", className(t.cls)},
          {"class_id", static_cast<int>(t.cls)},
          {"max_depth_m", t.maxDepth},
          {"max_depth_normal_m", t.maxDepth * std::cos(t.slope)},
          {"mean_depth_m", t.meanDepth},
          {"area_m2", t.area},
          {"volume_m3", t.volume},
          {"perimeter_m", t.perimeter},
          {"length_m", t.length},
          {"width_m", t.width},
          {"diameter_m", t.diameter},
          {"slope_rad", t.slope},
          {"centroid", vec(Eigen::Vector3d(T * t.centroid))},
          {"deepest", vec(Eigen::Vector3d(T * t.deepest))},
          {"polygon", poly},
          {"centre_lines", lines},
          {"shape", shapeJson(p, t)}};
}

json featuresJson(const SurfaceParams& p, const Eigen::Affine3d& T, bool every) {
  auto xy = [&](const Eigen::Vector2d& v) {
    return vec(Eigen::Vector2d((T * Eigen::Vector3d(v.x(), v.y(), 0)).head<2>()));
  };
  json f = json::array();
  for (const Manhole& m : p.manholes)
    f.push_back({{"kind", "manhole"},
                 {"centre", xy(m.centre)},
                 {"cover_diameter_m", m.coverDiameter},
                 {"gap_m", m.gap},
                 {"gap_depth_m", m.gapDepth},
                 {"frame_width_m", m.frameWidth},
                 {"cover_offset_m", m.coverOffset},
                 {"frame_offset_m", m.frameOffset},
                 {"pattern_height_m", m.patternHeight},
                 {"pattern_period_m", m.patternPeriod}});
  for (const Marking& m : p.markings)
    f.push_back({{"kind", "marking"},
                 {"centre", xy(m.centre)},
                 {"length_m", m.length},
                 {"width_m", m.width},
                 {"angle_rad", m.angle},
                 {"thickness_m", m.thickness},
                 {"reflectance", m.reflectance}});
  if (!every) return f;
  for (std::size_t k = 0; k < p.manholes.size(); ++k) {
    const Manhole& m = p.manholes[k];
    f[k]["shape"] = m.shape == CoverShape::Square ? "square" : "round";
    f[k]["pattern"] = m.pattern == CoverPattern::Plain       ? "plain"
                      : m.pattern == CoverPattern::Chequered ? "chequered"
                      : m.pattern == CoverPattern::Grating   ? "grating"
                                                             : "ribbed";
    f[k]["pattern_line_m"] = m.patternLine;
    f[k]["pattern_angle_rad"] = m.patternAngle;
  }
  for (std::size_t k = 0; k < p.markings.size(); ++k) {
    f[p.manholes.size() + k]["edge_m"] = p.markings[k].edge;
    f[p.manholes.size() + k]["smoothing"] = p.markings[k].smoothing;
  }
  return f;
}

json textureJson(const TextureParams& t) {
  json j = {{"cell_m", t.cell},
            {"field_rms_m", t.fieldRms},
            {"wavelength_min_m", t.wavelengthMin},
            {"wavelength_max_m", t.wavelengthMax},
            {"peak_wavelength_m", t.peakWavelength},
            {"stone_min_m", t.stoneMin},
            {"stone_max_m", t.stoneMax},
            {"stone_cover", t.stoneCover},
            {"stone_exposure", t.stoneExposure},
            {"void_cover", t.voidCover}};
  // Only where used, so that the documents of the rounded, groove-free presets keep their bytes.
  if (t.stoneShape == StoneShape::Chip) j["stone_shape"] = "chip";
  if (t.grooveDepth > 0) {
    j["groove_width_m"] = t.grooveWidth;
    j["groove_depth_m"] = t.grooveDepth;
    j["groove_spacing_min_m"] = t.grooveSpacingMin;
    j["groove_spacing_max_m"] = t.grooveSpacingMax;
  }
  return j;
}

json surfaceJson(const SurfaceParams& p) {
  json swell = {{"waves", json::array()}, {"bumps", json::array()}};
  for (const SwellWave& w : p.swell.waves)
    swell["waves"].push_back({{"amplitude_m", w.amplitude},
                              {"wavelength_m", w.wavelength},
                              {"angle_rad", w.angle},
                              {"phase_rad", w.phase}});
  for (const SwellBump& b : p.swell.bumps)
    swell["bumps"].push_back({{"centre", vec(b.centre)}, {"height_m", b.height}, {"radius_m", b.radius}});
  return {{"width_m", p.width},
          {"length_m", p.length},
          {"cross_slope", p.crossSlope},
          {"crown", p.crown},
          {"grade", p.grade},
          {"sag_m", p.sag},
          {"swell", swell},
          {"footprint_depth_m", p.footprintDepth},
          {"texture", textureJson(p.texture)}};
}

namespace {

template <class Values> json countClasses(const Values& cls) {
  std::map<int, std::size_t> n;
  for (auto c : cls) ++n[static_cast<int>(c)];
  json j = json::object();
  for (auto [c, k] : n) j[std::string(className(static_cast<PointClass>(c)))] = k;
  return j;
}

} // namespace

json classCounts(const std::vector<double>& cls) { return countClasses(cls); }
json classCounts(const std::vector<PointClass>& cls) { return countClasses(cls); }

void writeText(const std::filesystem::path& file, const std::string& text) {
  writeAtomically(file, [&](std::ostream& out) { out << text; });
}

void makeDir(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw Error("synth", dir.string(), {},
                "cannot create the output directory" + (ec ? ": " + ec.message() : ""));
}

} // namespace detail

namespace {

std::string frameName(std::size_t i, const char* suffix) {
  std::string n = std::to_string(i);
  return "frame_" + std::string(n.size() < 3 ? 3 - n.size() : 0, '0') + n + suffix;
}

} // namespace

std::vector<DistressTruth> measureDistresses(const Surface& surface, const TruthParams& params) {
  if (!(params.cell > 0)) throw Error("synth", {}, {}, "truth integration cell must be positive");
  const SurfaceData& d = surface.data();
  std::vector<DistressTruth> out;
  for (std::size_t k = 0; k < d.params.ruts.size(); ++k) out.push_back(measureRut(d, k, params));
  for (std::size_t k = 0; k < d.params.potholes.size(); ++k) out.push_back(measurePothole(d, k, params));
  for (std::size_t k = 0; k < d.params.cracks.size(); ++k) out.push_back(measureCrack(d, k, params));
  std::sort(out.begin(), out.end(),
            [](const DistressTruth& a, const DistressTruth& b) { return a.id < b.id; });
  return out;
}

std::string frameSweepTruthJson(const FrameSweep& sweep) {
  const FrameSweepParams& P = sweep.params;
  const SurfaceParams& sp = sweep.surface.params();
  const CameraParams& c = P.camera;
  json frames = json::array();
  for (std::size_t i = 0; i < sweep.frames.size(); ++i) {
    const Frame& f = sweep.frames[i];
    std::size_t spikes = 0;
    for (auto o : f.outlier) spikes += o;
    frames.push_back({{"file", frameName(i, ".ply")},
                      {"labels", frameName(i, "_labels.ply")},
                      {"transform", matrix(f.cameraToLane)},
                      {"points", f.cloud.size()},
                      {"outliers", spikes},
                      {"class_counts", classCounts(f.cls)}});
  }
  json distresses = json::array();
  for (const auto& t : sweep.distresses)
    distresses.push_back(distressJson(sp, t, RigidTransform::Identity()));
  const double fx = (c.columns / 2.0) / std::tan(c.fovX / 2), fy = (c.rows / 2.0) / std::tan(c.fovY / 2);
  json doc = {{"schema", "pavecloud.synth.frames/1"},
              {"seed", P.seed},
              {"scenario", scenarioName(P.lane.scenario)},
              {"frame", "lane: x across the lane from its left edge, y along it, z up; metres"},
              {"lane",
               {{"width_m", sp.width},
                {"length_m", sp.length},
                {"cross_slope", sp.crossSlope},
                {"grade", sp.grade},
                {"footprint_depth_m", sp.footprintDepth},
                {"texture", textureJson(sp.texture)}}},
              {"camera",
               {{"columns", c.columns},
                {"rows", c.rows},
                {"fov_x_rad", c.fovX},
                {"fov_y_rad", c.fovY},
                {"fx_px", fx},
                {"fy_px", fy},
                {"cx_px", c.columns / 2.0},
                {"cy_px", c.rows / 2.0},
                {"working_distance_m", c.workingDistance},
                {"range_noise_m", c.rangeNoise},
                {"dropout", c.dropout},
                {"edge_dropout", c.edgeDropout},
                {"outliers", c.outliers},
                {"outlier_min_m", c.outlierMin},
                {"outlier_max_m", c.outlierMax}}},
              {"sweep",
               {{"frames", P.sweep.frames},
                {"overlap", P.sweep.overlap},
                {"position_jitter_m", P.sweep.positionJitter},
                {"height_jitter_m", P.sweep.heightJitter},
                {"tilt_jitter_rad", P.sweep.tiltJitter},
                {"yaw_jitter_rad", P.sweep.yawJitter}}},
              {"frames", frames},
              {"distresses", distresses},
              {"features", featuresJson(sp, RigidTransform::Identity(),
                                        P.lane.variety || P.lane.scenario == Scenario::Grating)}};
  if (P.lane.variety) {
    doc["variety"] = true; // drawn by drawFrameSweep
    doc["sweep"]["roll_rad"] = P.sweep.roll;
    doc["sweep"]["pitch_rad"] = P.sweep.pitch;
  }
  return doc.dump(1) + "\n";
}

void writeFrameSweep(const FrameSweep& sweep, const std::filesystem::path& dir) {
  makeDir(dir);
  PlyWriteOptions opt;
  opt.coordinates = ScalarType::Float32;
  json poses = {{"frames", json::array()}};
  for (std::size_t i = 0; i < sweep.frames.size(); ++i) {
    writePly(sweep.frames[i].cloud, dir / frameName(i, ".ply"), opt);
    writePly(frameLabels(sweep.frames[i]), dir / frameName(i, "_labels.ply"), opt);
    poses["frames"].push_back(
        {{"file", frameName(i, ".ply")}, {"transform", matrix(sweep.frames[i].cameraToLane)}});
  }
  writeText(dir / "poses.json", poses.dump(1) + "\n");
  writeText(dir / "truth.json", frameSweepTruthJson(sweep));
}

namespace {

// Road frame (m) → CRS coordinates (in its unit).
Eigen::Affine3d roadToCrs(const RoadSurvey& road) {
  Eigen::Affine3d toCrs(road.roadToWorld);
  if (road.metresPerUnit != 1) toCrs = Eigen::Scaling(1 / road.metresPerUnit) * toCrs;
  return toCrs;
}

// The carriageway's corners in CRS coordinates.
json carriagewayJson(const RoadParams& P, const Eigen::Affine3d& toCrs) {
  json corners = json::array();
  for (auto [x, y] : {std::pair{0.0, 0.0}, {P.width, 0.0}, {P.width, P.length}, {0.0, P.length}})
    corners.push_back(vec(Eigen::Vector2d((toCrs * Eigen::Vector3d(x, y, 0)).head<2>())));
  return corners;
}

// road.distresses are already in CRS coordinates; the shape parameters stay in the road frame.
json roadDistressesJson(const RoadSurvey& road) {
  json distresses = json::array();
  for (const auto& t : road.distresses)
    distresses.push_back(distressJson(road.surface.params(), t, RigidTransform::Identity()));
  return distresses;
}

} // namespace

std::string roadTruthJson(const RoadSurvey& road, RoadFormat format) {
  const RoadParams& P = road.params;
  const SurfaceParams& sp = road.surface.params();
  const bool metres = road.metresPerUnit == 1;
  const Eigen::Affine3d toCrs = roadToCrs(road);
  const Attribute* cls = road.cloud.attribute("class");
  const std::string unit(lengthUnitName(P.units));
  json doc = {
      {"schema", "pavecloud.synth.road/1"},
      {"seed", P.seed},
      {"frame", metres
                    ? "CRS coordinates (m); the road frame has x across from the left kerb, y along, z up"
                    : "CRS coordinates (x, y and z in " + unit +
                          "); measures (depths, lengths, widths, perimeters, areas, volumes) in metres; the "
                          "road frame has x across from the left kerb, y along, z up, in metres"},
      {"crs", {{"epsg", road.cloud.crs.epsg}, {"wkt", road.cloud.crs.wkt}}},
      {"origin", vec(road.cloud.origin)},
      {"road_to_world", matrix(road.roadToWorld)},
      {"road",
       {{"length_m", P.length},
        {"width_m", P.width},
        {"spacing_m", P.spacing},
        {"noise_m", P.noise},
        {"grade", P.grade},
        {"grade_end", P.gradeEnd},
        {"superelevation", P.superelevation},
        {"kerb_height_m", P.kerbHeight},
        {"kerb_width_m", P.kerbWidth},
        {"sidewalk_width_m", P.sidewalkWidth},
        {"wall_height_m", P.wallHeight},
        {"verge_width_m", P.vergeWidth},
        {"azimuth_rad", P.azimuth},
        {"footprint_depth_m", sp.footprintDepth},
        {"texture", textureJson(sp.texture)}}},
      {"carriageway", carriagewayJson(P, toCrs)},
      {"files",
       {{"cloud", format == RoadFormat::Las ? "road.las" : "road.ply"}, {"labels", "road_labels.ply"}}},
      {"points", road.cloud.size()},
      {"class_counts", cls ? classCounts(cls->values) : json::object()},
      {"distresses", roadDistressesJson(road)},
      {"features", featuresJson(sp, toCrs)}};
  if (!metres) {
    doc["units"] = {{"coordinates", unit},
                    {"metres_per_unit", road.metresPerUnit},
                    {"measures", "m, m², m³ (the *_m, *_m2, *_m3 fields)"}};
    doc["road_to_crs"] = matrix(toCrs);
  }
  if (P.variety)
    doc["drawn"] = {{"texture", texturePresetName(P.texture)},
                    {"wall", P.wall},
                    {"kerbs", P.kerbHeight > 0},
                    {"potholes_per_100m", P.potholesPer100m},
                    {"ruts_per_100m", P.rutsPer100m},
                    {"cracks_per_100m", P.cracksPer100m},
                    {"manholes_per_100m", P.manholesPer100m},
                    {"trees_per_100m", P.treesPer100m},
                    {"shrubs_per_100m", P.shrubsPer100m},
                    {"poles_per_100m", P.polesPer100m},
                    {"markings", P.markings},
                    {"density_variation", P.densityVariation}};
  return doc.dump(1) + "\n";
}

void writeRoad(const RoadSurvey& road, const std::filesystem::path& dir, RoadFormat format) {
  makeDir(dir);
  const char* cloudName = format == RoadFormat::Las ? "road.las" : "road.ply";
  if (format == RoadFormat::Las) {
    LasWriteOptions opt;
    opt.minorVersion = 4;
    opt.pointFormat = 0;
    opt.scale = 1e-4;
    writeLas(road.cloud, dir / cloudName,
             opt); // class and distress are not LAS fields: the labels file has them
  } else {
    writePly(road.cloud, dir / cloudName);
  }
  {
    PointCloud labels;
    labels.origin = road.cloud.origin;
    labels.crs = road.cloud.crs;
    labels.x = road.cloud.x;
    labels.y = road.cloud.y;
    labels.z = road.cloud.z;
    for (const char* name : {"class", "distress"})
      if (const Attribute* a = road.cloud.attribute(name)) labels.attributes.push_back(*a);
    writePly(labels, dir / "road_labels.ply");
  }
  writeText(dir / "truth.json", roadTruthJson(road, format));
}

} // namespace pave::synth
