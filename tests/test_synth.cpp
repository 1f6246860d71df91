// Synthetic pavements (issue 3): the ground truth is self-consistent, oracles for the ray caster and
// the measurements, and the same seed gives the same bytes.
#include "paths.hpp"
#include "pave/io.hpp"
#include "pave/synth.hpp"

#include "dir_bytes.hpp"
#include "scratch.hpp"
#include "synth/detail.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <numbers>
#include <random>
#include <set>

namespace fs = std::filesystem;
using namespace pave;
using namespace pave::synth;

namespace {

// A small sweep that keeps the tests fast: a 1.2 m lane, two 160 × 128 frames, both wheel paths rutted.
FrameSweepParams smallSweep(std::uint64_t seed, Scenario scenario = Scenario::Smooth) {
  FrameSweepParams p;
  p.seed = seed;
  p.lane.scenario = scenario;
  p.lane.width = 1.2;
  p.lane.textureCell = 0.001;
  p.lane.trackWidth = 0.6;
  p.lane.ranges.rutWidthMin = 0.25;
  p.lane.ranges.rutWidthMax = 0.35;
  p.lane.ranges.rutDepthMin = 0.01;
  p.lane.ranges.potholeDiameterMax = 0.25;
  p.lane.ranges.crackLengthMax = 0.3;
  p.camera.columns = 160;
  p.camera.rows = 128;
  p.sweep.frames = 2;
  return p;
}

using test::dirBytes;
using test::readBytes;

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// A square cover of `pattern` at `centre`.
Manhole squareCover(const Eigen::Vector2d& centre, CoverPattern pattern) {
  Manhole m;
  m.centre = centre;
  m.shape = CoverShape::Square;
  m.pattern = pattern;
  return m;
}

// At 50000 random points of `area`: the ray march's lean height is the full evaluation's, and the
// surface index's bounds hold it.
void expectIndexBoundsHold(const Surface& s, const Eigen::AlignedBox2d& area, std::uint64_t seed) {
  const detail::SurfaceData& d = s.data();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(area.min().x(), area.max().x()),
      uy(area.min().y(), area.max().y());
  for (int k = 0; k < 50000; ++k) {
    const double x = ux(rng), y = uy(rng);
    ASSERT_EQ(s.height(x, y), s.sample(x, y).z);
    const int b = d.binOf(x, y);
    if (b < 0) continue;
    ASSERT_GE(s.height(x, y), d.binLo[static_cast<std::size_t>(b)]) << x << ", " << y;
    ASSERT_LE(s.height(x, y), d.binHi[static_cast<std::size_t>(b)]) << x << ", " << y;
  }
}

SurfaceParams flatLane(double width = 1.0, double length = 1.0) {
  SurfaceParams p;
  p.width = width;
  p.length = length;
  p.texture = texturePreset(TexturePreset::Dense, 0.001);
  return p;
}

} // namespace

TEST(SynthSurface, SameSeedSameHeightsDifferentSeedDifferent) {
  SurfaceParams p = flatLane(0.5, 0.5);
  const Surface a = makeSurface(p), b = makeSurface(p);
  p.seed = 2;
  const Surface c = makeSurface(p);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, 0.5);
  int differ = 0;
  for (int k = 0; k < 1000; ++k) {
    const double x = u(rng), y = u(rng);
    EXPECT_EQ(a.height(x, y), b.height(x, y));
    differ += a.height(x, y) != c.height(x, y);
  }
  EXPECT_GT(differ, 990);
}

// height() is the ray march's lean path; sample() the full one: they must agree everywhere.
TEST(SynthSurface, HeightAgreesWithSampleOverEveryFeature) {
  for (Scenario sc : {Scenario::Smooth, Scenario::Manhole, Scenario::Marking}) {
    LaneParams lane;
    lane.scenario = sc;
    lane.textureCell = 0.002;
    lane.ranges.heaveChance = 1;
    const Surface s = makeSurface(laneSurface(lane, 3));
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> ux(-0.2, 3.95), uy(-0.2, 0.8);
    for (int k = 0; k < 20000; ++k) {
      const double x = ux(rng), y = uy(rng);
      ASSERT_EQ(s.height(x, y), s.sample(x, y).z) << scenarioName(sc) << " at " << x << ", " << y;
    }
  }
}

TEST(SynthSurface, TextureRmsGrowsFromSmoothToOpenGraded) {
  double previous = 0;
  for (auto preset : {TexturePreset::Smooth, TexturePreset::Dense, TexturePreset::OpenGraded}) {
    SurfaceParams p = flatLane(0.4, 0.4);
    p.texture = texturePreset(preset, 0.0005);
    const Surface s = makeSurface(p);
    double sum2 = 0;
    int n = 0;
    for (double y = 0; y < 0.4; y += 0.0013)
      for (double x = 0; x < 0.4; x += 0.0013, ++n) sum2 += std::pow(s.height(x, y) - s.baseHeight(x, y), 2);
    const double rms = std::sqrt(sum2 / n);
    EXPECT_GT(rms, 0.0002) << texturePresetName(preset); // 0.2–2 mm of the issue, plus the stones
    EXPECT_LT(rms, 0.003) << texturePresetName(preset);
    EXPECT_GT(rms, previous * 1.3) << texturePresetName(preset);
    previous = rms;
  }
}

// Oracle: a cylinder-shaped pothole (no lobes, vertical wall, flat bottom) has closed-form measures.
TEST(SynthTruth, CylindricalPotholeMatchesClosedForm) {
  SurfaceParams p = flatLane();
  Pothole h;
  h.id = 4;
  h.centre = {0.5, 0.5};
  h.diameter = 0.4;
  h.depth = 0.05;
  h.wallWidth = 0;
  h.bowl = 0;
  p.potholes.push_back(h);
  const auto truth = measureDistresses(makeSurface(p));
  ASSERT_EQ(truth.size(), 1u);
  const DistressTruth& t = truth[0];
  const double R = 0.2;
  EXPECT_EQ(t.id, 4);
  EXPECT_EQ(t.cls, PointClass::Pothole);
  EXPECT_NEAR(t.maxDepth, 0.05, 1e-12);
  EXPECT_NEAR(t.area, std::numbers::pi * R * R, 0.002 * std::numbers::pi * R * R);
  EXPECT_NEAR(t.volume, std::numbers::pi * R * R * 0.05, 0.002 * std::numbers::pi * R * R * 0.05);
  EXPECT_NEAR(t.perimeter, 2 * std::numbers::pi * R, 0.01 * 2 * std::numbers::pi * R);
  EXPECT_NEAR(t.diameter, 2 * R, 0.001);
  EXPECT_NEAR(t.width, 2 * R, 0.001);
  EXPECT_NEAR(t.centroid.x(), 0.5, 1e-3);
  EXPECT_NEAR(t.centroid.y(), 0.5, 1e-3);
}

