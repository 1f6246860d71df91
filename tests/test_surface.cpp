// Surface geometry (issue 6 items 1–2): normals against brute-force PCA, Euclidean clustering against
// brute-force connected components, hulls against their definitions, road extraction against the
// truth of a synthetic road, the distress points' CDF threshold against a sort.
#include "pave/cluster.hpp"
#include "pave/geometry.hpp"
#include "pave/surface.hpp"
#include "pave/synth.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <numeric>
#include <optional>
#include <random>
#include <vector>

namespace {

// A bumpy surface z = f(x, y) with noise, at UTM-size local coordinates (the cancellation test).
pave::PointCloud bumpy(std::size_t n, double offset, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 2);
  std::normal_distribution<double> noise(0, 0.002);
  pave::PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = u(rng), y = u(rng);
    const double z = 400 + 0.07 * y + 0.03 * x + 0.05 * std::sin(3 * x) * std::cos(2 * y) + noise(rng);
    c.x.push_back(offset + x);
    c.y.push_back(offset + y);
    c.z.push_back(z);
  }
  return c;
}

double angle(const Eigen::Vector3f& a, const Eigen::Vector3d& b) {
  return std::acos(std::min(1.0, std::abs(a.cast<double>().normalized().dot(b.normalized()))));
}

TEST(Normals, GridRunningSumsEqualBruteForcePcaOfTheSameWindow) {
  const pave::PointCloud c = bumpy(20000, 800.0, 3);
  const pave::GridNormalParams p{.radius = 0.15, .reach = 3};
  const pave::NormalField f = pave::gridNormals(c, p);
  const double cell = p.radius * std::sqrt(std::numbers::pi) / (2 * p.reach + 1);
  const double x0 = *std::min_element(c.x.begin(), c.x.end()), y0 = *std::min_element(c.y.begin(), c.y.end());
  const auto ix = [&](std::size_t i) { return static_cast<long>((c.x[i] - x0) / cell); };
  const auto iy = [&](std::size_t i) { return static_cast<long>((c.y[i] - y0) / cell); };
  for (std::size_t i = 0; i < c.size(); i += 97) {
    std::vector<Eigen::Vector3d> window;
    for (std::size_t j = 0; j < c.size(); ++j)
      if (std::abs(ix(j) - ix(i)) <= p.reach && std::abs(iy(j) - iy(i)) <= p.reach)
        window.push_back(c.local(j));
    ASSERT_EQ(f.neighbours[i], window.size());
    EXPECT_LT(angle(f.normal[i], pave::pcaNormal(window)), 1e-5) << "point " << i;
  }
}

TEST(Normals, RadiusNormalsEqualBruteForceBallPca) {
  const pave::PointCloud c = bumpy(3000, 0.0, 5);
  const pave::NormalField f = pave::radiusNormals(c, {.radius = 0.1});
  for (std::size_t i = 0; i < c.size(); i += 13) {
    std::vector<Eigen::Vector3d> ball;
    for (std::size_t j = 0; j < c.size(); ++j)
      if ((c.local(j) - c.local(i)).norm() <= 0.1) ball.push_back(c.local(j));
    ASSERT_EQ(f.neighbours[i], ball.size());
    EXPECT_LT(angle(f.normal[i], pave::pcaNormal(ball)), 1e-5);
  }
}

TEST(Normals, VerticalityOfAPlaneIsOneMinusTheCosineOfItsSlope) {
  pave::PointCloud c;
  for (double x = 0; x < 1; x += 0.01)
    for (double y = 0; y < 1; y += 0.01) c.push_back(x, y, 0.1 * x);
  const double expected = 1 - 1 / std::sqrt(1 + 0.01);
  for (const pave::NormalField& f : {pave::knnNormals(c, {.k = 12}), pave::gridNormals(c, {.radius = 0.1}),
                                     pave::radiusNormals(c, {.radius = 0.05})}) {
    const std::vector<float> v = pave::verticality(f);
    EXPECT_NEAR(v[5050], expected, 1e-5);
    EXPECT_EQ(f.undefined, 0u);
  }
}

// Brute force: connected components of the graph of points within `eps` (union–find over all pairs).
std::vector<int> components(const std::vector<double>& x, const std::vector<double>& y,
                            const std::vector<double>& z, double eps) {
  std::vector<int> parent(x.size());
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&](int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  for (std::size_t i = 0; i < x.size(); ++i)
    for (std::size_t j = i + 1; j < x.size(); ++j) {
      const double d2 =
          (x[i] - x[j]) * (x[i] - x[j]) + (y[i] - y[j]) * (y[i] - y[j]) + (z[i] - z[j]) * (z[i] - z[j]);
      if (d2 <= eps * eps) parent[find(static_cast<int>(i))] = find(static_cast<int>(j));
    }
  std::vector<int> out(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) out[i] = find(static_cast<int>(i));
  return out;
}

