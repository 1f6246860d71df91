// Segmentation scores and the baselines of issue 5 (structured-light paper §3.3.1–3.3.2): the
// per-point scores against a brute-force count, the command against the library, and the two
// baselines (RANSAC plane deviation, region growing) on shapes of known geometry.
#include "pave/eval.hpp"
#include "pave/io.hpp"
#include "pave/pipeline.hpp"
#include "pave/segment.hpp"
#include "pave/synth.hpp"

#include "cli_run.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <numeric>
#include <random>
#include <vector>

namespace {

using namespace pave;

// A grid of points every `step` over [0, w] × [0, l] with heights z(x, y) and Gaussian noise σ.
template <class Height>
PointCloud gridCloud(double w, double l, double step, Height&& z, double sigma, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  PointCloud c;
  for (double y = step / 2; y < l; y += step)
    for (double x = step / 2; x < w; x += step) {
      c.x.push_back(x);
      c.y.push_back(y);
      c.z.push_back(z(x, y) + noise(rng));
    }
  return c;
}

// A road on a 2 % cross slope with a box trench 0.4 m wide and 10 mm deep along y at x ∈ [0.4, 0.8].
constexpr double kSlope = 0.02, kTrenchX0 = 0.4, kTrenchX1 = 0.8, kTrenchDepth = 0.01;
double trenchRoad(double x, double y) {
  const double road = 0.05 + kSlope * x + 0.005 * y;
  return x >= kTrenchX0 && x < kTrenchX1 ? road - kTrenchDepth : road;
}
bool inTrench(double x) { return x >= kTrenchX0 && x < kTrenchX1; }

} // namespace

// ---------------------------------------------------------------------------------------------
// Scores

// §3.3.1 on a hand count: 3 true positives, 1 false positive, 2 false negatives.
TEST(SegmentationScores, HandCountedRutPrecisionRecallAndF1) {
  const std::vector<int> truth = {1, 1, 1, 1, 1, 0, 0, 0, 2, -1};
  const std::vector<int> found = {1, 1, 1, 0, 2, 1, 0, 0, 2, -1};
  const SegmentationScores s = segmentationScores(found, truth);
  EXPECT_EQ(s.points, 10u);
  EXPECT_EQ(s.positive.cls, 1);
  EXPECT_EQ(s.positive.truePositives, 3u);
  EXPECT_EQ(s.positive.falsePositives, 1u);
  EXPECT_EQ(s.positive.falseNegatives, 2u);
  EXPECT_DOUBLE_EQ(s.positive.precision, 0.75);
  EXPECT_DOUBLE_EQ(s.positive.recall, 0.6);
  EXPECT_DOUBLE_EQ(s.positive.f1, 2 * 0.75 * 0.6 / (0.75 + 0.6));
  EXPECT_DOUBLE_EQ(s.positive.iou, 0.5);
  EXPECT_DOUBLE_EQ(s.accuracy, 0.7);
  ASSERT_EQ(s.classes.size(), 4u); // −1, 0, 1, 2 ascending
  EXPECT_EQ(s.classes[0].cls, -1);
  EXPECT_EQ(s.classes[3].cls, 2);
  EXPECT_EQ(s.confusion[2][1], 1u); // a true rut point labelled intact
  EXPECT_EQ(s.confusion[1][2], 1u); // an intact point labelled rut
}

// Every class's counts and ratios against a brute-force count, on seeded random labels with classes
// outside the usual range too.
TEST(SegmentationScores, EveryClassMatchesABruteForceCount) {
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> pick(-1, 3);
  std::vector<int> truth(5000), found(5000);
  for (std::size_t i = 0; i < truth.size(); ++i) {
    truth[i] = pick(rng);
    found[i] = rng() % 3 == 0 ? truth[i] : pick(rng);
  }
  found[17] = 99; // a class only the labelling has
  const SegmentationScores s = segmentationScores(found, truth, {.positive = 3});
  ASSERT_EQ(s.classes.size(), 6u);
  double f1Sum = 0;
  int present = 0;
  for (std::size_t k = 0; k < s.classes.size(); ++k) {
    const ClassScore& c = s.classes[k];
    std::size_t tp = 0, fp = 0, fn = 0;
    for (std::size_t i = 0; i < truth.size(); ++i) {
      tp += truth[i] == c.cls && found[i] == c.cls;
      fp += truth[i] != c.cls && found[i] == c.cls;
      fn += truth[i] == c.cls && found[i] != c.cls;
    }
    SCOPED_TRACE("class " + std::to_string(c.cls));
    EXPECT_EQ(c.truePositives, tp);
    EXPECT_EQ(c.falsePositives, fp);
    EXPECT_EQ(c.falseNegatives, fn);
    EXPECT_DOUBLE_EQ(c.precision, double(tp) / double(tp + fp));
    if (tp + fn > 0) {
      EXPECT_DOUBLE_EQ(c.recall, double(tp) / double(tp + fn));
      f1Sum += c.f1, ++present;
    } else {
      EXPECT_TRUE(std::isnan(c.recall));
    }
    EXPECT_DOUBLE_EQ(c.f1, 2.0 * double(tp) / double(2 * tp + fp + fn));
  }
  EXPECT_EQ(s.positive.cls, 3);
  EXPECT_EQ(s.positive.truePositives, s.classes[4].truePositives);
  EXPECT_DOUBLE_EQ(s.macroF1, f1Sum / present);
}