// Oracle: a straight rut of constant depth and width across the whole rectangle.
TEST(SynthTruth, StraightRutMatchesClosedForm) {
  SurfaceParams p = flatLane(1.0, 0.6);
  Rut r;
  r.id = 1;
  r.wheelPath = 0.5;
  r.depth = 0.02;
  r.width = 0.6;
  r.depthVariation = r.widthVariation = r.wander = 0;
  p.ruts.push_back(r);
  const auto truth = measureDistresses(makeSurface(p));
  ASSERT_EQ(truth.size(), 1u);
  const DistressTruth& t = truth[0];
  const double tau = p.footprintDepth, W = r.width, D = r.depth, L = p.length;
  // Profile D·(1 − s²)², s = 2u/W: the footprint ends where it is τ deep.
  const double sf = std::sqrt(1 - std::sqrt(tau / D)), u = W / 2 * sf;
  const double area = 2 * u * L, volume = L * D * W * (sf - 2 * std::pow(sf, 3) / 3 + std::pow(sf, 5) / 5);
  EXPECT_NEAR(t.maxDepth, D, 1e-12);
  EXPECT_NEAR(t.length, L, 0.003);
  EXPECT_NEAR(t.area, area, 0.005 * area);
  EXPECT_NEAR(t.volume, volume, 0.005 * volume);
  EXPECT_NEAR(t.width, 2 * u, 0.005 * 2 * u);
  EXPECT_NEAR(t.perimeter, 2 * L + 4 * u, 0.01 * (2 * L + 4 * u));
  EXPECT_NEAR(t.meanDepth, volume / area, 1e-4);
}

// Stated depths, areas and volumes agree with brute-force sampling of the generated surface.
TEST(SynthTruth, StatedMeasuresMatchBruteForceSampling) {
  LaneParams lane = smallSweep(11).lane;
  lane.width = 1.6;
  lane.trackWidth = 0.9;
  lane.ranges.heaveChance = 0;
  lane.ranges.potholeDiameterMax = 0.2;
  const SurfaceParams p = laneSurface(lane, 11);
  const Surface s = makeSurface(p);
  const auto truth = measureDistresses(s);
  ASSERT_EQ(truth.size(), 4u); // two ruts, a pothole and a crack
  std::mt19937_64 rng(3);
  for (const DistressTruth& t : truth) {
    Eigen::AlignedBox2d box;
    for (const auto& v : t.polygon) box.extend(v);
    for (const auto& line : t.centreLines)
      for (const auto& v : line) box.extend(v);
    box.min() -= Eigen::Vector2d::Constant(0.02);
    box.max() += Eigen::Vector2d::Constant(0.02);
    box = box.intersection(Eigen::AlignedBox2d(Eigen::Vector2d::Zero(), Eigen::Vector2d(p.width, p.length)));
    // Max depth: a dense grid of (intact − surface) where the location belongs to the distress.
    const double step = t.cls == PointClass::Crack ? 0.0002 : 0.001;
    double brute = 0;
    for (double y = box.min().y(); y <= box.max().y(); y += step)
      for (double x = box.min().x(); x <= box.max().x(); x += step)
        if (s.sample(x, y).distress == t.id) brute = std::max(brute, s.intactHeight(x, y) - s.height(x, y));
    EXPECT_GE(t.maxDepth, brute - 1e-9) << "distress " << t.id;
    EXPECT_LT(t.maxDepth - brute, 0.01 * t.maxDepth + 2e-5) << "distress " << t.id;
    // Area and volume: Monte Carlo over the box.
    if (t.cls == PointClass::Crack)
      continue; // too thin for a quick Monte Carlo; the rut/pothole oracles cover it
    std::uniform_real_distribution<double> ux(box.min().x(), box.max().x()), uy(box.min().y(), box.max().y());
    const int n = 200000;
    double in = 0, vol = 0;
    for (int k = 0; k < n; ++k) {
      const double x = ux(rng), y = uy(rng);
      if (s.sample(x, y).distress != t.id) continue;
      in += 1;
      vol += s.distressDepth(t.id, x, y);
    }
    const double a = box.volume();
    EXPECT_NEAR(t.area, a * in / n, 0.02 * t.area) << "distress " << t.id;
    EXPECT_NEAR(t.volume, a * vol / n, 0.02 * t.volume) << "distress " << t.id;
  }
}

// The ray march skips whatever lies outside each index cell's height bounds: they must hold the surface,
// in each scenario and on a sagging, swollen lane (curved: its bounds have a margin).
TEST(SynthRay, IndexCellBoundsHoldTheSurface) {
  for (int variant = 0; variant < 4; ++variant) {
    const Scenario sc =
        std::array{Scenario::Smooth, Scenario::Manhole, Scenario::Marking, Scenario::Smooth}[variant];
    LaneParams lane;
    lane.scenario = sc;
    lane.width = 2.2;
    lane.trackWidth = 1.2;
    lane.textureCell = 0.001;
    lane.ranges.heaveChance = 1;
    SurfaceParams p = laneSurface(lane, 8);
    p.crown = sc == Scenario::Marking;
    p.gradeChange = sc == Scenario::Manhole ? 0.05 : 0.0;
    if (variant == 3) {
      p.sag = 0.005;
      p.swell = drawSwell(0.01, Eigen::AlignedBox2d(Eigen::Vector2d::Zero(), Eigen::Vector2d(2.2, 0.6)), 4);
      p.swell.waves.push_back({0.002, 0.5, 0.3, 1.0}); // the shortest wavelength, at its largest slope
    }
    const Surface s = makeSurface(p);
    const detail::SurfaceData& d = s.data();
    std::mt19937_64 rng(2);
    std::uniform_real_distribution<double> ux(-0.25, 2.45), uy(-0.25, 0.85);
    for (int k = 0; k < 100000; ++k) {
      const double x = ux(rng), y = uy(rng);
      const int b = d.binOf(x, y);
      if (b < 0) continue;
      const double z = s.height(x, y);
      ASSERT_GE(z, d.binLo[static_cast<std::size_t>(b)]) << scenarioName(sc) << " at " << x << ", " << y;
      ASSERT_LE(z, d.binHi[static_cast<std::size_t>(b)]) << scenarioName(sc) << " at " << x << ", " << y;
    }
  }
}

