// A stitched lane section by another model (docs/synth.md): a z-up cloud of a lane at ~1 mm, sampled
// from the surface directly (no ray casting), with its truth.
#include "detail.hpp"
#include "truth_json.hpp"

#include "pave/io.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>

namespace pave::synth {

using namespace detail;
using nlohmann::json;

namespace {

using Box = Eigen::AlignedBox2d;

// A cast-iron cover: round or square, ribbed, chequered or plain, sunk or standing proud a little.
Manhole drawCover(Rng& rng) {
  Manhole m = drawManhole(rng, CoverRanges{0.55, 0.8, -0.01, 0.003, -0.003, 0.001, 0.04, 0.08});
  m.shape = rng.chance(0.35) ? CoverShape::Square : CoverShape::Round;
  m.pattern = std::array{CoverPattern::Ribbed, CoverPattern::Chequered, CoverPattern::Plain}[rng.below(3)];
  m.patternHeight = rng.uniform(0.002, 0.005);
  m.patternPeriod = rng.uniform(0.03, 0.06);
  m.patternLine = rng.uniform(0.005, 0.012);
  return m;
}

// A painted line: along the lane near an edge, across it, or a diagonal hatch; soft edges.
Marking drawMarking(Rng& rng, double width, double length) {
  Marking m;
  m.width = rng.uniform(0.1, 0.3);
  m.thickness = rng.uniform(0.0005, 0.003);
  m.edge = rng.uniform(0.002, 0.01);
  m.smoothing = rng.uniform(0.2, 0.5);
  switch (rng.below(3)) {
  case 0: {
    const double inset = rng.uniform(0.1, 0.4);
    m.centre = {rng.chance(0.5) ? inset : width - inset, length / 2};
    m.length = length + 1;
    break;
  }
  case 1:
    m.angle = std::numbers::pi / 2;
    m.length = width * rng.uniform(0.4, 1.0);
    m.centre = {width / 2 + rng.uniform(-0.5, 0.5) * (width - m.length), rng.uniform(0.3, length - 0.3)};
    break;
  default:
    m.angle = rng.uniform(0.6, 1.0);
    if (rng.chance(0.5)) m.angle = -m.angle;
    m.length = rng.uniform(1.0, 2.0);
    m.centre = {rng.uniform(0.5, width - 0.5), rng.uniform(0.3, length - 0.3)};
    break;
  }
  return m;
}

} // namespace

SectionDraw drawSection(const SectionParams& P) {
  Rng rng(key(P.seed, 0x5ec7));
  SectionDraw d;
  d.ranges = DistressRanges{.rutDepthMin = 0.003,
                            .rutDepthMax = 0.015,
                            .rutWidthMin = 0.3,
                            .rutWidthMax = 0.8,
                            .potholeDiameterMin = 0.15,
                            .potholeDiameterMax = 0.5,
                            .crackLengthMin = 0.3,
                            .crackLengthMax = 0.8};
  d.manhole = rng.chance(0.5);
  d.marking = !d.manhole;
  if (P.variety) {
    d.texture = kTexturePresets[rng.below(kTexturePresets.size())];
    d.crown = rng.chance(0.25);
    d.crossFall = d.crown ? rng.uniform(0.01, 0.03) : rng.uniform(0, 0.04);
    d.sag = rng.uniform(0, 0.005);
    d.swell = rng.chance(0.7) ? rng.uniform(0, 0.01) : 0;
    d.noise = rng.uniform(0.0001, 0.0003);
    d.dropout = rng.uniform(0.005, 0.05);
    d.trackWidth = rng.uniform(1.6, 2.0);
    d.ruts = static_cast<int>(rng.below(3));
    d.potholes = static_cast<int>(rng.below(3));
    d.cracks = static_cast<int>(rng.below(4));
    d.manhole = rng.chance(0.3);
    d.marking = rng.chance(0.3);
    d.ranges.rutDepthMax = 0.04;
    d.ranges.rutWidthMax = 1.0;
    d.ranges.potholeDiameterMax = 0.6;
    d.ranges.crackLengthMax = 1.5;
  }
  if (P.texture) d.texture = *P.texture;
  if (P.noise) d.noise = *P.noise;
  if (P.dropout) d.dropout = *P.dropout;
  if (!(d.noise >= 0 && d.noise < 0.01)) throw Error("synth", {}, {}, "section noise must be 0–10 mm");
  if (!(d.dropout >= 0 && d.dropout < 1)) throw Error("synth", {}, {}, "section dropout must be in [0, 1)");
  return d;
}

namespace {

void checkSection(const SectionParams& P) {
  if (!(P.width >= 0.5 && P.length >= 0.5 && std::isfinite(P.width) && std::isfinite(P.length)))
    throw Error("synth", {}, {}, "section width and length must be at least 0.5 m");
  if (!(P.spacing >= 0.0002 && P.spacing <= 0.05))
    throw Error("synth", {}, {}, "section spacing must be 0.2–50 mm");
  if (P.width * P.length / (P.spacing * P.spacing) > 4e8)
    throw Error("synth", {}, {}, "too many points (over 400 million); use a larger spacing");
}

// The cover between the wheel paths where there is room, else anywhere in the lane clear of the
// potholes and cracks, over the ruts' edges (the casting interrupts a rut).
void placeCover(Rng& rng, const std::array<double, 2>& paths, std::vector<Box>& taken, SurfaceParams& sp) {
  Manhole m = drawCover(rng);
  const double outer = manholeReach(m);
  const Box box(Eigen::Vector2d::Constant(-outer), Eigen::Vector2d::Constant(outer));
  auto at = findPlace(rng, box, Box(Eigen::Vector2d(paths[0], 0), Eigen::Vector2d(paths[1], sp.length)),
                      taken, 0.02);
  const std::vector<Box> others(taken.begin() + static_cast<std::ptrdiff_t>(sp.ruts.size()), taken.end());
  if (!at)
    at =
        findPlace(rng, box, Box(Eigen::Vector2d::Zero(), Eigen::Vector2d(sp.width, sp.length)), others, 0.02);
  if (at) {
    m.centre = *at;
    taken.emplace_back(box.min() + *at, box.max() + *at);
    sp.manholes.push_back(m);
  }
}

// The lane's distresses and features: ruts in the wheel paths, the marking, potholes and cracks between
// the wheel paths or (with variety, 40 %) beside them; then the cover.
void placeSectionDistresses(const SectionParams& P, const SectionDraw& d, SurfaceParams& sp) {
  const double W = sp.width, L = sp.length;
  Rng rng(key(P.seed, 0xd157));
  std::vector<Box> taken;
  int id = 1;
  const std::array<double, 2> paths{W / 2 - d.trackWidth / 2, W / 2 + d.trackWidth / 2};
  const std::size_t onePath = rng.below(2); // the path a single rut follows
  for (int k = 0; k < d.ruts; ++k) {
    const double path = paths[d.ruts == 1 ? onePath : static_cast<std::size_t>(k)];
    const Rut r = drawRut(rng, d.ranges, id++, path + rng.uniform(-0.1, 0.1), -1e9, 1e9);
    taken.push_back(reach(r, -sp.margin, L + sp.margin));
    sp.ruts.push_back(r);
  }
  if (d.marking) sp.markings.push_back(drawMarking(rng, W, L)); // the paint follows whatever it crosses
  const Box between(Eigen::Vector2d(paths[0] + 0.2, 0.03), Eigen::Vector2d(paths[1] - 0.2, L - 0.03));
  const Box left(Eigen::Vector2d(0.03, 0.03), Eigen::Vector2d(paths[0] - 0.2, L - 0.03));
  const Box right(Eigen::Vector2d(paths[1] + 0.2, 0.03), Eigen::Vector2d(W - 0.03, L - 0.03));
  auto where = [&](int tries) {
    return [&, tries](const Box& b) {
      const double u = rng.uniform();
      const Box& region = !P.variety || u < 0.6 ? between : u < 0.8 ? left : right;
      return findPlace(rng, b, region, taken, 0.03, tries);
    };
  };
  auto pothole = [&] { return drawPothole(rng, d.ranges, id); };
  for (int k = 0; k < d.potholes; ++k) placeInto(sp.potholes, id, pothole, where(200), taken, 3);
  for (int k = 0; k < d.cracks; ++k) {
    // Meandering or straight, in pieces along one line, or branching.
    const auto kind = P.variety ? rng.below(3) : 0;
    DistressRanges ranges = d.ranges;
    ranges.branchChance = kind == 2 ? 1.0 : 0.3;
    auto draw = [&] { return kind == 1 ? drawPiecedCrack(rng, ranges, id) : drawCrack(rng, ranges, id); };
    placeInto(sp.cracks, id, draw, where(100), taken, 5);
  }
  if (d.manhole) placeCover(rng, paths, taken, sp);
}

} // namespace

Section makeSection(const SectionParams& P) {
  checkSection(P);
  Section out;
  out.params = P;
  out.draw = drawSection(P);
  const SectionDraw& d = out.draw;
  const double W = P.width, L = P.length;
  SurfaceParams sp;
  sp.width = W;
  sp.length = L;
  sp.margin = 0.02;
  sp.crossSlope = d.crossFall;
  sp.crown = d.crown;
  sp.sag = d.sag;
  sp.texture = texturePreset(d.texture, P.textureCell);
  sp.seed = key(P.seed, 0x5eed);
  sp.swell = drawSwell(d.swell, Box(Eigen::Vector2d::Zero(), Eigen::Vector2d(W, L)), key(P.seed, 0x5e11));
  placeSectionDistresses(P, d, sp);
  out.surface = makeSurface(sp);
  const Surface& surface = out.surface;

  // A jittered grid; each node's draws (jitter, dropout, noise) from (seed, node).
  const double s = P.spacing;
  const long nx = static_cast<long>(std::ceil(W / s)), ny = static_cast<long>(std::ceil(L / s));
  const std::uint64_t seedGrid = key(P.seed, 0x96d);
  auto node = [&](long i, long j, Rng& r, Eigen::Vector2d& at) {
    at = {(i + 0.5 + 0.8 * (r.uniform() - 0.5)) * s, (j + 0.5 + 0.8 * (r.uniform() - 0.5)) * s};
    return r.uniform() >= d.dropout && at.x() < W && at.y() < L;
  };
  const std::vector<std::size_t> rowStart = keptPerRow(nx, ny, seedGrid, node);
  const std::size_t n = rowStart.back();
  PointCloud& cloud = out.cloud;
  cloud.coordinateType = ScalarType::Float32;
  cloud.resize(n);
  out.cls.resize(n);
  out.distress.resize(n);
  out.feature.resize(n);
  writeKept(nx, ny, seedGrid, rowStart, node, [&](std::size_t k, const Eigen::Vector2d& at, Rng& r) {
    const SurfacePoint p = surface.sample(at.x(), at.y());
    cloud.x[k] = static_cast<float>(at.x());
    cloud.y[k] = static_cast<float>(at.y());
    cloud.z[k] = static_cast<float>(p.z + d.noise * r.normal());
    out.cls[k] = p.cls;
    out.distress[k] = p.distress;
    out.feature[k] = p.feature;
  });
  out.distresses = measureDistresses(surface, P.truth);
  return out;
}

std::string sectionTruthJson(const Section& section) {
  const SectionDraw& d = section.draw;
  const SurfaceParams& sp = section.surface.params();
  json distresses = json::array();
  for (const DistressTruth& t : section.distresses)
    distresses.push_back(distressJson(sp, t, RigidTransform::Identity()));
  json doc = {{"schema", "pavecloud.synth.section/1"},
              {"seed", section.params.seed},
              {"variety", section.params.variety},
              {"frame", "lane: x across the lane from its left edge, y along it, z up; metres"},
              {"files", {{"cloud", "section.ply"}, {"labels", "section_labels.ply"}}},
              {"points", section.cloud.size()},
              {"spacing_m", section.params.spacing},
              {"drawn",
               {{"texture", texturePresetName(d.texture)},
                {"cross_fall", d.crossFall},
                {"crown", d.crown},
                {"sag_m", d.sag},
                {"swell_m", d.swell},
                {"noise_m", d.noise},
                {"dropout", d.dropout},
                {"track_width_m", d.trackWidth},
                {"ruts", d.ruts},
                {"potholes", d.potholes},
                {"cracks", d.cracks},
                {"manhole", d.manhole},
                {"marking", d.marking}}},
              {"surface", surfaceJson(sp)},
              {"class_counts", classCounts(section.cls)},
              {"distresses", distresses},
              {"features", featuresJson(sp, RigidTransform::Identity(), true)}};
  return doc.dump(1) + "\n";
}

void writeSection(const Section& section, const std::filesystem::path& dir) {
  makeDir(dir);
  PlyWriteOptions opt;
  opt.coordinates = ScalarType::Float32;
  writePly(section.cloud, dir / "section.ply", opt);
  PointCloud labels;
  labels.coordinateType = ScalarType::Float32;
  labels.x = section.cloud.x;
  labels.y = section.cloud.y;
  labels.z = section.cloud.z;
  for (const char* name : {"class", "distress"}) labels.addAttribute(name, ScalarType::Int32);
  labels.addAttribute("feature", ScalarType::UInt8);
  auto& cls = labels.attributes[0].values;
  auto& distress = labels.attributes[1].values;
  auto& feature = labels.attributes[2].values;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    cls[i] = static_cast<double>(section.cls[i]);
    distress[i] = section.distress[i];
    feature[i] = static_cast<double>(section.feature[i]);
  }
  writePly(labels, dir / "section_labels.ply", opt);
  writeText(dir / "truth.json", sectionTruthJson(section));
}

} // namespace pave::synth