// Undefined ratios are NaN, not 0 or 1; different lengths are an error.
TEST(SegmentationScores, UndefinedRatiosAreNaNAndMismatchedLengthsAnError) {
  const std::vector<int> truth = {0, 0, 1, 1}, none = {0, 0, 0, 0};
  const SegmentationScores s = segmentationScores(none, truth);
  EXPECT_TRUE(std::isnan(s.positive.precision)); // nothing labelled rut
  EXPECT_DOUBLE_EQ(s.positive.recall, 0.0);
  EXPECT_DOUBLE_EQ(s.positive.f1, 0.0);
  const SegmentationScores empty = segmentationScores(none, none);
  EXPECT_TRUE(std::isnan(empty.positive.f1)); // no rut anywhere
  EXPECT_EQ(empty.positive.truth, 0u);
  EXPECT_THROW(segmentationScores(none, std::vector<int>{0, 1}), Error);
  PointCloud c;
  c.push_back(0, 0, 0);
  EXPECT_THROW(labelsOf(c), Error);
  c.attributes.push_back({"class", ScalarType::Float32, {0.5}});
  EXPECT_THROW(labelsOf(c), Error);
  c.attributes.back().values = {-1};
  EXPECT_EQ(labelsOf(c), std::vector<int>{-1});
}