// Oracle: the fast ray cast against a brute-force march (10 µm steps) across a manhole's gap ring.
TEST(SynthRay, CastRayAgreesWithBruteForceAtManholeEdges) {
  SurfaceParams p = flatLane(1.0, 1.0);
  Manhole m;
  m.centre = {0.5, 0.5};
  p.manholes.push_back(m);
  const Surface s = makeSurface(p);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> angle(0, 2 * std::numbers::pi), radius(0.29, 0.36),
      tilt(-0.55, 0.55);
  int agree = 0, total = 0;
  for (int k = 0; k < 400; ++k) {
    // Aim rays at the gap ring from 0.6 m above, up to ~30° off vertical.
    const double a = angle(rng), r = radius(rng);
    const Eigen::Vector3d target(0.5 + r * std::cos(a), 0.5 + r * std::sin(a), 0);
    const Eigen::Vector3d origin = target + Eigen::Vector3d(tilt(rng) * 0.6, tilt(rng) * 0.6, 0.6);
    const Eigen::Vector3d dir = (target - origin).normalized();
    const auto hit = castRay(s, origin, dir);
    double t = (origin.z() - s.maxHeight()) / -dir.z(), tBrute = -1;
    for (; t < (origin.z() - s.minHeight()) / -dir.z(); t += 1e-5) {
      const Eigen::Vector3d q = origin + t * dir;
      if (q.z() <= s.height(q.x(), q.y())) {
        tBrute = t;
        break;
      }
    }
    ++total;
    ASSERT_TRUE(hit.has_value());
    ASSERT_GT(tBrute, 0);
    agree += std::abs((*hit - origin).norm() - tBrute) < 2e-5;
  }
  EXPECT_GE(agree, total - 2);
}

TEST(SynthFrames, SweepFramesOverlapAsRequested) {
  FrameSweepParams p;
  const Surface s = makeSurface(laneSurface(LaneParams{.textureCell = 0.004}, 1));
  const auto poses = sweepPoses(s, p.camera, p.sweep, 9);
  ASSERT_EQ(poses.size(), 8u);
  const double footprint = 2 * p.camera.workingDistance * std::tan(p.camera.fovX / 2);
  EXPECT_NEAR(footprint, 0.75, 1e-6);
  for (std::size_t i = 1; i < poses.size(); ++i) {
    const double dx = poses[i].translation().x() - poses[i - 1].translation().x();
    EXPECT_NEAR(1 - dx / footprint, 0.4, 0.06); // jitter σ 10 mm
  }
  EXPECT_LT(poses.front().translation().x() - footprint / 2, 0.0); // the sweep covers the lane
  EXPECT_GT(poses.back().translation().x() + footprint / 2, 3.75);
}

// A true pose maps a frame's points onto the surface within the noise; spikes are centimetres off.
TEST(SynthFrames, TruePoseMapsPointsOntoSurface) {
  for (Scenario sc : {Scenario::Smooth, Scenario::Manhole}) {
    const FrameSweep sweep = makeFrameSweep(smallSweep(21, sc));
    ASSERT_EQ(sweep.frames.size(), 2u);
    for (const Frame& f : sweep.frames) {
      ASSERT_GT(f.cloud.size(), 160u * 128u * 9 / 10);
      std::vector<double> residual;
      std::size_t spikes = 0;
      for (std::size_t i = 0; i < f.cloud.size(); ++i) {
        const Eigen::Vector3d w = f.cameraToLane * f.cloud.local(i);
        const double r = std::abs(w.z() - sweep.surface.height(w.x(), w.y()));
        if (f.outlier[i]) {
          ++spikes;
          EXPECT_GT(r, 0.005);
        } else {
          residual.push_back(r);
        }
        EXPECT_GT(f.cloud.z[i], 0.5); // range along the optical axis, toward the road
      }
      EXPECT_LT(quantile(residual, 0.5), 1.5e-4) << scenarioName(sc); // σ 0.1 mm: median |N| ≈ 0.07 mm
      EXPECT_LT(quantile(residual, 0.95), 4e-4) << scenarioName(sc);
      EXPECT_LT(spikes, f.cloud.size() / 500 + 5);
    }
  }
}

// A labelled rut (or pothole, crack) point lies in that distress's footprint.
TEST(SynthFrames, LabelledDistressPointsLieInTheirFootprint) {
  const FrameSweep sweep = makeFrameSweep(smallSweep(31));
  const double tau = sweep.surface.params().footprintDepth;
  std::size_t rutPoints = 0;
  for (const Frame& f : sweep.frames)
    for (std::size_t i = 0; i < f.cloud.size(); ++i) {
      if (f.outlier[i] || f.distress[i] == 0) continue;
      const Eigen::Vector3d w = f.cameraToLane * f.cloud.local(i);
      EXPECT_GT(sweep.surface.distressDepth(f.distress[i], w.x(), w.y()), 0.5 * tau);
      rutPoints += f.cls[i] == PointClass::Rut;
    }
  EXPECT_GT(rutPoints, 1000u);
  // And every distress id in the labels is in the truth with its class.
  for (const Frame& f : sweep.frames)
    for (std::size_t i = 0; i < f.cloud.size(); i += 97) {
      if (f.distress[i] == 0) continue;
      const auto it = std::find_if(sweep.distresses.begin(), sweep.distresses.end(),
                                   [&](const DistressTruth& t) { return t.id == f.distress[i]; });
      ASSERT_NE(it, sweep.distresses.end());
      EXPECT_EQ(it->cls, f.cls[i]);
    }
}