TEST(Clustering, EuclideanClustersAreTheBruteForceConnectedComponents) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 3);
  std::vector<double> x, y, z;
  for (int i = 0; i < 1500; ++i) x.push_back(u(rng)), y.push_back(u(rng)), z.push_back(0.1 * u(rng));
  const pave::Clusters c = pave::dbscan(pave::PointsView{x, y, z}, {.eps = 0.06, .minPts = 1});
  const std::vector<int> truth = components(x, y, z, 0.06);
  // The same partition: two points share a cluster exactly when they share a component.
  for (std::size_t i = 0; i < x.size(); i += 7)
    for (std::size_t j = 0; j < x.size(); j += 3) EXPECT_EQ(c.labels[i] == c.labels[j], truth[i] == truth[j]);
  EXPECT_EQ(c.noise, 0u);
}

TEST(Hulls, ConvexHullHoldsEveryPointAndIsMadeOfThem) {
  std::mt19937_64 rng(2);
  std::normal_distribution<double> g(0, 1);
  std::vector<Eigen::Vector2d> p;
  for (int i = 0; i < 500; ++i) p.emplace_back(g(rng), 0.3 * g(rng));
  const auto h = pave::convexHull(p);
  ASSERT_GE(h.size(), 3u);
  EXPECT_GT(pave::polygonArea(h), 0); // counter-clockwise
  for (const auto& q : p) EXPECT_TRUE(pave::insideConvex(h, q));
  for (const auto& v : h) EXPECT_NE(std::find(p.begin(), p.end(), v), p.end());
  EXPECT_FALSE(pave::insideConvex(h, {100, 0}));
  const auto grown = pave::offsetConvex(h, 0.5);
  for (const auto& v : h) EXPECT_TRUE(pave::insideConvex(grown, v + Eigen::Vector2d(0.45, 0)));
}

TEST(Hulls, AlphaShapeFollowsAConcaveLShape) {
  // An L of two 1 × 0.2 m bars on a 1 cm grid: area 0.36 m², perimeter 4 m.
  std::vector<Eigen::Vector2d> p;
  for (double x = 0.005; x < 1; x += 0.01)
    for (double y = 0.005; y < 1; y += 0.01)
      if (x < 0.2 || y < 0.2) p.emplace_back(x, y);
  const auto rings = pave::alphaShape(p, {.alpha = 0.02});
  ASSERT_EQ(rings.size(), 1u);
  EXPECT_NEAR(pave::polygonArea(rings[0]), 0.36, 0.02);
  EXPECT_NEAR(pave::polygonPerimeter(rings[0]), 4.0, 0.15);
  EXPECT_NEAR(pave::polygonArea(pave::convexHull(p)), 0.66, 0.01); // 0.99² less the 0.8² / 2 notch
}

TEST(Voxels, CentroidsAndOnePointPerVoxel) {
  pave::PointCloud c;
  c.push_back(0.01, 0.01, 0.01);
  c.push_back(0.03, 0.05, 0.01);
  c.push_back(0.15, 0.01, 0.01);
  const pave::Voxels v = pave::voxelGrid(c, 0.1);
  ASSERT_EQ(v.count.size(), 2u);
  EXPECT_NEAR(v.x[0], 0.02, 1e-12);
  EXPECT_NEAR(v.y[0], 0.03, 1e-12);
  EXPECT_EQ(v.count[0], 2u);
  EXPECT_EQ(pave::resampleIndices(c, 0.1).size(), 2u);
}

TEST(Measure, BisquarePlaneIgnoresAThirdOfOutliers) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> noise(0, 0.001);
  std::vector<double> x, y, z;
  for (int i = 0; i < 3000; ++i) {
    x.push_back(u(rng)), y.push_back(u(rng));
    const double plane = 1 + 0.05 * x.back() - 0.02 * y.back();
    z.push_back(plane + noise(rng) - (i % 3 == 0 ? 0.03 + 0.03 * u(rng) : 0.0)); // a pothole's floor
  }
  const pave::RobustPlane p = pave::fitBisquarePlane(x, y, z);
  ASSERT_TRUE(p.valid);
  EXPECT_NEAR(p.height(0.5, 0.5), 1 + 0.025 - 0.01, 3e-4);
  EXPECT_NEAR(p.coefficients[1], 0.05, 1e-3);
  EXPECT_LT(p.scale, 0.002); // the MAD over all residuals: σ inflated by the third that are outliers
}

