// The surface model: base slopes + texture raster + analytic distress and feature shapes, indexed by bins.
#include "detail.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace pave::synth {

std::string_view className(PointClass c) {
  switch (c) {
  case PointClass::NotRoad: return "not_road";
  case PointClass::Intact: return "intact";
  case PointClass::Rut: return "rut";
  case PointClass::Pothole: return "pothole";
  case PointClass::Crack: return "crack";
  }
  return "unknown";
}

std::string_view texturePresetName(TexturePreset p) {
  switch (p) {
  case TexturePreset::Smooth: return "smooth";
  case TexturePreset::Dense: return "dense";
  case TexturePreset::OpenGraded: return "open-graded";
  case TexturePreset::ChipSeal: return "chip-seal";
  case TexturePreset::TinedConcrete: return "tined-concrete";
  case TexturePreset::Worn: return "worn";
  }
  return "unknown";
}

std::vector<std::string> texturePresetNames() {
  std::vector<std::string> names;
  for (auto p : kTexturePresets) names.emplace_back(texturePresetName(p));
  return names;
}

TexturePreset parseTexturePreset(std::string_view name) {
  for (auto p : kTexturePresets)
    if (name == texturePresetName(p)) return p;
  std::string known;
  for (const std::string& n : texturePresetNames()) known += (known.empty() ? "" : ", ") + n;
  throw Error("synth", {}, {}, "unknown texture '" + std::string(name) + "' (" + known + ")");
}

namespace detail {

double swellHeight(const Swell& s, double x, double y) {
  double z = 0;
  for (const SwellWave& w : s.waves)
    z += w.amplitude *
         std::sin(2 * std::numbers::pi / w.wavelength * (x * std::cos(w.angle) + y * std::sin(w.angle)) +
                  w.phase);
  for (const SwellBump& b : s.bumps) {
    const double r2 = (Eigen::Vector2d(x, y) - b.centre).squaredNorm();
    z += b.height * std::exp(-r2 / (2 * b.radius * b.radius));
  }
  return z;
}

double swellCurvature(const Swell& s) {
  double k = 0;
  for (const SwellWave& w : s.waves)
    k += std::abs(w.amplitude) * std::pow(2 * std::numbers::pi / w.wavelength, 2);
  for (const SwellBump& b : s.bumps) k += std::abs(b.height) / (b.radius * b.radius);
  return k;
}

double baseHeight(const SurfaceParams& p, double x, double y) {
  const double cross = p.crown ? -p.crossSlope * std::abs(x - p.width / 2) : -p.crossSlope * x;
  double z = p.elevation + cross + p.grade * y + 0.5 * p.gradeChange * y * y;
  if (p.sag != 0) {
    const double u = 2 * x / p.width - 1;
    z -= p.sag * (1 - u * u);
  }
  if (!p.swell.empty()) z += swellHeight(p.swell, x, y);
  return z;
}

RutTable makeRutTable(const Rut& rut, double y0, double y1) {
  RutTable t;
  t.y0 = y0;
  t.step = std::max(0.002, (y1 - y0) / 200000);
  t.invStep = 1 / t.step;
  const auto n = static_cast<std::size_t>(std::ceil((y1 - y0) / t.step)) + 2;
  t.centre.resize(n);
  t.depth.resize(n);
  t.width.resize(n);
  t.heave.resize(n);
  const double k = 2 * std::numbers::pi / rut.variationWavelength, ph = rut.phase;
  t.minCentre = std::numeric_limits<double>::infinity();
  t.maxCentre = -t.minCentre;
  double maxWidth = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double y = y0 + static_cast<double>(i) * t.step;
    // Two incommensurate sines each, so the changes along the lane do not look periodic.
    const double v1 = 0.6 * std::sin(k * y + ph) + 0.4 * std::sin(k / 0.37 * y + 1.7 * ph + 1);
    const double v2 = 0.6 * std::sin(k * y + ph + 2.1) + 0.4 * std::sin(k / 0.53 * y + 0.6 * ph + 2);
    const double v3 = 0.7 * std::sin(k * y + ph + 4.2) + 0.3 * std::sin(k / 0.29 * y + 2.3 * ph + 3);
    double taper = y >= rut.start && y <= rut.end ? 1.0 : 0.0;
    if (rut.taper > 0)
      taper *= smoothstep((y - rut.start) / rut.taper) * smoothstep((rut.end - y) / rut.taper);
    t.depth[i] = rut.depth * (1 + rut.depthVariation * v1) * taper;
    t.width[i] = rut.width * (1 + rut.widthVariation * v2);
    t.centre[i] = rut.wheelPath + rut.wander * v3;
    t.heave[i] = rut.heave * taper;
    t.minCentre = std::min(t.minCentre, t.centre[i]);
    t.maxCentre = std::max(t.maxCentre, t.centre[i]);
    maxWidth = std::max(maxWidth, t.width[i]);
    t.maxDepth = std::max(t.maxDepth, t.depth[i]);
    t.maxHeave = std::max(t.maxHeave, t.heave[i]);
  }
  t.heaveWidth = rut.heave > 0 ? rut.heaveWidth : 0;
  t.maxHalfWidth = maxWidth / 2 + t.heaveWidth;
  return t;
}