TEST(SynthFrames, RenderIsIndependentOfThreadCount) {
  const FrameSweepParams p = smallSweep(41, Scenario::Marking);
  const Surface s = makeSurface(laneSurface(p.lane, p.seed));
  const auto poses = sweepPoses(s, p.camera, p.sweep, 1);
  const Frame many = renderFrame(s, poses[0], p.camera, 5);
  Frame one;
  {
    tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
    const Surface s1 = makeSurface(laneSurface(p.lane, p.seed));
    one = renderFrame(s1, poses[0], p.camera, 5);
  }
  EXPECT_EQ(many.cloud.x, one.cloud.x);
  EXPECT_EQ(many.cloud.y, one.cloud.y);
  EXPECT_EQ(many.cloud.z, one.cloud.z);
  EXPECT_EQ(many.cloud.attributes[0].values, one.cloud.attributes[0].values);
  EXPECT_EQ(many.distress, one.distress);
}

TEST(SynthFrames, SameSeedSameBytesDifferentSeedDifferentBytes) {
  test::Scratch dir;
  writeFrameSweep(makeFrameSweep(smallSweep(51, Scenario::Manhole)), dir / "a");
  writeFrameSweep(makeFrameSweep(smallSweep(51, Scenario::Manhole)), dir / "b");
  writeFrameSweep(makeFrameSweep(smallSweep(52, Scenario::Manhole)), dir / "c");
  const auto a = dirBytes(dir / "a"), b = dirBytes(dir / "b"), c = dirBytes(dir / "c");
  ASSERT_EQ(a.size(), 2u * 2u + 2u); // frames, labels, poses.json, truth.json
  EXPECT_TRUE(a == b);
  for (const auto& [name, bytes] : a) EXPECT_NE(bytes, c.at(name)) << name;
  // The files read back as the frames were made.
  const PointCloud back = readCloud(dir / "a" / "frame_000.ply");
  const FrameSweep again = makeFrameSweep(smallSweep(51, Scenario::Manhole));
  ASSERT_EQ(back.size(), again.frames[0].cloud.size());
  EXPECT_EQ(back.z, again.frames[0].cloud.z);
  ASSERT_NE(back.attribute("intensity"), nullptr);
  const PointCloud labels = readCloud(dir / "a" / "frame_000_labels.ply");
  ASSERT_NE(labels.attribute("class"), nullptr);
  ASSERT_NE(labels.attribute("distress"), nullptr);
  EXPECT_EQ(labels.x, back.x);
}

// A UAV road: CRS coordinates with large offsets, labels, grade, and truth consistent with the labels.
TEST(SynthRoad, CloudIsInUtmAndLabelsMatchTheTruth) {
  RoadParams p;
  p.length = 6;
  p.spacing = 0.02;
  p.potholesPer100m = 40;
  p.rutsPer100m = 20;
  p.cracksPer100m = 30;
  const RoadSurvey road = makeRoad(p);
  const PointCloud& c = road.cloud;
  EXPECT_EQ(c.crs.epsg, 32637);
  EXPECT_NE(c.crs.wkt.find("UTM zone 37N"), std::string::npos);
  EXPECT_GT(c.origin.x(), 700000);
  const Bounds b = bounds(c);
  EXPECT_NEAR(b.min.x(), p.easting, 20);
  EXPECT_NEAR(b.min.y(), p.northing, 20);
  const Attribute *cls = c.attribute("class"), *distress = c.attribute("distress");
  ASSERT_TRUE(cls && distress && c.attribute("classification") && c.attribute("intensity"));
  std::map<int, std::size_t> counts;
  for (double v : cls->values) ++counts[static_cast<int>(v)];
  EXPECT_GT(counts[-1], 1000u);
  EXPECT_GT(counts[0], 50000u);
  ASSERT_GE(road.distresses.size(), 3u);
  const RigidTransform toRoad = road.roadToWorld.inverse();
  std::map<int, std::pair<std::size_t, std::size_t>> inFootprint; // id → (inside, all)
  for (std::size_t i = 0; i < c.size(); ++i) {
    const int id = static_cast<int>(distress->values[i]);
    if (id == 0) continue;
    const Eigen::Vector3d q = toRoad * c.world(i);
    auto& [inside, all] = inFootprint[id];
    ++all;
    inside += road.surface.distressDepth(id, q.x(), q.y()) > 0;
  }
  for (const DistressTruth& t : road.distresses) {
    if (t.area < 0.01) continue;
    const auto [inside, all] = inFootprint[t.id];
    EXPECT_GT(all, 0u) << "distress " << t.id;
    // σ 3 mm moves points across the outline: many of a crack's few millimetres, few of a pothole's.
    EXPECT_GE(inside, all * (t.cls == PointClass::Crack ? 7 : 9) / 10) << "distress " << t.id;
    EXPECT_GT(t.centroid.x(), 700000);
  }
  // The road climbs at the stated grades.
  const double rise = road.surface.baseHeight(0, p.length) - road.surface.baseHeight(0, 0);
  EXPECT_NEAR(rise, p.length * (p.grade + p.gradeEnd) / 2, 1e-9);
}

TEST(SynthRoad, SameSeedSameBytesDifferentSeedDifferentBytes) {
  RoadParams p;
  p.length = 3;
  p.spacing = 0.03;
  test::Scratch dir;
  writeRoad(makeRoad(p), dir / "a");
  writeRoad(makeRoad(p), dir / "b");
  p.seed = 2;
  writeRoad(makeRoad(p), dir / "c");
  const auto a = dirBytes(dir / "a"), b = dirBytes(dir / "b"), c = dirBytes(dir / "c");
  ASSERT_EQ(a.size(), 3u);
  EXPECT_TRUE(a == b);
  for (const auto& [name, bytes] : a) EXPECT_NE(bytes, c.at(name)) << name;
  const PointCloud las = readCloud(dir / "a" / "road.las");
  EXPECT_EQ(las.crs.epsg, 32637);
  const PointCloud labels = readCloud(dir / "a" / "road_labels.ply");
  ASSERT_EQ(las.size(), labels.size());
  EXPECT_NEAR(las.world(0).x(), labels.world(0).x(), 1e-4);
}

TEST(SynthCli, FramesCommandIsReproducibleAndRejectsBadScenario) {
  test::Scratch dir;
  const std::string base =
      std::string(PAVE_CLI) +
      " -q synth frames --columns 96 --rows 80 --frames 2 --lane-width 1.2 --texture-cell 0.002 "
      "--ruts 0 --seed 3 -o ";
  ASSERT_EQ(std::system((base + (dir / "a").string()).c_str()), 0);
  ASSERT_EQ(std::system((base + (dir / "b").string()).c_str()), 0);
  EXPECT_TRUE(dirBytes(dir / "a") == dirBytes(dir / "b"));
  EXPECT_NE(std::system((std::string(PAVE_CLI) + " -q synth frames --scenario gravel -o " +
                         (dir / "c").string() + " 2>/dev/null")
                            .c_str()),
            0);
}