// `pavecloud eval segmentation` prints what the library computes, and refuses files whose points
// differ.
TEST(SegmentationCli, JsonMatchesTheLibraryAndOtherPointsAreRefused) {
  pave::test::Scratch dir;
  PointCloud truth, found;
  std::vector<int> t, f;
  for (int i = 0; i < 200; ++i) {
    truth.push_back(0.01 * i, 0.5, 0.1);
    t.push_back(i < 80 ? 1 : i < 120 ? 2 : 0);
    f.push_back(i < 70 ? 1 : i < 90 ? 0 : i < 100 ? 1 : i < 120 ? 2 : 0);
  }
  found = truth;
  truth.attributes.push_back({"class", ScalarType::Int32, std::vector<double>(t.begin(), t.end())});
  found.attributes.push_back({"class", ScalarType::Int32, std::vector<double>(f.begin(), f.end())});
  writePly(truth, dir / "truth.ply");
  writePly(found, dir / "labels.ply");
  const pave::test::CliRun r =
      pave::test::pavecloud("eval segmentation " + (dir / "labels.ply").string() + " --truth " +
                                (dir / "truth.ply").string() + " --json",
                            dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const SegmentationScores s = segmentationScores(f, t);
  EXPECT_EQ(j["schema"], "pavecloud.eval.segmentation/1");
  EXPECT_EQ(j["points"], 200);
  EXPECT_EQ(j["positive"]["name"], "rut");
  EXPECT_EQ(j["positive"]["tp"], s.positive.truePositives);
  EXPECT_DOUBLE_EQ(j["positive"]["f1"].get<double>(), s.positive.f1);
  EXPECT_DOUBLE_EQ(j["positive"]["precision"].get<double>(), s.positive.precision);
  EXPECT_EQ(j["classes"].size(), 3u);
  const pave::test::CliRun table = pave::test::pavecloud(
      "eval segmentation " + (dir / "labels.ply").string() + " --truth " + (dir / "truth.ply").string(), dir);
  ASSERT_EQ(table.status, 0) << table.err;
  EXPECT_NE(table.out.find("rut against the rest"), std::string::npos) << table.out;

  found.x[5] += 0.01; // another point: refused, unless told to ignore the coordinates
  writePly(found, dir / "moved.ply");
  const std::string args =
      "eval segmentation " + (dir / "moved.ply").string() + " --truth " + (dir / "truth.ply").string();
  const pave::test::CliRun moved = pave::test::pavecloud(args, dir);
  EXPECT_NE(moved.status, 0);
  EXPECT_NE(moved.err.find("point 5"), std::string::npos) << moved.err;
  EXPECT_EQ(pave::test::pavecloud(args + " --ignore-xyz", dir).status, 0);
  truth.resize(199);
  writePly(truth, dir / "short.ply");
  EXPECT_NE(pave::test::pavecloud("eval segmentation " + (dir / "labels.ply").string() + " --truth " +
                                      (dir / "short.ply").string(),
                                  dir)
                .status,
            0);
}

// ---------------------------------------------------------------------------------------------
// Baselines

// RANSAC plane deviation on a cross-sloped road with a 10 mm box trench: the plane is the road's,
// and the trench is rut, the road not (the trench is 0.4 of 1.4 m: the road is the consensus).
TEST(Baselines, PlaneDeviationMarksTheTrenchBelowTheRoadPlane) {
  const PointCloud c = gridCloud(1.4, 0.6, 0.004, trenchRoad, 0.0001, 3);
  const PlaneDeviation d = planeDeviation(c);
  ASSERT_EQ(d.pointClass.size(), c.size());
  EXPECT_NEAR(d.plane.height(0.0, 0.0), 0.05, 0.0005);
  EXPECT_NEAR(d.plane.height(1.0, 0.0) - d.plane.height(0.0, 0.0), kSlope, 0.0005);
  std::size_t wrong = 0, trench = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    trench += inTrench(c.x[i]);
    wrong += (d.pointClass[i] == DistressClass::Rut) != inTrench(c.x[i]);
  }
  EXPECT_EQ(wrong, 0u);
  EXPECT_EQ(d.rutPoints, trench);
  PlaneDeviationParams deep;
  deep.depthThreshold = 0.015; // deeper than the trench: nothing
  EXPECT_EQ(planeDeviation(c, deep).rutPoints, 0u);
  deep.depthThreshold = -1;
  EXPECT_THROW(planeDeviation(c, deep), Error);
}

// Region growing on the same road: the road on either side and the trench floor are smooth regions
// (the walls, a 10 mm step, break the smoothness), the wider road side the largest; the floor is
// below it, so rut, and the other road side level with it, so intact. Normals of an exact plane are
// its normal, curvature 0.
TEST(Baselines, RegionGrowingSplitsRoadAndTrenchFloorAtTheWall) {
  const PointCloud c = gridCloud(1.4, 0.6, 0.004, trenchRoad, 0.0, 3);
  RegionGrowingParams points; // on the points themselves, PCL's tutorial parameters
  points.voxel = 0;
  points.neighbours = 30;
  points.smoothness = 3.0 * std::numbers::pi / 180.0;
  points.smoothMode = true;
  points.minRegion = 50;
  const RegionGrowing g = regionGrowing(c, points);
  ASSERT_EQ(g.region.size(), c.size());
  ASSERT_GE(g.regions, 3);
  EXPECT_NEAR(g.roadPlane[1], kSlope, 1e-6);
  EXPECT_NEAR(g.roadPlane[2], 0.005, 1e-6);
  EXPECT_NEAR(g.roadPlane[0], 0.05, 1e-6);
  for (std::size_t r = 1; r < g.regionSize.size(); ++r) EXPECT_LE(g.regionSize[r], g.regionSize[r - 1]);
  // Away from the walls (more than the neighbourhood, ≈ 3 spacings), every point is where it belongs.
  const auto nearWall = [](double x) {
    return std::abs(x - kTrenchX0) < 0.015 || std::abs(x - kTrenchX1) < 0.015;
  };
  std::size_t wrong = 0;
  int floorRegion = kUnassigned;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (nearWall(c.x[i])) continue;
    if (inTrench(c.x[i])) {
      if (floorRegion == kUnassigned) floorRegion = g.region[i];
      wrong += g.region[i] != floorRegion || g.pointClass[i] != DistressClass::Rut;
    } else {
      // The 0.6 m right of the trench is region 0, the 0.4 m left of it level with it.
      wrong += g.pointClass[i] != DistressClass::Intact || g.region[i] == kUnassigned ||
               (c.x[i] > kTrenchX1 && g.region[i] != 0) ||
               std::abs(g.regionDepth[static_cast<std::size_t>(g.region[i])]) > 1e-6;
      EXPECT_NEAR(g.curvature[i], 0.0f, 1e-6f);
    }
  }
  EXPECT_EQ(wrong, 0u);
  ASSERT_GT(floorRegion, 0);
  EXPECT_NEAR(g.regionDepth[static_cast<std::size_t>(floorRegion)], kTrenchDepth, 1e-6);

  // The default (1 cm voxels, seeds' normals within 1°) splits them alike, away from the walls by
  // more than its neighbourhood (15 cells, ≈ 2 cells).
  const RegionGrowing voxels = regionGrowing(c);
  std::size_t wrongVoxels = 0;
  for (std::size_t i = 0; i < c.size(); ++i)
    if (std::abs(c.x[i] - kTrenchX0) > 0.035 && std::abs(c.x[i] - kTrenchX1) > 0.035)
      wrongVoxels += (voxels.pointClass[i] == DistressClass::Rut) != inTrench(c.x[i]);
  EXPECT_EQ(wrongVoxels, 0u);

  RegionGrowingParams bad;
  bad.neighbours = 2;
  EXPECT_THROW(regionGrowing(c, bad), Error);
  bad = {};
  bad.voxel = -1;
  EXPECT_THROW(regionGrowing(c, bad), Error);
  PointCloud few;
  for (int i = 0; i < 10; ++i) few.push_back(i, 0, 0);
  EXPECT_THROW(regionGrowing(few), Error);
}