double rutDelta(const RutTable& t, double x, double y, double* ownDepth) {
  *ownDepth = 0;
  double fy = (y - t.y0) * t.invStep;
  const double last = static_cast<double>(t.depth.size() - 2);
  fy = fy < 0 ? 0 : (fy > last ? last : fy);
  const auto k = static_cast<std::size_t>(fy);
  const double f = fy - static_cast<double>(k);
  const double depth = t.depth[k] + f * (t.depth[k + 1] - t.depth[k]);
  const double heave = t.heave[k] + f * (t.heave[k + 1] - t.heave[k]);
  if (depth <= 0 && heave <= 0) return 0;
  const double centre = t.centre[k] + f * (t.centre[k + 1] - t.centre[k]);
  const double width = t.width[k] + f * (t.width[k + 1] - t.width[k]);
  const double u = std::abs(x - centre), half = width / 2;
  if (u < half) {
    const double r = 2 * u / width, s = 1 - r * r;
    *ownDepth = depth * s * s;
    return -*ownDepth;
  }
  if (heave > 0 && u < half + t.heaveWidth) {
    const double q = 2 * (u - half) / t.heaveWidth - 1, s = 1 - q * q;
    return heave * s * s;
  }
  return 0;
}

double potholeDepth(const Pothole& h, double x, double y) {
  const double dx = x - h.centre.x(), dy = y - h.centre.y();
  const double r0 = h.diameter / 2;
  double reach = 1;
  for (double a : h.lobes) reach += std::abs(a);
  const double r2 = dx * dx + dy * dy;
  if (r2 >= r0 * r0 * reach * reach) return 0;
  const double r = std::sqrt(r2), theta = std::atan2(dy, dx);
  double R = 1;
  for (int k = 0; k < 4; ++k)
    R += h.lobes[static_cast<std::size_t>(k)] *
         std::cos((k + 2) * theta + h.lobePhases[static_cast<std::size_t>(k)]);
  R *= r0;
  if (r >= R) return 0;
  const double rho = r / R;
  const double wall = h.wallWidth > 0 ? smoothstep((R - r) / h.wallWidth) : 1.0;
  return h.depth * (1 - h.bowl * rho * rho) * wall;
}

double segmentDepth(const SurfaceParams& p, const CrackSegment& s, double x, double y) {
  const Crack& c = p.cracks[static_cast<std::size_t>(s.crack)];
  const double W = c.width * s.scale;
  const Eigen::Vector2d q(x, y), ab = s.b - s.a;
  const double t = std::clamp((q - s.a).dot(ab) * s.invLen2, 0.0, 1.0);
  const double u = (q - (s.a + t * ab)).norm();
  if (u >= W / 2) return 0;
  const double arc = s.s0 + t * s.len;
  double f = 1;
  if (c.taper > 0) {
    if (s.startFree) f *= smoothstep(arc / c.taper);
    if (s.endFree) f *= smoothstep((s.branchLength - arc) / c.taper);
  }
  const double half = W * f / 2;
  if (u >= half) return 0;
  const double r = u / half;
  return c.depth * s.scale * f * (1 - r * r);
}

double manholeReach(const Manhole& m) {
  const double outer = m.coverDiameter / 2 + m.gap + m.frameWidth;
  return m.shape == CoverShape::Square ? outer * std::sqrt(2.0) : outer;
}