namespace {

std::uint64_t fnv1a(const void* data, std::size_t n, std::uint64_t h = 1469598103934665603ULL) {
  const auto* b = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ULL;
  return h;
}

// Every file of a directory, names and bytes in name order, in one hash.
std::uint64_t dirHash(const fs::path& dir) {
  std::uint64_t h = 1469598103934665603ULL;
  for (const auto& [name, bytes] : dirBytes(dir)) {
    h = fnv1a(name.data(), name.size(), h);
    h = fnv1a(bytes.data(), bytes.size(), h);
  }
  return h;
}

detail::Raster textureOf(TexturePreset p, double cell, double size) {
  return detail::renderTexture(texturePreset(p, cell),
                               Eigen::AlignedBox2d(Eigen::Vector2d::Zero(), Eigen::Vector2d(size, size)), 7);
}

} // namespace

// The presets the other tools were tuned on, a frame sweep and a road keep their bytes (hashes taken
// before the chip-seal, tined-concrete and worn presets, the swell and the sag were added).
TEST(SynthPins, ExistingPresetsFramesAndRoadsKeepTheirBytes) {
  const std::pair<TexturePreset, std::uint64_t> presets[] = {
      {TexturePreset::Smooth, 0x75ba1fcf7dc35718ULL},
      {TexturePreset::Dense, 0xc6754ecc3150d99eULL},
      {TexturePreset::OpenGraded, 0xb7cdf9853453a492ULL}};
  for (const auto& [preset, hash] : presets) {
    const auto r = detail::renderTexture(
        texturePreset(preset, 0.001),
        Eigen::AlignedBox2d(Eigen::Vector2d(-0.05, -0.05), Eigen::Vector2d(0.35, 0.25)), 7);
    EXPECT_EQ(fnv1a(r.v.data(), r.v.size() * sizeof(float)), hash) << texturePresetName(preset);
  }
  test::Scratch dir;
  writeFrameSweep(makeFrameSweep(smallSweep(51, Scenario::Manhole)), dir / "manhole");
  EXPECT_EQ(dirHash(dir / "manhole"), 0x122426c580351596ULL);
  writeFrameSweep(makeFrameSweep(smallSweep(52, Scenario::Marking)), dir / "marking");
  EXPECT_EQ(dirHash(dir / "marking"), 0xb20142cf9c8a632cULL);
  RoadParams p;
  p.length = 3;
  p.spacing = 0.03;
  writeRoad(makeRoad(p), dir / "road");
  EXPECT_EQ(dirHash(dir / "road"), 0x368cd5a274a518fdULL);
}

TEST(SynthTexture, EveryPresetHasANameThatParsesBack) {
  EXPECT_EQ(texturePresetNames().size(), kTexturePresets.size());
  for (auto p : kTexturePresets) EXPECT_EQ(parseTexturePreset(texturePresetName(p)), p);
  EXPECT_THROW(parseTexturePreset("gravel"), Error);
}

// Chip seal: most of the area is chip tops, standing 1–3 mm above the binder between them.
TEST(SynthTexture, ChipSealChipsStandOneToThreeMillimetresProud) {
  const detail::Raster r = textureOf(TexturePreset::ChipSeal, 0.0005, 0.2);
  std::vector<double> v(r.v.begin(), r.v.end());
  const double binder = quantile(v, 0.05), tops = quantile(v, 0.75);
  EXPECT_GT(tops - binder, 0.001);
  EXPECT_LT(tops - binder, 0.0035);
  // Sharp: the steepest tenth of the raster's slopes exceed 45°.
  std::vector<double> slope;
  for (int j = 1; j < r.ny - 1; j += 3)
    for (int i = 1; i < r.nx - 1; i += 3)
      slope.push_back(std::hypot(r.at(i + 1, j) - r.at(i - 1, j), r.at(i, j + 1) - r.at(i, j - 1)) /
                      (2 * r.cell));
  EXPECT_GT(quantile(slope, 0.9), 1.0);
}

// Tined concrete: along y, grooves about 3 mm deep, centre to centre 13–26 mm.
TEST(SynthTexture, TinedConcreteGroovesAreThreeMillimetresDeepEvery13To26mm) {
  const detail::Raster r = textureOf(TexturePreset::TinedConcrete, 0.0005, 0.3);
  for (int i : {10, 300, 550}) {
    std::vector<double> column, centres, depths;
    for (int j = 0; j < r.ny; ++j) column.push_back(r.at(i, j));
    const double mortar = quantile(column, 0.5);
    double start = -1, deepest = 0;
    for (int j = 0; j < r.ny; ++j) {
      const double z = r.at(i, j) - mortar, y = j * r.cell;
      if (z < -0.0012) { // inside a groove (the mortar lies within ±0.6 mm)
        if (start < 0) start = y;
        deepest = std::min(deepest, z);
      } else if (start >= 0) {
        centres.push_back((start + y - r.cell) / 2);
        depths.push_back(-deepest);
        start = -1;
        deepest = 0;
      }
    }
    ASSERT_GT(centres.size(), 10u);
    for (std::size_t k = 1; k < centres.size(); ++k) {
      EXPECT_GE(centres[k] - centres[k - 1], 0.013 - 0.0015);
      EXPECT_LE(centres[k] - centres[k - 1], 0.026 + 0.0015);
    }
    for (double d : depths) {
      EXPECT_GT(d, 0.0022);
      EXPECT_LT(d, 0.0042);
    }
  }
}

TEST(SynthTexture, WornHasTheLeastRelief) {
  auto rms = [](const detail::Raster& r) {
    double s = 0;
    for (float v : r.v) s += static_cast<double>(v) * v;
    return std::sqrt(s / static_cast<double>(r.v.size()));
  };
  const double worn = rms(textureOf(TexturePreset::Worn, 0.0005, 0.2));
  EXPECT_GT(worn, 0.00005);
  for (auto p : kTexturePresets) {
    if (p == TexturePreset::Worn) continue;
    EXPECT_LT(worn, rms(textureOf(p, 0.0005, 0.2))) << texturePresetName(p);
  }
}