// With PCL's tutorial parameters (smooth mode, 3°) a smooth bowl-shaped rut grows into the road (no
// normal turns by 3° between neighbours); comparing each normal with the region's first seed's
// instead (the default) stops the road at the rut's walls.
TEST(Baselines, RegionGrowingInSmoothModeMergesASmoothRutIntoTheRoad) {
  const auto rut = [](double x, double) {
    const double u = (x - 0.6) / 0.3;
    return std::abs(u) < 1 ? -0.01 * (1 - u * u) * (1 - u * u) : 0.0;
  };
  const PointCloud c = gridCloud(1.2, 0.6, 0.004, rut, 0.0, 5);
  RegionGrowingParams smooth;
  smooth.voxel = 0;
  smooth.neighbours = 30;
  smooth.smoothness = 3.0 * std::numbers::pi / 180.0;
  smooth.smoothMode = true;
  const RegionGrowing g = regionGrowing(c, smooth);
  EXPECT_EQ(g.rutPoints, 0u);
  EXPECT_GT(static_cast<double>(g.regionSize.at(0)), 0.95 * static_cast<double>(c.size()));
  const RegionGrowing seeded = regionGrowing(c);
  std::size_t deep = 0, found = 0; // the rut's points deeper than 2 mm
  for (std::size_t i = 0; i < c.size(); ++i)
    if (c.z[i] < -0.002) ++deep, found += seeded.pointClass[i] == DistressClass::Rut;
  EXPECT_GT(static_cast<double>(found), 0.9 * static_cast<double>(deep));
}

// ---------------------------------------------------------------------------------------------
// The rut filter on a stitched section

// A stitched section's frames overhang one another along the lane: here the part right of x = 1.3 m
// reaches 0.1 m farther than the rest. A 0.6 m wide rut running the 0.6 m the section covers where
// it lies is a rut, though it is shorter than 0.9 of the whole section's 0.7 m (and not twice as long
// as wide): the span is taken over the rut's own strip across the lane.
// A manhole cover flush with the road lies in a rut's path for about 0.5 m of a 2 m section, leaving
// a strip of the rut narrower than a rut beside it: the rut runs on at least its minimum length on
// both sides of it, so it is one rut, not rejected as discontinuous.
TEST(RutFilter, RutRunningOnBothSidesOfACoverInItsPathIsOneRut) {
  const auto rut = [](double x, double y) {
    const double u = (x - 0.7) / 0.2;
    if (std::abs(u) >= 1) return 0.0;
    if (std::hypot(x - 0.9, y - 1.0) < 0.3) return 0.0; // the cover, flush
    return -0.010 * (1 - u * u) * (1 - u * u);
  };
  const PointCloud c = gridCloud(1.6, 2.0, 0.003, rut, 0.0002, 11);
  const RutSegmentation r = segmentRuts(c);
  std::size_t ruts = 0;
  for (const Distress& d : r.distresses)
    if (d.cls == DistressClass::Rut) {
      ++ruts;
      EXPECT_GT(d.maxGap, RutParams{}.measure.rut.maxGap); // the cover cuts it
      EXPECT_GT(d.extentAlong, 1.9);
    }
  EXPECT_EQ(ruts, 1u);
}