TEST(Road, ExtractionOfASyntheticRoadMatchesItsTruth) {
  pave::synth::RoadParams rp;
  rp.length = 8;
  rp.spacing = 0.015;
  rp.seed = 4;
  const pave::synth::RoadSurvey road = pave::synth::makeRoad(rp);
  const pave::PointCloud& c = road.cloud;
  const pave::NormalField f = pave::gridNormals(c, {.radius = 15 * 0.015});
  pave::RoadExtractionParams p;
  p.grow = 15 * 0.015;
  const pave::RoadExtraction r = pave::extractRoad(c, pave::verticality(f), f, p);
  const pave::Attribute* cls = c.attribute("class");
  std::size_t tp = 0, fp = 0, fn = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const bool t = cls->values[i] >= 0, q = r.road[i] != 0;
    tp += t && q, fp += !t && q, fn += t && !q;
  }
  const double f1 = 2.0 * double(tp) / double(2 * tp + fp + fn);
  EXPECT_GT(f1, 0.98) << "tp " << tp << " fp " << fp << " fn " << fn;
  // The paper's clipping by the convex hull alone misses the band next to the kerbs.
  p.normalise = false;
  const pave::RoadExtraction hullOnly = pave::extractRoad(c, pave::verticality(f), f, p);
  EXPECT_LT(hullOnly.roadPoints, r.roadPoints);
}

TEST(Road, NoHorizontalSurfaceIsNoRoad) {
  pave::PointCloud wall;
  for (double y = 0; y < 2; y += 0.01)
    for (double z = 0; z < 2; z += 0.01) wall.push_back(5.0, y, z);
  const pave::NormalField f = pave::gridNormals(wall, {.radius = 0.1});
  try {
    pave::extractRoad(wall, pave::verticality(f), f);
    FAIL() << "a wall was taken for a road";
  } catch (const pave::Error& e) {
    EXPECT_NE(std::string(e.what()).find("no road"), std::string::npos) << e.what();
  }
}

// UAV paper §3.3, Fig. 8: the threshold is the verticality the road's CDF reaches at the probability
// (the k-th smallest road value, k = ⌊p · (n − 1)⌋: by sorting), the points off the road taking no
// part; the distress points are the road points above it (a brute-force count).
TEST(DistressPoints, CdfThresholdIsTheRoadsOrderStatisticAndTheDistressPointsLieAboveIt) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<float> u(0.0f, 0.2f);
  std::vector<float> v(5000);
  std::vector<std::uint8_t> road(v.size());
  std::vector<float> sorted;
  for (std::size_t i = 0; i < v.size(); ++i) {
    v[i] = u(rng);
    road[i] = rng() % 4 != 0;
    if (road[i]) sorted.push_back(v[i]);
  }
  std::sort(sorted.begin(), sorted.end());
  for (const double p : {0.0, 0.5, 0.9, 1.0}) {
    const auto k = static_cast<std::size_t>(p * static_cast<double>(sorted.size() - 1));
    const std::optional<float> t = pave::verticalityCdfThreshold(v, road, p);
    ASSERT_TRUE(t.has_value());
    EXPECT_EQ(*t, sorted[k]) << "p " << p;
    const std::vector<std::uint8_t> distress = pave::verticalityCandidates(v, road, *t);
    ASSERT_EQ(distress.size(), v.size());
    std::size_t marked = 0;
    for (std::size_t i = 0; i < v.size(); ++i) {
      EXPECT_EQ(distress[i] != 0, road[i] && v[i] > *t) << "point " << i;
      marked += distress[i];
    }
    EXPECT_EQ(marked,
              static_cast<std::size_t>(sorted.end() - std::upper_bound(sorted.begin(), sorted.end(), *t)));
  }
  // Closed form: 0.00, 0.01, … 0.99 in any order, at 0.9 the 90th value; the probability clamped.
  std::vector<float> ramp(100);
  for (std::size_t i = 0; i < ramp.size(); ++i) ramp[i] = static_cast<float>(i) / 100.0f;
  std::shuffle(ramp.begin(), ramp.end(), rng);
  const std::vector<std::uint8_t> all(ramp.size(), 1), none(ramp.size(), 0);
  EXPECT_EQ(pave::verticalityCdfThreshold(ramp, all, 0.9).value_or(-1.0f), 89.0f / 100.0f);
  EXPECT_EQ(pave::verticalityCdfThreshold(ramp, all, 1.5).value_or(-1.0f), 99.0f / 100.0f);
  EXPECT_EQ(pave::verticalityCdfThreshold(ramp, all, -1.0).value_or(-1.0f), 0.0f);
  EXPECT_FALSE(pave::verticalityCdfThreshold(ramp, none, 0.9).has_value());
}

} // namespace