// The swell stays within its amplitude, is smooth (road slopes), and is part of the intact surface:
// a pothole's truth is the same with and without it.
TEST(SynthSurface, SwellIsBoundedSmoothAndUnderTheDistressTruth) {
  const Eigen::AlignedBox2d area(Eigen::Vector2d::Zero(), Eigen::Vector2d(2, 1.5));
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const Swell s = drawSwell(0.01, area, seed);
    ASSERT_FALSE(s.empty());
    double peak = 0, steepest = 0;
    for (double y = 0; y <= 1.5; y += 0.01)
      for (double x = 0; x <= 2; x += 0.01) {
        const double z = detail::swellHeight(s, x, y);
        peak = std::max(peak, std::abs(z));
        steepest = std::max(steepest, std::hypot(detail::swellHeight(s, x + 0.001, y) - z,
                                                 detail::swellHeight(s, x, y + 0.001) - z) /
                                          0.001);
      }
    EXPECT_LE(peak, 0.01 + 1e-12);
    EXPECT_GT(peak, 0.002);
    EXPECT_LT(steepest, 0.15);
  }
  EXPECT_TRUE(drawSwell(0, area, 1).empty());

  SurfaceParams p = flatLane(1.0, 1.0);
  Pothole h;
  h.centre = {0.5, 0.5};
  p.potholes.push_back(h);
  const auto flat = measureDistresses(makeSurface(p));
  p.swell = drawSwell(0.01, Eigen::AlignedBox2d(Eigen::Vector2d::Zero(), Eigen::Vector2d(1, 1)), 3);
  p.sag = 0.003;
  const Surface swollen = makeSurface(p);
  const auto truth = measureDistresses(swollen);
  ASSERT_EQ(truth.size(), 1u);
  EXPECT_DOUBLE_EQ(truth[0].volume, flat[0].volume);
  EXPECT_DOUBLE_EQ(truth[0].maxDepth, flat[0].maxDepth);
  for (double x : {0.45, 0.5, 0.55})
    EXPECT_NEAR(swollen.intactHeight(x, 0.5) - swollen.height(x, 0.5), swollen.distressDepth(1, x, 0.5),
                1e-12);
  // The sag: the middle lies `sag` below the line through the edges.
  const double edges = (swollen.baseHeight(0, 0.2) + swollen.baseHeight(1, 0.2)) / 2;
  const double swellHere = detail::swellHeight(p.swell, 0.5, 0.2) -
                           (detail::swellHeight(p.swell, 0, 0.2) + detail::swellHeight(p.swell, 1, 0.2)) / 2;
  EXPECT_NEAR(swollen.baseHeight(0.5, 0.2) - edges, -0.003 + swellHere, 1e-12);
}

// Square and chequered or plain covers: the ray march's lean height agrees with the full evaluation,
// the index bounds hold them, and a square cover's gap is where its sides are.
TEST(SynthSurface, SquareChequeredAndPlainCoversAreConsistent) {
  SurfaceParams p = flatLane(2.0, 1.0);
  Manhole square = squareCover({0.5, 0.5}, CoverPattern::Chequered);
  square.patternAngle = 0.4;
  Manhole plain;
  plain.centre = {1.5, 0.5};
  plain.pattern = CoverPattern::Plain;
  p.manholes = {square, plain};
  const Surface s = makeSurface(p);
  expectIndexBoundsHold(s, {Eigen::Vector2d(-0.2, -0.2), Eigen::Vector2d(2.2, 1.2)}, 4);
  // Along the square's axis: cover, gap, frame, road at half the side, + gap, + frame.
  const Eigen::Vector2d axis(std::cos(0.4), std::sin(0.4));
  const double half = square.coverDiameter / 2;
  auto at = [&](double r) { return s.sample(0.5 + r * axis.x(), 0.5 + r * axis.y()); };
  EXPECT_EQ(at(half - 0.001).feature, Feature::Manhole);
  EXPECT_NEAR(at(half + square.gap / 2).z - s.baseHeight(0.5 + (half + square.gap / 2) * axis.x(), 0.5),
              -square.gapDepth, 0.02);
  EXPECT_EQ(at(half + square.gap + square.frameWidth + 0.002).feature, Feature::Asphalt);
  // The corner reaches √2 farther than a side.
  EXPECT_EQ(
      s.sample(0.5 + (half - 0.002) * (axis.x() - axis.y()), 0.5 + (half - 0.002) * (axis.y() + axis.x()))
          .feature,
      Feature::Manhole);
  // Plain: the cover is flat (up to the texture it replaces: none).
  EXPECT_DOUBLE_EQ(s.height(1.5, 0.5) - s.baseHeight(1.5, 0.5), plain.coverOffset);
  EXPECT_DOUBLE_EQ(s.height(1.52, 0.51) - s.baseHeight(1.52, 0.51), plain.coverOffset);
}

// A crack in pieces: one id, collinear pieces with 10–60 mm gaps, its length the pieces' only.
TEST(SynthTruth, PiecedCrackLengthLeavesOutTheGaps) {
  detail::Rng rng(9);
  DistressRanges r;
  r.crackLengthMin = 0.8;
  r.crackLengthMax = 1.0;
  r.crackDepthMin = 0.005;
  Crack c = detail::drawPiecedCrack(rng, r, 1);
  ASSERT_GE(c.branches.size(), 2u);
  double pieces = 0;
  for (std::size_t k = 0; k < c.branches.size(); ++k) {
    const auto& pts = c.branches[k].points;
    for (std::size_t i = 1; i < pts.size(); ++i) pieces += (pts[i] - pts[i - 1]).norm();
    if (k > 0) {
      const double gap = (pts.front() - c.branches[k - 1].points.back()).norm();
      EXPECT_GE(gap, 0.005);
      EXPECT_LE(gap, 0.08);
    }
  }
  detail::shift(c, Eigen::Vector2d(0.6, 0.6) - detail::reach(c).center());
  SurfaceParams p = flatLane(1.2, 1.2);
  p.cracks.push_back(c);
  const auto truth = measureDistresses(makeSurface(p));
  ASSERT_EQ(truth.size(), 1u);
  EXPECT_LT(truth[0].length, pieces); // the tapered ends are shallower than 1 mm
  EXPECT_GT(truth[0].length,
            pieces - 2.0 * 0.03 * static_cast<double>(c.branches.size())); // ≤ one taper each end
  EXPECT_LT(truth[0].length, truth[0].diameter);
}