namespace {

// Relative height and reflectance inside a manhole's outer ring; false outside it.
bool manholeAt(const Manhole& m, const Eigen::Vector2d& sinCos, double x, double y, double* rel,
               double* reflectance) {
  const double dx = x - m.centre.x(), dy = y - m.centre.y();
  const double s = sinCos.x(), c = sinCos.y();
  // A square casting's rings are squares along the pattern's axes: the distance is the larger axis one.
  const double r = m.shape == CoverShape::Square
                       ? std::max(std::abs(dx * c + dy * s), std::abs(-dx * s + dy * c))
                       : std::sqrt(dx * dx + dy * dy);
  const double R = m.coverDiameter / 2;
  if (r >= R + m.gap + m.frameWidth) return false;
  if (r < R) {
    const double u = dx * c + dy * s, v = -dx * s + dy * c;
    const double P = m.patternPeriod;
    const double mu = u / P - std::floor(u / P), mv = v / P - std::floor(v / P);
    bool rib = false;
    if (P > 0 && m.pattern == CoverPattern::Ribbed) rib = mu * P < m.patternLine || mv * P < m.patternLine;
    if (P > 0 && m.pattern == CoverPattern::Chequered)
      rib = (mu < 0.5) != (mv < 0.5); // raised squares of P/2
    if (P > 0 && m.pattern == CoverPattern::Grating && mu * P >= m.patternLine) {
      *rel = -m.gapDepth; // a slot between two bars
      *reflectance = 0.05;
      return true;
    }
    *rel = m.coverOffset + (rib ? m.patternHeight : 0);
    *reflectance = m.reflectance * (rib ? 1.3 : 1.0);
  } else if (r < R + m.gap) {
    *rel = -m.gapDepth;
    *reflectance = 0.05;
  } else {
    *rel = m.frameOffset;
    *reflectance = m.reflectance * 1.2;
  }
  return true;
}

// Paint coverage 0..1 of a marking (0.5 on its nominal edge).
double markingCover(const Marking& m, const Eigen::Vector2d& sinCos, double x, double y) {
  const double dx = x - m.centre.x(), dy = y - m.centre.y();
  const double s = sinCos.x(), c = sinCos.y();
  const double along = dx * s + dy * c, across = dx * c - dy * s;
  const double e = m.edge > 0 ? m.edge : 1e-6;
  return smoothstep((m.length / 2 - std::abs(along)) / e + 0.5) *
         smoothstep((m.width / 2 - std::abs(across)) / e + 0.5);
}

Eigen::AlignedBox2d markingBox(const Marking& m) {
  const double s = std::sin(m.angle), c = std::cos(m.angle);
  const double hl = m.length / 2 + m.edge, hw = m.width / 2 + m.edge;
  const double ex = std::abs(s) * hl + std::abs(c) * hw, ey = std::abs(c) * hl + std::abs(s) * hw;
  return {Eigen::Vector2d(m.centre.x() - ex, m.centre.y() - ey),
          Eigen::Vector2d(m.centre.x() + ex, m.centre.y() + ey)};
}

// How far a primitive can lower / raise the surface inside `box`: tight for ruts (smooth, wide, and
// the main cost of the ray march where they are deep) and manholes (only the gap ring is deep).
std::pair<double, double> boundsIn(const SurfaceData& d, const Primitive& q, const Eigen::AlignedBox2d& box) {
  if (q.kind == Kind::Rut) {
    const RutTable& t = d.rutTables[q.index];
    const Rut& rut = d.params.ruts[q.index];
    const double last = static_cast<double>(t.depth.size() - 1);
    const auto k0 =
        static_cast<std::size_t>(std::clamp(std::floor((box.min().y() - t.y0) / t.step), 0.0, last));
    const auto k1 =
        static_cast<std::size_t>(std::clamp(std::ceil((box.max().y() - t.y0) / t.step), 0.0, last));
    double depth = 0, heave = 0, c0 = std::numeric_limits<double>::infinity(), c1 = -c0, w0 = c0, w1 = 0;
    for (std::size_t k = k0; k <= k1; ++k) {
      depth = std::max(depth, t.depth[k]);
      heave = std::max(heave, t.heave[k]);
      c0 = std::min(c0, t.centre[k]);
      c1 = std::max(c1, t.centre[k]);
      w0 = std::min(w0, t.width[k]);
      w1 = std::max(w1, t.width[k]);
    }
    // Distances from the box's x-range to the centre line's range.
    const double uMin = std::max({0.0, box.min().x() - c1, c0 - box.max().x()});
    const double uMax = std::max(std::abs(box.max().x() - c0), std::abs(c1 - box.min().x()));
    double lo = 0, hi = 0;
    if (uMin < w1 / 2) {
      const double c = 1 - (2 * uMin / w1) * (2 * uMin / w1);
      lo = -depth * c * c;
    }
    if (heave > 0 && uMin < w1 / 2 + rut.heaveWidth && uMax > w0 / 2) hi = heave;
    return {lo, hi};
  }
  if (q.kind == Kind::Manhole) {
    const Manhole& m = d.params.manholes[q.index];
    const Eigen::Vector2d near = m.centre.cwiseMax(box.min()).cwiseMin(box.max());
    double rMax = 0;
    for (double x : {box.min().x(), box.max().x()})
      for (double y : {box.min().y(), box.max().y()})
        rMax = std::max(rMax, (Eigen::Vector2d(x, y) - m.centre).norm());
    // A square's ring distance (the larger axis one) lies in [euclidean/√2, euclidean].
    const double rMin = (near - m.centre).norm() / (m.shape == CoverShape::Square ? std::sqrt(2.0) : 1.0);
    const double R = m.coverDiameter / 2;
    // A grating's slots are as deep as its gap, anywhere on the cover.
    const bool gap = (rMin < R + m.gap && rMax >= R) || (m.pattern == CoverPattern::Grating && rMin < R);
    return {gap ? q.lo : std::min({m.coverOffset, m.frameOffset, 0.0}), q.hi};
  }
  return {q.lo, q.hi};
}

void check(bool ok, const std::string& what) {
  if (!ok) throw Error("synth", {}, {}, what);
}

void validate(const SurfaceParams& p) {
  check(p.width > 0 && p.length > 0 && std::isfinite(p.width) && std::isfinite(p.length),
        "surface width and length must be positive");
  check(p.margin >= 0 && std::isfinite(p.margin), "surface margin must be non-negative");
  check(p.binSize > 0, "bin size must be positive");
  check(p.footprintDepth >= 0, "footprint depth must be non-negative");
  check(std::isfinite(p.sag), "sag must be finite");
  for (const SwellWave& w : p.swell.waves)
    check(w.wavelength > 0 && std::isfinite(w.amplitude), "swell wavelengths must be positive");
  for (const SwellBump& b : p.swell.bumps)
    check(b.radius > 0 && std::isfinite(b.height), "swell bump radii must be positive");
  for (const Rut& r : p.ruts)
    check(r.width > 0 && r.depth >= 0 && r.variationWavelength > 0 && r.heaveWidth >= 0,
          "rut " + std::to_string(r.id) + ": width and wavelength must be positive, depth non-negative");
  for (const Pothole& h : p.potholes) {
    double lobes = 0;
    for (double a : h.lobes) lobes += std::abs(a);
    check(h.diameter > 0 && h.depth >= 0 && lobes < 0.9,
          "pothole " + std::to_string(h.id) + ": diameter must be positive and the lobes sum below 0.9");
  }
  for (const Crack& c : p.cracks) {
    check(c.width > 0 && c.depth >= 0 && !c.branches.empty(),
          "crack " + std::to_string(c.id) + ": needs a positive width and at least one branch");
    for (const auto& b : c.branches)
      check(b.points.size() >= 2, "crack " + std::to_string(c.id) + ": a branch needs two points or more");
  }
}

// What the distresses and features listed in one bin do at (x, y), summed in the bin's order: the walk
// that evaluate and heightAt share. A crack is the deepest of its segments, handed on (with the ruts'
// and potholes' own depths) to `own(cls, index, depth)`; a marking, the one of most paint.
struct BinWalk {
  double delta = 0; // m, the distresses' change of the height
  double paint = 0; // the strongest marking's cover, 0..1
  const Marking* marking = nullptr;
  double casting = 0, castingReflectance = 0; // a manhole's relative height, where one was met
};

// The walk; true where it met a manhole's casting, which replaces the asphalt, its texture and any
// distress (the walk stops there, `w.casting` set).
template <class Own>
bool walkBin(const SurfaceData& d, int b, double x, double y, BinWalk& w, const Own& own) {
  const SurfaceParams& p = d.params;
  int crack = -1;
  double crackDepth = 0;
  auto flushCrack = [&] {
    if (crack < 0) return;
    w.delta -= crackDepth;
    own(PointClass::Crack, crack, crackDepth);
    crack = -1;
    crackDepth = 0;
  };
  for (std::uint32_t k = d.binStart[static_cast<std::size_t>(b)];
       k < d.binStart[static_cast<std::size_t>(b) + 1]; ++k) {
    const Primitive& q = d.primitives[d.binItems[k]];
    switch (q.kind) {
    case Kind::Rut: {
      double depth = 0;
      w.delta += rutDelta(d.rutTables[q.index], x, y, &depth);
      own(PointClass::Rut, static_cast<int>(q.index), depth);
      break;
    }
    case Kind::Pothole: {
      const double depth = potholeDepth(p.potholes[q.index], x, y);
      w.delta -= depth;
      own(PointClass::Pothole, static_cast<int>(q.index), depth);
      break;
    }
    case Kind::CrackSegment: {
      const CrackSegment& s = d.segments[q.index];
      if (s.crack != crack) {
        flushCrack();
        crack = s.crack;
      }
      crackDepth = std::max(crackDepth, segmentDepth(p, s, x, y));
      break;
    }
    case Kind::Manhole:
      if (manholeAt(p.manholes[q.index], d.manholeSinCos[q.index], x, y, &w.casting, &w.castingReflectance))
        return true;
      break;
    case Kind::Marking: {
      const double c = markingCover(p.markings[q.index], d.markingSinCos[q.index], x, y);
      if (c > w.paint) {
        w.paint = c;
        w.marking = &p.markings[q.index];
      }
      break;
    }
    }
  }
  flushCrack();
  return false;
}

// The texture under a marking's paint: smoothed by it, raised by its thickness.
double paintedTexture(const BinWalk& w, double tex) {
  return w.marking ? tex * (1 - w.paint * (1 - w.marking->smoothing)) + w.paint * w.marking->thickness : tex;
}

} // namespace

