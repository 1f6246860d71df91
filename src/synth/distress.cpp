// Distresses and scenes drawn from a seed: the first paper's three lane scenarios (§3.2).
#include "detail.hpp"

#include <algorithm>
#include <cmath>

namespace pave::synth {

std::string_view scenarioName(Scenario s) {
  switch (s) {
  case Scenario::Smooth: return "smooth";
  case Scenario::Manhole: return "manhole";
  case Scenario::Marking: return "marking";
  case Scenario::Grating: return "grating";
  }
  return "unknown";
}

Scenario parseScenario(std::string_view name) {
  for (auto s : {Scenario::Smooth, Scenario::Manhole, Scenario::Marking, Scenario::Grating})
    if (name == scenarioName(s)) return s;
  throw Error("synth", {}, {},
              "unknown scenario '" + std::string(name) + "' (smooth, manhole, marking or grating)");
}

namespace detail {

constexpr double kTwoPi = 2 * std::numbers::pi;

Rut drawRut(Rng& rng, const DistressRanges& r, int id, double wheelPath, double start, double end) {
  Rut rut;
  rut.id = id;
  rut.wheelPath = wheelPath;
  // The drawn depth is the rut's deepest; the nominal depth varies below it along the rut.
  const double peak = rng.uniform(r.rutDepthMin, r.rutDepthMax);
  rut.depthVariation = rng.uniform(0.1, 0.3);
  rut.depth = peak / (1 + rut.depthVariation);
  rut.width = rng.uniform(r.rutWidthMin, r.rutWidthMax);
  if (rng.chance(r.heaveChance)) {
    rut.heave = rng.uniform(r.heaveMin, r.heaveMax);
    rut.heaveWidth = rng.uniform(0.1, 0.25);
  }
  rut.start = start;
  rut.end = end;
  rut.taper = std::min(0.5, (end - start) / 4);
  rut.widthVariation = rng.uniform(0.05, 0.2);
  rut.wander = rng.uniform(0.01, 0.05);
  rut.variationWavelength = rng.uniform(2.0, 6.0);
  rut.phase = rng.uniform(0, kTwoPi);
  return rut;
}

Pothole drawPothole(Rng& rng, const DistressRanges& r, int id) {
  Pothole h;
  h.id = id;
  h.centre = Eigen::Vector2d::Zero();
  h.diameter = rng.uniform(r.potholeDiameterMin, r.potholeDiameterMax);
  h.depth = rng.uniform(r.potholeDepthMin, r.potholeDepthMax);
  // Walls are steep (broken asphalt edges): a run of 10–40 mm, at most a third of the radius.
  h.wallWidth = std::min(rng.uniform(0.01, 0.04), h.diameter / 6);
  h.bowl = rng.uniform(0.1, 0.5);
  for (std::size_t k = 0; k < 4; ++k) {
    h.lobes[k] = rng.uniform(0.0, 0.12) / (1.0 + 0.5 * static_cast<double>(k));
    h.lobePhases[k] = rng.uniform(0, kTwoPi);
  }
  return h;
}

namespace {

// A meandering polyline from `from` in direction `angle`, vertices every ~20 mm.
std::vector<Eigen::Vector2d> meander(Rng& rng, Eigen::Vector2d from, double angle, double length,
                                     double wiggle) {
  std::vector<Eigen::Vector2d> pts{from};
  const int n = std::max(2, static_cast<int>(std::ceil(length / 0.02)));
  const double step = length / n;
  double a = angle;
  for (int k = 0; k < n; ++k) {
    a += wiggle * (rng.uniform() * 2 - 1) - 0.2 * (a - angle); // a random walk pulled back to the heading
    from += step * Eigen::Vector2d(std::cos(a), std::sin(a));
    pts.push_back(from);
  }
  return pts;
}

} // namespace

namespace {

// A crack's width, depth, length and heading (rad), drawn in that order; no branches yet.
Crack crackSize(Rng& rng, const DistressRanges& r, int id, double& length, double& heading) {
  Crack c;
  c.id = id;
  c.width = rng.uniform(r.crackWidthMin, r.crackWidthMax);
  c.depth = rng.uniform(r.crackDepthMin, r.crackDepthMax);
  length = rng.uniform(r.crackLengthMin, r.crackLengthMax);
  heading = rng.uniform(0, std::numbers::pi);
  return c;
}

} // namespace

Manhole drawManhole(Rng& rng, const CoverRanges& r) {
  Manhole m;
  m.coverDiameter = rng.uniform(r.diameterMin, r.diameterMax);
  m.gap = rng.uniform(0.003, 0.008);
  m.gapDepth = rng.uniform(0.02, 0.04);
  m.frameWidth = rng.uniform(r.frameWidthMin, r.frameWidthMax);
  m.coverOffset = rng.uniform(r.coverOffsetMin, r.coverOffsetMax);
  m.frameOffset = rng.uniform(r.frameOffsetMin, r.frameOffsetMax);
  m.patternAngle = rng.uniform(0, std::numbers::pi / 2);
  return m;
}

Manhole drawVarietyCover(Rng& rng) {
  Manhole m = drawManhole(rng, {.diameterMin = 0.5, .diameterMax = 0.9, .frameWidthMin = 0.03});
  m.shape = rng.chance(0.5) ? CoverShape::Square : CoverShape::Round;
  m.pattern = std::array{CoverPattern::Ribbed, CoverPattern::Chequered, CoverPattern::Plain}[rng.below(3)];
  m.gap = rng.uniform(0.003, 0.020);
  m.gapDepth = rng.uniform(0.005, 0.030);
  m.patternPeriod = rng.uniform(0.03, 0.06);
  m.patternLine = rng.uniform(0.006, 0.012);
  m.patternHeight = rng.uniform(0.002, 0.005);
  return m;
}

Manhole drawGrating(Rng& rng) {
  Manhole m = drawManhole(
      rng, {.diameterMin = 0.3, .diameterMax = 0.6, .frameWidthMin = 0.03, .frameWidthMax = 0.06});
  m.shape = CoverShape::Square;
  m.pattern = CoverPattern::Grating;
  m.gap = rng.uniform(0.003, 0.008);
  m.gapDepth = rng.uniform(0.05, 0.10); // the slots: the gully below
  m.patternPeriod = rng.uniform(0.03, 0.05);
  m.patternLine = rng.uniform(0.008, 0.015); // bars
  m.patternHeight = 0;
  // Bars along the lane or across it, set a little off square.
  m.patternAngle = (rng.chance(0.5) ? 0 : std::numbers::pi / 2) + rng.uniform(-0.05, 0.05);
  return m;
}

Crack drawCrack(Rng& rng, const DistressRanges& r, int id) {
  double length = 0, heading = 0;
  Crack c = crackSize(rng, r, id, length, heading);
  c.taper = std::min(0.05, length / 6);
  const bool straight = rng.chance(0.4);
  c.branches.push_back(
      {meander(rng, Eigen::Vector2d::Zero(), heading, length, straight ? 0.01 : 0.12), 1.0, true});
  if (rng.chance(r.branchChance)) {
    const int branches = 1 + static_cast<int>(rng.below(2));
    for (int b = 0; b < branches; ++b) {
      const auto& main = c.branches.front().points;
      const auto at =
          static_cast<std::size_t>(rng.uniform(0.25, 0.75) * static_cast<double>(main.size() - 1));
      const double side = rng.chance(0.5) ? 1 : -1;
      const double angle = heading + side * rng.uniform(0.5, 1.1);
      c.branches.push_back({meander(rng, main[at], angle, length * rng.uniform(0.25, 0.5), 0.12),
                            rng.uniform(0.5, 0.8), false});
    }
  }
  return c;
}

Crack drawPiecedCrack(Rng& rng, const DistressRanges& r, int id) {
  double length = 0, heading = 0;
  Crack c = crackSize(rng, r, id, length, heading);
  const int pieces = 2 + static_cast<int>(rng.below(4));
  c.taper = std::min(0.03, length / pieces / 6);
  const Eigen::Vector2d along(std::cos(heading), std::sin(heading));
  double at = 0;
  for (int k = 0; k < pieces; ++k) {
    const double piece = length / pieces * rng.uniform(0.6, 1.0);
    c.branches.push_back({meander(rng, at * along, heading, piece, 0.05), rng.uniform(0.8, 1.0), true});
    at += piece + rng.uniform(0.01, 0.06);
  }
  return c;
}

Eigen::AlignedBox2d reach(const Pothole& h) {
  double k = 1;
  for (double a : h.lobes) k += std::abs(a);
  const Eigen::Vector2d e = Eigen::Vector2d::Constant(h.diameter / 2 * k);
  return {h.centre - e, h.centre + e};
}

Eigen::AlignedBox2d reach(const Crack& c) {
  Eigen::AlignedBox2d box;
  for (const auto& b : c.branches)
    for (const auto& p : b.points) box.extend(p);
  const Eigen::Vector2d e = Eigen::Vector2d::Constant(c.width / 2);
  return {box.min() - e, box.max() + e};
}

Eigen::AlignedBox2d reach(const Rut& r, double y0, double y1) {
  const double half = r.width * (1 + r.widthVariation) / 2 + (r.heave > 0 ? r.heaveWidth : 0) + r.wander;
  return {Eigen::Vector2d(r.wheelPath - half, std::max(y0, r.start)),
          Eigen::Vector2d(r.wheelPath + half, std::min(y1, r.end))};
}

void shift(Pothole& h, const Eigen::Vector2d& by) { h.centre += by; }
void shift(Crack& c, const Eigen::Vector2d& by) {
  for (auto& b : c.branches)
    for (auto& p : b.points) p += by;
}

std::optional<Eigen::Vector2d> findPlace(Rng& rng, const Eigen::AlignedBox2d& box,
                                         const Eigen::AlignedBox2d& region,
                                         const std::vector<Eigen::AlignedBox2d>& taken, double gap,
                                         int tries) {
  const Eigen::Vector2d lo = region.min() - box.min(), hi = region.max() - box.max();
  if ((hi - lo).minCoeff() < 0) return std::nullopt;
  for (int t = 0; t < tries; ++t) {
    const Eigen::Vector2d s(rng.uniform(lo.x(), hi.x()), rng.uniform(lo.y(), hi.y()));
    const Eigen::AlignedBox2d placed(box.min() + s, box.max() + s);
    bool clear = true;
    for (const auto& o : taken) {
      const Eigen::AlignedBox2d grown(o.min() - Eigen::Vector2d::Constant(gap),
                                      o.max() + Eigen::Vector2d::Constant(gap));
      if (grown.intersects(placed)) {
        clear = false;
        break;
      }
    }
    if (clear) return s;
  }
  return std::nullopt;
}

void placeCover(Rng& rng, Manhole m, const Eigen::AlignedBox2d& centres, const Eigen::Vector2d& fallback,
                std::vector<Eigen::AlignedBox2d>& taken, SurfaceParams& p) {
  const Eigen::Vector2d reach = Eigen::Vector2d::Constant(manholeReach(m));
  const Eigen::AlignedBox2d box(-reach, reach);
  const auto s =
      findPlace(rng, box, Eigen::AlignedBox2d(centres.min() - reach, centres.max() + reach), taken, 0.02);
  m.centre = s ? *s : fallback;
  taken.emplace_back(box.min() + m.centre, box.max() + m.centre);
  p.manholes.push_back(m);
}

void placePotholesAndCracks(Rng& rng, const DistressRanges& r, int potholes, int cracks,
                            const Eigen::AlignedBox2d& region, double gap,
                            std::vector<Eigen::AlignedBox2d>& taken, int& id, SurfaceParams& p) {
  auto within = [&](double g, int tries) {
    return [&, g, tries](const Eigen::AlignedBox2d& box) {
      return findPlace(rng, box, region, taken, g, tries);
    };
  };
  auto pothole = [&] { return drawPothole(rng, r, id); };
  auto crack = [&] { return drawCrack(rng, r, id); };
  for (int k = 0; k < potholes; ++k) placeInto(p.potholes, id, pothole, within(gap, 200), taken, 1);
  for (int k = 0; k < cracks; ++k) placeInto(p.cracks, id, crack, within(gap, 100), taken, 5);
}

} // namespace detail

using namespace detail;

Swell drawSwell(double amplitude, const Eigen::AlignedBox2d& area, std::uint64_t seed) {
  Swell s;
  if (!(amplitude > 0)) return s;
  Rng rng(key(seed, 0x5e11));
  const int waves = 2 + static_cast<int>(rng.below(2)), bumps = static_cast<int>(rng.below(3));
  double total = 0;
  // Amplitudes ∝ wavelength: a short wave is a small one, so the slopes stay those of a road (< 5 %).
  for (int k = 0; k < waves; ++k) {
    SwellWave w;
    w.wavelength = std::exp(rng.uniform(std::log(0.5), std::log(4.0)));
    w.angle = rng.uniform(0, std::numbers::pi);
    w.phase = rng.uniform(0, kTwoPi);
    w.amplitude = w.wavelength * rng.uniform(0.3, 1.0);
    total += w.amplitude;
    s.waves.push_back(w);
  }
  for (int k = 0; k < bumps; ++k) {
    SwellBump b;
    b.centre = {rng.uniform(area.min().x(), area.max().x()), rng.uniform(area.min().y(), area.max().y())};
    b.radius = std::exp(rng.uniform(std::log(0.125), std::log(1.0))); // σ: wavelengths of 0.5–4 m
    b.height = 4 * b.radius * rng.uniform(0.3, 1.0);
    if (rng.chance(0.5)) b.height = -b.height;
    total += std::abs(b.height);
    s.bumps.push_back(b);
  }
  // Scaled so that the swell never exceeds the amplitude anywhere.
  for (SwellWave& w : s.waves) w.amplitude *= amplitude / total;
  for (SwellBump& b : s.bumps) b.height *= amplitude / total;
  return s;
}

SurfaceParams laneSurface(const LaneParams& lane, std::uint64_t seed) {
  if (!(lane.width > 0 && lane.length > 0))
    throw Error("synth", {}, {}, "lane width and length must be positive");
  if (lane.ruts < 0 || lane.ruts > 2) throw Error("synth", {}, {}, "a lane has 0, 1 or 2 rutted wheel paths");
  if (lane.potholes < 0 || lane.cracks < 0)
    throw Error("synth", {}, {}, "distress counts must be non-negative");
  SurfaceParams p;
  p.width = lane.width;
  p.length = lane.length;
  p.crossSlope = lane.crossSlope;
  p.grade = lane.grade;
  const TexturePreset preset =
      lane.texture.value_or(lane.scenario == Scenario::Smooth ? TexturePreset::Smooth : TexturePreset::Dense);
  p.texture = texturePreset(preset, lane.textureCell);
  p.seed = key(seed, 0x5eed);

  Rng rng(key(seed, 0xd157));
  const Eigen::AlignedBox2d region(Eigen::Vector2d(0.02, 0.02),
                                   Eigen::Vector2d(lane.width - 0.02, lane.length - 0.02));
  std::vector<Eigen::AlignedBox2d> taken;
  int id = 1;
  // Wheel paths: the lane centre ± half the track width (§2.3: ruts form within the wheel paths).
  for (int k = 0; k < lane.ruts; ++k) {
    const double wheelPath =
        lane.width / 2 + (k == 0 ? -1 : 1) * lane.trackWidth / 2 + rng.uniform(-0.1, 0.1);
    Rut r = drawRut(rng, lane.ranges, id++, wheelPath, -1e9, 1e9);
    taken.push_back(reach(r, -p.margin, lane.length + p.margin));
    p.ruts.push_back(r);
  }
  if (lane.scenario == Scenario::Manhole) {
    const Manhole m = lane.variety ? drawVarietyCover(rng) : drawManhole(rng, CoverRanges{});
    // Between the wheel paths if there is room, else at the lane centre over the ruts' edges.
    placeCover(rng, m,
               {Eigen::Vector2d(0.3, lane.length / 2 - 0.1),
                Eigen::Vector2d(lane.width - 0.3, lane.length / 2 + 0.1)},
               {lane.width / 2, lane.length / 2}, taken, p);
  }
  if (lane.scenario == Scenario::Marking) {
    // An edge line along the lane and a diagonal hatch stripe: both raised 1–3 mm, smooth, bright.
    Marking edge;
    edge.width = rng.uniform(0.10, 0.15);
    edge.centre = Eigen::Vector2d(rng.uniform(0.1, 0.35), lane.length / 2);
    edge.length = lane.length + 2 * p.margin + 1.0;
    edge.thickness = rng.uniform(0.001, 0.003);
    p.markings.push_back(edge);
    Marking hatch = edge;
    hatch.width = rng.uniform(0.10, 0.15);
    hatch.angle = rng.uniform(0.6, 1.0) * (rng.chance(0.5) ? 1 : -1);
    hatch.length = 1.2;
    hatch.centre = Eigen::Vector2d(rng.uniform(1.3, lane.width - 1.3), lane.length / 2);
    hatch.thickness = rng.uniform(0.001, 0.003);
    p.markings.push_back(hatch);
    if (lane.variety)
      for (Marking& m : p.markings) {
        m.width = rng.uniform(0.10, 0.30);
        m.thickness = rng.uniform(0.0005, 0.003);
        m.edge = rng.uniform(0.001, 0.008);
        m.smoothing = rng.uniform(0.1, 0.6);
      }
  }
  if (lane.scenario == Scenario::Grating) {
    // A gully grating by one lane edge, where the water runs.
    const Manhole m = drawGrating(rng);
    const double outer = manholeReach(m);
    const double x = rng.chance(0.5) ? 0.25 + outer : lane.width - 0.25 - outer;
    placeCover(
        rng, m,
        {Eigen::Vector2d(x - 0.1, lane.length / 2 - 0.1), Eigen::Vector2d(x + 0.1, lane.length / 2 + 0.1)},
        {x, lane.length / 2}, taken, p);
  }
  placePotholesAndCracks(rng, lane.ranges, lane.potholes, lane.cracks, region, 0.03, taken, id, p);
  return p;
}

} // namespace pave::synth