TEST(RutFilter, WideRutRunningItsStripIsARutWhereOtherFramesOverhang) {
  const auto rut = [](double x, double) {
    const double u = (x - 0.6) / 0.3;
    return std::abs(u) < 1 ? -0.015 * (1 - u * u) * (1 - u * u) : 0.0;
  };
  PointCloud c = gridCloud(2.0, 0.6, 0.003, rut, 0.0001, 9);
  const PointCloud overhang = gridCloud(
      0.7, 0.1, 0.003, [&](double x, double y) { return rut(1.3 + x, y); }, 0.0001, 10);
  for (std::size_t i = 0; i < overhang.size(); ++i)
    c.push_back(1.3 + overhang.x[i], 0.6 + overhang.y[i], overhang.z[i]);
  const RutSegmentation r = segmentRuts(c);
  ASSERT_EQ(r.distresses.size(), 1u);
  const Distress& d = r.distresses.front();
  EXPECT_EQ(d.cls, DistressClass::Rut);
  EXPECT_LT(d.extentAlong, RutParams{}.measure.rut.minSpan * 0.7); // short of the whole section
  EXPECT_LT(d.extentAlong, RutParams{}.measure.rut.minElongation * d.extentAcross); // and not elongated
  EXPECT_NEAR(d.sectionSpan, 0.6, 0.01);
  EXPECT_NEAR(d.maxDepth, 0.015, 0.001);
}

// The manhole of the manhole scenario's lane (seed 1), seen by the three frames of the sweep nearest
// it, merged by their true poses: as long as the 0.6 m section and as deep and wide as a rut, but
// flat in the middle and deepest at its rim, it is no rut; the rut beside it is. Without the bowl
// rule the manhole would be one.
TEST(RutFilter, ManholeSpanningTheSectionIsNoRut) {
  synth::LaneParams lane;
  lane.scenario = synth::Scenario::Manhole;
  const synth::Surface surface = synth::makeSurface(synth::laneSurface(lane, 1));
  ASSERT_EQ(surface.params().manholes.size(), 1u);
  const Eigen::Vector2d centre = surface.params().manholes.front().centre;
  const std::vector<RigidTransform> poses = synth::sweepPoses(surface, {}, {}, 1);
  std::vector<std::size_t> near(poses.size());
  std::iota(near.begin(), near.end(), std::size_t{0});
  const auto distance = [&](std::size_t k) { return (poses[k].translation().head<2>() - centre).norm(); };
  std::sort(near.begin(), near.end(),
            [&](std::size_t a, std::size_t b) { return distance(a) < distance(b); });
  near.resize(3);
  PointCloud c; // lane frame; each point from the frame whose camera is nearest it
  for (const std::size_t k : near) {
    const synth::Frame f = synth::renderFrame(surface, poses[k], {}, 1 + k);
    for (std::size_t i = 0; i < f.cloud.size(); ++i) {
      if (f.outlier[i]) continue;
      const Eigen::Vector3d q = poses[k] * f.cloud.world(i);
      const auto owner = *std::min_element(near.begin(), near.end(), [&](std::size_t a, std::size_t b) {
        return (poses[a].translation() - q).head<2>().norm() < (poses[b].translation() - q).head<2>().norm();
      });
      if (owner == k) c.push_back(q.x(), q.y(), q.z());
    }
  }
  // Ruts on the manhole, and elsewhere (the left wheel path's rut is in these frames too).
  const auto ruts = [&](const RutSegmentation& r, bool onManhole) {
    int n = 0;
    for (const Distress& d : r.distresses)
      n += d.cls == DistressClass::Rut && ((d.centroid.head<2>() - centre).norm() < 0.2) == onManhole;
    return n;
  };
  const RutSegmentation r = segmentRuts(c);
  EXPECT_EQ(ruts(r, true), 0);
  EXPECT_EQ(ruts(r, false), 1);
  RutParams noBowl;
  noBowl.measure.rut.minBowl = 0;
  EXPECT_EQ(ruts(segmentRuts(c, noBowl), true), 1);
}