Evaluation evaluate(const SurfaceData& d, double x, double y) {
  const SurfaceParams& p = d.params;
  Evaluation e;
  const double base = baseHeight(p, x, y);
  const double tex = d.texture.bilinear(x, y);
  double reflectance = p.texture.reflectance;
  if (d.textureRms > 0) reflectance *= 1 + 0.5 * std::clamp(tex / (2.5 * d.textureRms), -1.0, 1.0);
  const int b = d.binOf(x, y);
  if (b < 0) {
    e.z = e.intact = base + tex;
    e.reflectance = reflectance;
    return e;
  }
  bool inPothole = false;
  BinWalk w;
  const bool casting = walkBin(d, b, x, y, w, [&](PointClass cls, int index, double own) {
    const auto i = static_cast<std::size_t>(index);
    const int id = cls == PointClass::Rut       ? p.ruts[i].id
                   : cls == PointClass::Pothole ? p.potholes[i].id
                                                : p.cracks[i].id;
    if (cls == PointClass::Pothole) inPothole = inPothole || own > p.footprintDepth;
    if (own > e.bestDepth) {
      e.bestDepth = own;
      e.bestDistress = id;
      e.bestClass = cls;
    }
  });
  if (casting) {
    e = Evaluation{};
    e.z = e.intact = base + w.casting;
    e.feature = Feature::Manhole;
    e.reflectance = w.castingReflectance;
    return e;
  }
  const double texture = paintedTexture(w, tex);
  if (w.marking) {
    reflectance += w.paint * (w.marking->reflectance - reflectance);
    if (w.paint >= 0.5) e.feature = Feature::Marking;
  }
  if (inPothole) reflectance *= 0.75; // exposed, darker base course
  if (e.bestClass == PointClass::Crack && e.bestDepth > p.footprintDepth) reflectance *= 0.5; // shadowed
  e.intact = base + texture;
  e.z = e.intact + w.delta;
  if (e.bestDepth < p.footprintDepth || e.bestDepth <= 0) {
    e.bestClass = PointClass::Intact;
    e.bestDistress = 0;
  }
  e.reflectance = reflectance;
  return e;
}