// A road in a US state plane: the same road as in metres, every coordinate (x, y and z) over the foot
// (international or US survey), the CRS from GDAL, the truth's positions in feet and measures in metres.
TEST(SynthRoad, FeetCoordinatesAreMetresOverTheFoot) {
  for (LengthUnit units : {LengthUnit::Foot, LengthUnit::UsSurveyFoot}) {
    const double foot = units == LengthUnit::Foot ? 0.3048 : 1200.0 / 3937.0;
    EXPECT_EQ(metresPerUnit(units), foot);
    RoadParams feet = statePlaneRoad(units);
    feet.length = 3;
    feet.spacing = 0.03;
    feet.potholesPer100m = feet.cracksPer100m = 70;
    RoadParams metres = feet;
    metres.units = LengthUnit::Metre;
    metres.easting = feet.easting * foot;
    metres.northing = feet.northing * foot;
    metres.elevation = feet.elevation * foot;
    const RoadSurvey f = makeRoad(feet), m = makeRoad(metres);
    EXPECT_EQ(f.cloud.crs.epsg, units == LengthUnit::Foot ? 2994 : 2903);
    EXPECT_NE(f.cloud.crs.wkt.find(units == LengthUnit::Foot ? "Oregon GIC Lambert (ft)" : "(ftUS)"),
              std::string::npos);
    EXPECT_NE(f.cloud.crs.wkt.find(units == LengthUnit::Foot ? "\"foot\",0.3048" : "\"US survey foot\""),
              std::string::npos);
    EXPECT_DOUBLE_EQ(f.cloud.crs.horizontalUnit, foot);
    EXPECT_DOUBLE_EQ(f.cloud.crs.verticalUnit, foot);
    EXPECT_EQ(m.cloud.crs.horizontalUnit, 1);
    ASSERT_EQ(f.cloud.size(), m.cloud.size());
    for (std::size_t i = 0; i < f.cloud.size(); i += 101)
      ASSERT_LT((f.cloud.world(i) - m.cloud.world(i) / foot).cwiseAbs().maxCoeff(), 1e-6) << i;
    EXPECT_EQ(f.cloud.attribute("class")->values, m.cloud.attribute("class")->values);
    ASSERT_EQ(f.distresses.size(), m.distresses.size());
    ASSERT_FALSE(f.distresses.empty());
    for (std::size_t k = 0; k < f.distresses.size(); ++k) {
      EXPECT_LT((f.distresses[k].centroid - m.distresses[k].centroid / foot).norm(), 1e-6);
      EXPECT_EQ(f.distresses[k].area, m.distresses[k].area); // m²
      EXPECT_EQ(f.distresses[k].volume, m.distresses[k].volume);
    }
    // The truth says so, and its road_to_crs maps the road frame onto the cloud's coordinates.
    const auto doc = nlohmann::json::parse(roadTruthJson(f));
    EXPECT_EQ(doc["units"]["coordinates"], lengthUnitName(units));
    EXPECT_EQ(doc["units"]["metres_per_unit"].get<double>(), foot);
    EXPECT_NE(doc["frame"].get<std::string>().find("in metres"), std::string::npos);
    Eigen::Matrix4d toCrs;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) toCrs(r, c) = doc["road_to_crs"][r][c].get<double>();
    const Eigen::Vector3d corner = (toCrs * Eigen::Vector4d(0, 0, 0, 1)).head<3>();
    EXPECT_NEAR(corner.x(), feet.easting, 1e-6);
    EXPECT_NEAR(corner.z(), feet.elevation, 1e-6);
  }
  EXPECT_EQ(parseLengthUnit("us-ft"), LengthUnit::UsSurveyFoot);
  EXPECT_THROW(parseLengthUnit("yard"), Error);
}

TEST(SynthRoad, FeetRoadFilesCarryTheStatePlaneCrsAndReadBackInItsUnits) {
  for (LengthUnit units : {LengthUnit::Foot, LengthUnit::UsSurveyFoot}) {
    RoadParams p = statePlaneRoad(units);
    p.length = 2;
    p.spacing = 0.04;
    test::Scratch dir;
    writeRoad(makeRoad(p), dir / "ft");
    const PointCloud las = readCloud(dir / "ft" / "road.las");
    EXPECT_EQ(las.crs.epsg, units == LengthUnit::Foot ? 2994 : 2903);
    EXPECT_DOUBLE_EQ(las.crs.horizontalUnit, metresPerUnit(units));
    EXPECT_DOUBLE_EQ(las.crs.verticalUnit, metresPerUnit(units)); // z in feet too, as the CRS says nothing
    EXPECT_NEAR(bounds(las).min.x(), p.easting, 60);              // 18 m of road and verge, in feet
    EXPECT_NEAR(bounds(las).min.z(), p.elevation, 30);
  }
}

// --variety: roads that differ in everything the paper's road holds fixed.
TEST(SynthRoad, VarietyDrawsGradesSurfacesSidesAndCounts) {
  std::set<TexturePreset> textures;
  int walls = 0, kerbs = 0, verges = 0;
  double gradeLo = 1, gradeHi = -1;
  for (std::uint64_t seed = 1; seed <= 60; ++seed) {
    RoadParams base;
    base.seed = seed;
    const RoadParams p = drawRoad(base);
    EXPECT_TRUE(p.variety);
    EXPECT_EQ(p.length, base.length);
    EXPECT_EQ(p.easting, base.easting);
    EXPECT_GE(p.noise, 0.002);
    EXPECT_LE(p.noise, 0.005);
    EXPECT_GE(p.spacing, 0.005);
    EXPECT_LE(p.spacing, 0.02);
    EXPECT_LE(std::abs(p.grade), 0.13);
    EXPECT_LE(std::abs(p.gradeEnd), 0.13);
    textures.insert(p.texture);
    walls += p.wall;
    kerbs += p.kerbHeight > 0;
    verges += p.treesPer100m > 0;
    gradeLo = std::min(gradeLo, p.grade);
    gradeHi = std::max(gradeHi, p.grade);
  }
  EXPECT_GE(textures.size(), 5u);
  EXPECT_GT(walls, 15);
  EXPECT_LT(walls, 45);
  EXPECT_GT(kerbs, 25);
  EXPECT_LT(kerbs, 60);
  EXPECT_GT(verges, 15);
  EXPECT_LT(gradeLo, -0.08);
  EXPECT_GT(gradeHi, 0.08);
  // A road without a wall has no building points; one with a wall has them.
  for (bool wall : {false, true}) {
    RoadParams p;
    p.length = 3;
    p.spacing = 0.04;
    p.wall = wall;
    p.wallHeight = wall ? 1.0 : 0.0;
    const RoadSurvey road = makeRoad(p);
    std::size_t building = 0;
    for (double c : road.cloud.attribute("classification")->values) building += c == 6;
    EXPECT_EQ(building > 0, wall);
  }
}