double heightAt(const SurfaceData& d, double x, double y) {
  const double base = baseHeight(d.params, x, y);
  const double tex = d.texture.bilinear(x, y);
  const int b = d.binOf(x, y);
  if (b < 0) return base + tex;
  BinWalk w;
  if (walkBin(d, b, x, y, w, [](PointClass, int, double) {})) return base + w.casting;
  return base + paintedTexture(w, tex) + w.delta;
}

DistressRef findDistress(const SurfaceParams& p, int id) {
  for (std::size_t i = 0; i < p.ruts.size(); ++i)
    if (p.ruts[i].id == id) return {PointClass::Rut, static_cast<int>(i)};
  for (std::size_t i = 0; i < p.potholes.size(); ++i)
    if (p.potholes[i].id == id) return {PointClass::Pothole, static_cast<int>(i)};
  for (std::size_t i = 0; i < p.cracks.size(); ++i)
    if (p.cracks[i].id == id) return {PointClass::Crack, static_cast<int>(i)};
  return {};
}

} // namespace detail

using namespace detail;

namespace {

void checkIds(const SurfaceParams& p) {
  std::vector<int> ids;
  for (const auto& r : p.ruts) ids.push_back(r.id);
  for (const auto& h : p.potholes) ids.push_back(h.id);
  for (const auto& c : p.cracks) ids.push_back(c.id);
  std::sort(ids.begin(), ids.end());
  for (std::size_t i = 0; i < ids.size(); ++i) {
    check(ids[i] > 0, "distress ids must be positive");
    check(i == 0 || ids[i] != ids[i - 1], "distress id " + std::to_string(ids[i]) + " is used twice");
  }
}

// The texture's range and RMS; the rows' sums of squares are added in row order, so the RMS is the
// same on any thread count.
void measureTexture(SurfaceData& d) {
  const auto [lo, hi] = std::minmax_element(d.texture.v.begin(), d.texture.v.end());
  d.textureLo = *lo;
  d.textureHi = *hi;
  std::vector<double> rows(static_cast<std::size_t>(d.texture.ny));
  tbb::parallel_for(0, d.texture.ny, [&](int j) {
    double s = 0;
    const float* v = &d.texture.v[static_cast<std::size_t>(j) * d.texture.nx];
    for (int i = 0; i < d.texture.nx; ++i) s += static_cast<double>(v[i]) * v[i];
    rows[static_cast<std::size_t>(j)] = s;
  });
  double s = 0;
  for (double r : rows) s += r;
  d.textureRms = std::sqrt(s / static_cast<double>(d.texture.v.size()));
}

// The primitives, each with the box where it can change the surface and how far, in the order a bin
// lists them: ruts, potholes, crack segments, manholes, markings.
void addRutsAndPotholes(SurfaceData& d) {
  const SurfaceParams& p = d.params;
  const double y0 = d.domain.min().y(), y1 = d.domain.max().y();
  for (std::uint32_t i = 0; i < p.ruts.size(); ++i) {
    const Rut& r = p.ruts[i];
    RutTable t = makeRutTable(r, y0, y1);
    const Eigen::AlignedBox2d box(Eigen::Vector2d(t.minCentre - t.maxHalfWidth, std::max(r.start, y0)),
                                  Eigen::Vector2d(t.maxCentre + t.maxHalfWidth, std::min(r.end, y1)));
    d.primitives.push_back({Kind::Rut, i, box, -t.maxDepth, t.maxHeave});
    d.rutTables.push_back(std::move(t));
  }
  for (std::uint32_t i = 0; i < p.potholes.size(); ++i)
    d.primitives.push_back({Kind::Pothole, i, reach(p.potholes[i]), -p.potholes[i].depth, 0});
}

// A crack's branches cut into their segments, each knowing its arc length along the branch (the taper).
void addCrackSegments(SurfaceData& d) {
  const SurfaceParams& p = d.params;
  for (std::size_t c = 0; c < p.cracks.size(); ++c) {
    const Crack& crack = p.cracks[c];
    for (const CrackBranch& br : crack.branches) {
      double total = 0;
      for (std::size_t k = 1; k < br.points.size(); ++k) total += (br.points[k] - br.points[k - 1]).norm();
      double s0 = 0;
      for (std::size_t k = 1; k < br.points.size(); ++k) {
        CrackSegment s;
        s.a = br.points[k - 1];
        s.b = br.points[k];
        s.len = (s.b - s.a).norm();
        s.invLen2 = s.len > 0 ? 1 / (s.len * s.len) : 0;
        s.s0 = s0;
        s.branchLength = total;
        s.startFree = br.startFree;
        s.endFree = true;
        s.scale = br.widthScale;
        s.crack = static_cast<int>(c);
        s0 += s.len;
        const Eigen::Vector2d e = Eigen::Vector2d::Constant(crack.width * br.widthScale / 2);
        Eigen::AlignedBox2d box(s.a.cwiseMin(s.b) - e, s.a.cwiseMax(s.b) + e);
        d.primitives.push_back({Kind::CrackSegment, static_cast<std::uint32_t>(d.segments.size()), box,
                                -crack.depth * br.widthScale, 0});
        d.segments.push_back(s);
      }
    }
  }
}

void addManholesAndMarkings(SurfaceData& d) {
  const SurfaceParams& p = d.params;
  for (const Manhole& m : p.manholes)
    d.manholeSinCos.emplace_back(std::sin(m.patternAngle), std::cos(m.patternAngle));
  for (const Marking& m : p.markings) d.markingSinCos.emplace_back(std::sin(m.angle), std::cos(m.angle));
  for (std::uint32_t i = 0; i < p.manholes.size(); ++i) {
    const Manhole& m = p.manholes[i];
    const Eigen::Vector2d e = Eigen::Vector2d::Constant(manholeReach(m));
    d.primitives.push_back({Kind::Manhole, i, Eigen::AlignedBox2d(m.centre - e, m.centre + e),
                            std::min({-m.gapDepth, m.coverOffset, m.frameOffset, 0.0}),
                            std::max({m.coverOffset + m.patternHeight, m.frameOffset, 0.0})});
  }
  for (std::uint32_t i = 0; i < p.markings.size(); ++i)
    d.primitives.push_back(
        {Kind::Marking, i, markingBox(p.markings[i]), 0, std::max(0.0, p.markings[i].thickness)});
}

// The bins (inclusive ranges) a box touches.
struct BinRange {
  int bx0, bx1, by0, by1;
};
BinRange binsOf(const SurfaceData& d, const Eigen::AlignedBox2d& box) {
  return {std::max(0, static_cast<int>(std::floor((box.min().x() - d.bx0) / d.bin))),
          std::min(d.nbx - 1, static_cast<int>(std::floor((box.max().x() - d.bx0) / d.bin))),
          std::max(0, static_cast<int>(std::floor((box.min().y() - d.by0) / d.bin))),
          std::min(d.nby - 1, static_cast<int>(std::floor((box.max().y() - d.by0) / d.bin)))};
}

// The bin index (CSR): counted, then filled, primitives in their order within each bin.
void indexBins(SurfaceData& d) {
  const SurfaceParams& p = d.params;
  d.bin = p.binSize;
  d.invBin = 1 / p.binSize;
  d.bx0 = d.domain.min().x();
  d.by0 = d.domain.min().y();
  d.nbx = std::max(1, static_cast<int>(std::ceil(d.domain.sizes().x() / d.bin)));
  d.nby = std::max(1, static_cast<int>(std::ceil(d.domain.sizes().y() / d.bin)));
  const std::size_t nbins = static_cast<std::size_t>(d.nbx) * static_cast<std::size_t>(d.nby);
  check(nbins < 200000000, "too many index bins; use a larger bin size");
  d.binStart.assign(nbins + 1, 0);
  for (const Primitive& q : d.primitives) {
    const BinRange r = binsOf(d, q.box);
    for (int by = r.by0; by <= r.by1; ++by)
      for (int bx = r.bx0; bx <= r.bx1; ++bx) ++d.binStart[static_cast<std::size_t>(by) * d.nbx + bx + 1];
  }
  for (std::size_t k = 0; k < nbins; ++k) d.binStart[k + 1] += d.binStart[k];
  d.binItems.resize(d.binStart[nbins]);
  std::vector<std::uint32_t> fill(d.binStart.begin(), d.binStart.end() - 1);
  for (std::uint32_t qi = 0; qi < d.primitives.size(); ++qi) {
    const BinRange r = binsOf(d, d.primitives[qi].box);
    for (int by = r.by0; by <= r.by1; ++by)
      for (int bx = r.bx0; bx <= r.bx1; ++bx)
        d.binItems[fill[static_cast<std::size_t>(by) * d.nbx + bx]++] = qi;
  }
}

// The base surface's range over the cell [xa, xb] × [ya, yb]. The base is linear in x on either side
// of the crown: its extremes are at the corners and the crown, and at the vertical curve's extreme.
void baseRange(const SurfaceParams& p, double xa, double xb, double ya, double yb, double& lo, double& hi) {
  lo = std::numeric_limits<double>::infinity();
  hi = -lo;
  const bool crownInside = p.crown && xa < p.width / 2 && p.width / 2 < xb;
  for (double x : {xa, xb, crownInside ? p.width / 2 : xa})
    for (double y : {ya, yb}) {
      const double z = baseHeight(p, x, y);
      lo = std::min(lo, z);
      hi = std::max(hi, z);
    }
  if (p.gradeChange != 0) {
    const double ye = -p.grade / p.gradeChange;
    if (ya < ye && ye < yb)
      for (double x : {xa, xb}) {
        lo = std::min(lo, baseHeight(p, x, ye));
        hi = std::max(hi, baseHeight(p, x, ye));
      }
  }
}

// The texture raster's range over the nodes around the cell [xa, xb] × [ya, yb] (and zero).
void textureRange(const Raster& t, double xa, double xb, double ya, double yb, float& lo, float& hi) {
  const int i0 = std::clamp(static_cast<int>(std::floor((xa - t.x0) / t.cell)) - 1, 0, t.nx - 1);
  const int i1 = std::clamp(static_cast<int>(std::ceil((xb - t.x0) / t.cell)) + 1, 0, t.nx - 1);
  const int j0 = std::clamp(static_cast<int>(std::floor((ya - t.y0) / t.cell)) - 1, 0, t.ny - 1);
  const int j1 = std::clamp(static_cast<int>(std::ceil((yb - t.y0) / t.cell)) + 1, 0, t.ny - 1);
  lo = 0;
  hi = 0;
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      lo = std::min(lo, t.at(i, j));
      hi = std::max(hi, t.at(i, j));
    }
}

// Conservative height bounds per bin, for the ray march. The sag and the swell are curved: a bin's
// corners bound them within κ·(dx² + dy²)/8 (bilinear interpolation's error), here twice that.
void boundBins(SurfaceData& d) {
  const SurfaceParams& p = d.params;
  const std::size_t nbins = static_cast<std::size_t>(d.nbx) * static_cast<std::size_t>(d.nby);
  d.binLo.assign(nbins, 0);
  d.binHi.assign(nbins, 0);
  const double curved = swellCurvature(p.swell) + 8 * std::abs(p.sag) / (p.width * p.width);
  const double bend = curved * d.bin * d.bin / 2;
  tbb::parallel_for(0, d.nby, [&](int by) {
    for (int bx = 0; bx < d.nbx; ++bx) {
      const double xa = d.bx0 + bx * d.bin, xb = xa + d.bin, ya = d.by0 + by * d.bin, yb = ya + d.bin;
      double bLo, bHi;
      baseRange(p, xa, xb, ya, yb, bLo, bHi);
      float tLo, tHi;
      textureRange(d.texture, xa, xb, ya, yb, tLo, tHi);
      double lo = 0, hi = 0;
      const std::size_t b = static_cast<std::size_t>(by) * d.nbx + bx;
      const Eigen::AlignedBox2d cellBox(Eigen::Vector2d(xa, ya), Eigen::Vector2d(xb, yb));
      for (std::uint32_t k = d.binStart[b]; k < d.binStart[b + 1]; ++k) {
        const auto [l, h] = boundsIn(d, d.primitives[d.binItems[k]], cellBox);
        lo += l;
        hi += h;
      }
      if (bend > 0) {
        bLo -= bend;
        bHi += bend;
      }
      d.binLo[b] = static_cast<float>(bLo + tLo + lo - 1e-5);
      d.binHi[b] = static_cast<float>(bHi + tHi + hi + 1e-5);
    }
  });
  d.zLo = *std::min_element(d.binLo.begin(), d.binLo.end());
  d.zHi = *std::max_element(d.binHi.begin(), d.binHi.end());
}

} // namespace