// A gully grating: bars at the cover's top every period, slots open down to gapDepth between them;
// the ray march's height agrees with the full evaluation and the index bounds hold the slots.
TEST(SynthSurface, GratingSlotsAreOpenBetweenItsBars) {
  SurfaceParams p = flatLane(1.0, 1.0);
  Manhole g = squareCover({0.5, 0.5}, CoverPattern::Grating);
  g.coverDiameter = 0.4;
  g.patternPeriod = 0.04;
  g.patternLine = 0.012;
  g.patternHeight = 0;
  g.gapDepth = 0.08;
  g.patternAngle = 0.0;
  p.manholes = {g};
  const Surface s = makeSurface(p);
  expectIndexBoundsHold(s, {Eigen::Vector2d(0.2, 0.2), Eigen::Vector2d(0.8, 0.8)}, 5);
  // Across the bars (u = x − centre): a bar where u mod P < line, a slot elsewhere.
  int bars = 0, slots = 0;
  for (double dx = -0.19; dx < 0.19; dx += 0.001) {
    const double x = 0.5 + dx, rel = s.height(x, 0.5) - s.baseHeight(x, 0.5);
    const double m = dx / g.patternPeriod - std::floor(dx / g.patternPeriod);
    if (m * g.patternPeriod < g.patternLine - 1e-9) {
      EXPECT_NEAR(rel, g.coverOffset, 1e-9) << dx;
      ++bars;
    } else if (m * g.patternPeriod > g.patternLine + 1e-9) {
      EXPECT_NEAR(rel, -g.gapDepth, 1e-9) << dx;
      ++slots;
    }
  }
  EXPECT_GT(bars, 80);
  EXPECT_GT(slots, 200);
}

// drawFrameSweep varies every sweep within its stated ranges, and every scenario and texture occurs.
TEST(SynthFrames, VarietyDrawsEveryScenarioAndTextureWithinTheStatedRanges) {
  std::set<Scenario> scenarios;
  std::set<TexturePreset> textures;
  std::set<CoverShape> shapes;
  std::set<CoverPattern> patterns;
  for (std::uint64_t seed = 1; seed <= 200; ++seed) {
    FrameSweepParams base;
    base.seed = seed;
    const FrameSweepParams p = drawFrameSweep(base);
    ASSERT_TRUE(p.lane.variety);
    scenarios.insert(p.lane.scenario);
    textures.insert(p.lane.texture.value());
    EXPECT_LE(std::abs(p.lane.crossSlope), 0.04);
    EXPECT_LE(std::abs(p.lane.grade), 0.06);
    EXPECT_LE(std::hypot(p.sweep.roll, p.sweep.pitch), 6 * std::numbers::pi / 180 + 1e-12);
    EXPECT_LE(std::abs(p.camera.workingDistance - 0.6), 0.05 + 1e-12);
    EXPECT_GE(p.sweep.overlap, 0.25);
    EXPECT_LE(p.sweep.overlap, 0.60);
    // The frames span the lane.
    const double footprint = 2 * p.camera.workingDistance * std::tan(p.camera.fovX / 2);
    EXPECT_GE((p.sweep.frames - 1) * footprint * (1 - p.sweep.overlap) + footprint, p.lane.width) << seed;
    const SurfaceParams sp = laneSurface(p.lane, p.seed);
    for (const Manhole& m : sp.manholes) {
      shapes.insert(m.shape);
      patterns.insert(m.pattern);
      if (m.pattern == CoverPattern::Grating) {
        EXPECT_EQ(p.lane.scenario, Scenario::Grating);
        EXPECT_GE(m.coverDiameter, 0.3);
        EXPECT_LE(m.coverDiameter, 0.6);
      } else {
        EXPECT_GE(m.coverDiameter, 0.5);
        EXPECT_LE(m.coverDiameter, 0.9);
        EXPECT_GE(m.gap, 0.003);
        EXPECT_LE(m.gap, 0.020);
        EXPECT_GE(m.gapDepth, 0.005);
        EXPECT_LE(m.gapDepth, 0.030);
      }
    }
    for (const Marking& m : sp.markings) {
      EXPECT_GE(m.width, 0.10);
      EXPECT_LE(m.width, 0.30);
      EXPECT_GE(m.thickness, 0.0005);
      EXPECT_LE(m.thickness, 0.003);
      EXPECT_LE(m.edge, 0.008);
    }
  }
  EXPECT_EQ(scenarios.size(), 4u);
  EXPECT_EQ(textures.size(), kTexturePresets.size());
  EXPECT_EQ(shapes.size(), 2u);
  EXPECT_EQ(patterns.size(), 4u);
}

// `synth frames --variety`: the draw is in truth.json, and an option given explicitly wins.
TEST(SynthCli, FramesVarietyWritesItsDrawAndKeepsAnOptionGiven) {
  test::Scratch dir;
  const std::string cmd = std::string(PAVE_CLI) +
                          " -q synth frames --variety --seed 4 --frames 2 --columns 64 --rows 52 "
                          "--texture-cell 0.002 -o " +
                          (dir / "v").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream in(dir / "v" / "truth.json");
  const nlohmann::json truth = nlohmann::json::parse(in);
  FrameSweepParams base;
  base.seed = 4;
  const FrameSweepParams drawn = drawFrameSweep(base);
  EXPECT_EQ(truth.at("variety"), true);
  EXPECT_EQ(truth.at("scenario"), std::string(scenarioName(drawn.lane.scenario)));
  EXPECT_EQ(truth.at("sweep").at("frames"), 2); // given, not drawn
  EXPECT_DOUBLE_EQ(truth.at("sweep").at("overlap").get<double>(), drawn.sweep.overlap);
  EXPECT_DOUBLE_EQ(truth.at("sweep").at("roll_rad").get<double>(), drawn.sweep.roll);
  EXPECT_TRUE(fs::exists(dir / "v" / "frame_001.ply"));
}