Surface makeSurface(const SurfaceParams& params) {
  validate(params);
  checkIds(params);
  auto d = std::make_shared<SurfaceData>();
  d->params = params;
  const SurfaceParams& p = d->params;
  d->domain = Eigen::AlignedBox2d(Eigen::Vector2d(-p.margin, -p.margin),
                                  Eigen::Vector2d(p.width + p.margin, p.length + p.margin));
  d->texture = renderTexture(p.texture, d->domain, key(p.seed, 0x7e));
  measureTexture(*d);
  addRutsAndPotholes(*d);
  addCrackSegments(*d);
  addManholesAndMarkings(*d);
  indexBins(*d);
  boundBins(*d);
  return Surface(std::move(d));
}

const SurfaceParams& Surface::params() const { return data_->params; }
double Surface::height(double x, double y) const { return heightAt(*data_, x, y); }
double Surface::baseHeight(double x, double y) const { return detail::baseHeight(data_->params, x, y); }
double Surface::intactHeight(double x, double y) const { return evaluate(*data_, x, y).intact; }
double Surface::minHeight() const { return data_->zLo; }
double Surface::maxHeight() const { return data_->zHi; }
Eigen::AlignedBox2d Surface::domain() const { return data_->domain; }

SurfacePoint Surface::sample(double x, double y) const {
  const Evaluation e = evaluate(*data_, x, y);
  return {e.z, e.bestClass, e.bestDistress, e.feature, static_cast<float>(e.reflectance)};
}

double Surface::distressDepth(int id, double x, double y) const {
  const SurfaceData& d = *data_;
  const int b = d.binOf(x, y);
  if (b < 0) return 0;
  double depth = 0;
  for (std::uint32_t k = d.binStart[static_cast<std::size_t>(b)];
       k < d.binStart[static_cast<std::size_t>(b) + 1]; ++k) {
    const Primitive& q = d.primitives[d.binItems[k]];
    if (q.kind == Kind::Rut && d.params.ruts[q.index].id == id) {
      double own = 0;
      rutDelta(d.rutTables[q.index], x, y, &own);
      depth = std::max(depth, own);
    } else if (q.kind == Kind::Pothole && d.params.potholes[q.index].id == id) {
      depth = std::max(depth, potholeDepth(d.params.potholes[q.index], x, y));
    } else if (q.kind == Kind::CrackSegment &&
               d.params.cracks[static_cast<std::size_t>(d.segments[q.index].crack)].id == id) {
      depth = std::max(depth, segmentDepth(d.params, d.segments[q.index], x, y));
    }
  }
  return depth;
}

} // namespace pave::synth
