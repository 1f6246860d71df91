#include "paths.hpp"
#include "pave/cluster.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <vector>

namespace {

using pave::kNoise;
using pave::PointRole;

// Coordinates kept as three arrays, the way a PointCloud holds them.
struct Points {
  std::vector<double> x, y, z;
  pave::PointsView view() const { return {x, y, z}; }
  std::size_t size() const { return x.size(); }
  void add(double px, double py, double pz) { x.push_back(px), y.push_back(py), z.push_back(pz); }
};

double distance(const pave::PointsView& p, std::size_t i, std::size_t j) {
  const double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j];
  const double dz = p.z.empty() ? 0.0 : p.z[i] - p.z[j];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// scikit-learn's DBSCAN written out in O(n²): neighbourhoods by brute force, then dbscan_inner's
// depth-first expansion from each unlabelled core point in input order.
std::vector<int> bruteForceDbscan(const pave::PointsView& p, double eps, int minPts,
                                  std::vector<bool>& core) {
  const std::size_t n = p.size();
  std::vector<std::vector<std::size_t>> neighbours(n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      const double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j];
      const double dz = p.z.empty() ? 0.0 : p.z[i] - p.z[j];
      if (dx * dx + dy * dy + dz * dz <= eps * eps) neighbours[i].push_back(j);
    }
  core.assign(n, false);
  for (std::size_t i = 0; i < n; ++i) core[i] = neighbours[i].size() >= static_cast<std::size_t>(minPts);
  std::vector<int> labels(n, kNoise);
  int next = 0;
  for (std::size_t start = 0; start < n; ++start) {
    if (labels[start] != kNoise || !core[start]) continue;
    std::vector<std::size_t> stack{start};
    while (!stack.empty()) {
      const std::size_t i = stack.back();
      stack.pop_back();
      if (labels[i] != kNoise) continue;
      labels[i] = next;
      if (core[i])
        for (const std::size_t j : neighbours[i])
          if (labels[j] == kNoise) stack.push_back(j);
    }
    ++next;
  }
  return labels;
}

// Silhouette by its definition, O(n²), noise left out.
double bruteForceSilhouette(const pave::PointsView& p, const std::vector<int>& labels) {
  std::map<int, std::vector<std::size_t>> clusters;
  for (std::size_t i = 0; i < labels.size(); ++i)
    if (labels[i] >= 0) clusters[labels[i]].push_back(i);
  double sum = 0;
  std::size_t count = 0;
  for (const auto& [label, members] : clusters)
    for (const std::size_t i : members) {
      ++count;
      if (members.size() == 1) continue;
      double a = 0, b = INFINITY;
      for (const std::size_t j : members) a += distance(p, i, j);
      a /= double(members.size() - 1);
      for (const auto& [other, others] : clusters) {
        if (other == label) continue;
        double d = 0;
        for (const std::size_t j : others) d += distance(p, i, j);
        b = std::min(b, d / double(others.size()));
      }
      sum += (b - a) / std::max(a, b);
    }
  return sum / double(count);
}

Points randomBlobs(std::size_t n, int dims, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 0.05);
  Points p;
  for (std::size_t i = 0; i < n; ++i) {
    const int c = static_cast<int>(i % 4);
    const bool noise = i % 7 == 0;
    p.add(noise ? u(rng) : 0.2 + 0.6 * (c & 1) + g(rng), noise ? u(rng) : 0.2 + 0.6 * (c >> 1) + g(rng),
          dims == 3 ? (noise ? u(rng) : 0.5 + g(rng)) : 0.0);
  }
  if (dims == 2) p.z.clear();
  return p;
}

// A patch of road surface sampled every `spacing` m with jitter, 20 mm deep ruts along x.
Points surfacePatch(std::size_t side, double spacing, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.3 * spacing, 0.3 * spacing);
  std::normal_distribution<double> noise(0, 0.0005);
  Points p;
  p.x.reserve(side * side), p.y.reserve(side * side), p.z.reserve(side * side);
  for (std::size_t r = 0; r < side; ++r)
    for (std::size_t c = 0; c < side; ++c) {
      const double x = double(c) * spacing + jitter(rng), y = double(r) * spacing + jitter(rng);
      p.add(x, y, -0.02 * std::pow(std::sin(std::numbers::pi * y / 0.9), 2) + noise(rng));
    }
  return p;
}

void expectSameClusters(const pave::Clusters& got, const std::vector<int>& labels,
                        const std::vector<bool>& core) {
  ASSERT_EQ(got.labels.size(), labels.size());
  std::size_t wrongLabel = 0, wrongCore = 0;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    wrongLabel += got.labels[i] != labels[i];
    wrongCore += (got.roles[i] == PointRole::Core) != core[i];
  }
  EXPECT_EQ(wrongLabel, 0u);
  EXPECT_EQ(wrongCore, 0u);
  EXPECT_EQ(got.count, labels.empty() ? 0 : *std::max_element(labels.begin(), labels.end()) + 1);
}

// ---- scikit-learn reference outputs (tests/data/make_cluster_reference.py) ----

struct Dataset {
  std::string name;
  Points points;
  nlohmann::json json;
};

const std::vector<Dataset>& referenceDatasets() {
  static const std::vector<Dataset> sets = [] {
    std::ifstream in(std::string(PAVE_TEST_DATA) + "/cluster_reference.json");
    const auto j = nlohmann::json::parse(in);
    std::vector<Dataset> out;
    for (const auto& d : j.at("datasets")) {
      Dataset s{d.at("name"), {}, d};
      for (const auto& q : d.at("points")) {
        s.points.x.push_back(q[0]);
        s.points.y.push_back(q[1]);
        if (q.size() == 3) s.points.z.push_back(q[2]);
      }
      out.push_back(std::move(s));
    }
    return out;
  }();
  return sets;
}

TEST(DbscanReference, SameCorePointsPartitionBorderAndNoiseAsSklearn) {
  ASSERT_EQ(referenceDatasets().size(), 4u);
  std::size_t cases = 0, borders = 0, contested = 0;
  for (const auto& set : referenceDatasets()) {
    const auto p = set.points.view();
    for (const auto& c : set.json.at("dbscan")) {
      SCOPED_TRACE(set.name + " eps " + std::to_string(double(c.at("eps"))));
      const pave::DbscanParams params{c.at("eps"), c.at("min_samples")};
      const auto got = pave::dbscan(p, params);
      const auto want = c.at("labels").get<std::vector<int>>();
      std::vector<bool> wantCore(p.size(), false);
      for (const int i : c.at("core_sample_indices")) wantCore[i] = true;

      // Core points: the same set, and the same partition (a one-to-one map of labels).
      std::map<int, int> toSklearn, fromSklearn;
      for (std::size_t i = 0; i < p.size(); ++i) {
        ASSERT_EQ(got.roles[i] == PointRole::Core, wantCore[i]) << "point " << i;
        if (!wantCore[i]) continue;
        ASSERT_EQ(toSklearn.emplace(got.labels[i], want[i]).first->second, want[i]) << "point " << i;
        ASSERT_EQ(fromSklearn.emplace(want[i], got.labels[i]).first->second, got.labels[i]) << "point " << i;
      }
      EXPECT_EQ(got.count, static_cast<int>(fromSklearn.size()));
      for (std::size_t i = 0; i < p.size(); ++i) {
        // Noise: the same set.
        ASSERT_EQ(got.labels[i] == kNoise, want[i] == kNoise) << "point " << i;
        if (wantCore[i] || want[i] == kNoise) continue;
        // Border points: in the cluster of a core point within eps; with the convention shared with
        // sklearn (lowest-numbered adjacent cluster), the same cluster as sklearn's.
        ++borders;
        EXPECT_EQ(got.roles[i], PointRole::Border);
        std::set<int> adjacent;
        for (std::size_t j = 0; j < p.size(); ++j)
          if (wantCore[j] && distance(p, i, j) <= params.eps) adjacent.insert(got.labels[j]);
        EXPECT_TRUE(adjacent.count(got.labels[i])) << "point " << i;
        contested += adjacent.size() > 1;
        EXPECT_EQ(toSklearn.at(got.labels[i]), want[i]) << "point " << i;
      }
      // Clusters numbered alike, so the labels are equal outright.
      EXPECT_EQ(got.labels, want);
      ++cases;
    }
  }
  EXPECT_EQ(cases, 12u);
  EXPECT_GT(borders, 100u);
  EXPECT_GT(contested, 0u); // the border rule is exercised where it matters
}

TEST(SilhouetteReference, EqualsSklearnSilhouetteScoreWithoutNoise) {
  std::size_t cases = 0;
  for (const auto& set : referenceDatasets()) {
    const auto p = set.points.view();
    for (const auto& s : set.json.at("silhouette")) {
      const auto labels =
          s.contains("labels")
              ? set.json.at("labellings").at(s.at("labels").get<std::string>()).get<std::vector<int>>()
              : set.json.at("dbscan").at(s.at("dbscan").get<int>()).at("labels").get<std::vector<int>>();
      const auto got = pave::silhouette(p, labels);
      EXPECT_TRUE(got.exact);
      EXPECT_NEAR(got.score, s.at("score").get<double>(), 1e-9) << set.name << " " << s.dump().substr(0, 40);
      ++cases;
    }
  }
  EXPECT_EQ(cases, 20u);
}

// ---- DBSCAN ----

TEST(Dbscan, EqualsBruteForceSklearnAlgorithmOnRandomData) {
  for (const int dims : {2, 3})
    for (const double eps : {0.02, 0.05, 0.12})
      for (const int minPts : {1, 4, 15}) {
        SCOPED_TRACE(std::to_string(dims) + "D eps " + std::to_string(eps) + " minPts " +
                     std::to_string(minPts));
        const Points p = randomBlobs(1500, dims, 11 + dims);
        std::vector<bool> core;
        const auto want = bruteForceDbscan(p.view(), eps, minPts, core);
        expectSameClusters(pave::dbscan(p.view(), {eps, minPts}), want, core);
      }
}

TEST(Dbscan, ExactOnDuplicatesLatticeTiesAndAHugeExtent) {
  Points p;
  // A 1 cm lattice clustered at eps = 1 cm: every neighbour at exactly eps (kept, d ≤ eps).
  for (int r = 0; r < 20; ++r)
    for (int c = 0; c < 20; ++c) p.add(0.01 * c, 0.01 * r, 0.0);
  for (int k = 0; k < 6; ++k) p.add(0.5, 0.5, 0.0); // duplicates: a cluster of one place
  p.add(9.0e6, -3.0e6, 100.0);                      // far away: the grid must not need 10¹² cells
  p.add(9.0e6 + 0.005, -3.0e6, 100.0);
  for (const int minPts : {2, 5, 6}) {
    std::vector<bool> core;
    const auto want = bruteForceDbscan(p.view(), 0.01, minPts, core);
    expectSameClusters(pave::dbscan(p.view(), {0.01, minPts}), want, core);
  }
}

TEST(Dbscan, PlanarViewClustersOnXyOnly) {
  Points p;
  for (int i = 0; i < 50; ++i) p.add(0.001 * i, 0, i % 2 ? 1.0 : 0.0); // two layers 1 m apart in z
  const auto in3d = pave::dbscan(p.view(), {0.005, 3});
  const auto inPlan = pave::dbscan(p.view().planar(), {0.005, 3});
  EXPECT_EQ(in3d.count, 2);
  EXPECT_EQ(inPlan.count, 1);
  EXPECT_EQ(inPlan.noise, 0u);
}

TEST(Dbscan, NothingToClusterIsNotAnError) {
  const Points empty;
  const auto none = pave::dbscan(empty.view(), {});
  EXPECT_EQ(none.count, 0);
  EXPECT_TRUE(none.labels.empty());
  Points sparse;
  for (int i = 0; i < 10; ++i) sparse.add(i, 0, 0);
  const auto all = pave::dbscan(sparse.view(), {0.1, 2});
  EXPECT_EQ(all.count, 0);
  EXPECT_EQ(all.noise, 10u);
  EXPECT_DOUBLE_EQ(all.noiseFraction(), 1.0);
}

TEST(Dbscan, RejectsBadParametersAndCoordinates) {
  Points p;
  p.add(0, 0, 0);
  EXPECT_THROW(pave::dbscan(p.view(), {0.0, 5}), pave::Error);
  EXPECT_THROW(pave::dbscan(p.view(), {-1.0, 5}), pave::Error);
  EXPECT_THROW(pave::dbscan(p.view(), {NAN, 5}), pave::Error);
  EXPECT_THROW(pave::dbscan(p.view(), {0.1, 0}), pave::Error);
  Points nan = p;
  nan.add(NAN, 0, 0);
  EXPECT_THROW(pave::dbscan(nan.view(), {}), pave::Error);
  Points ragged = p;
  ragged.z.push_back(1);
  EXPECT_THROW(pave::dbscan(ragged.view(), {}), pave::Error);
  Points farApart = p;
  farApart.add(1e8, 0, 0); // 10¹⁰ cells of eps/√3 along x: a message, not a wrong answer
  EXPECT_THROW(pave::dbscan(farApart.view(), {0.01, 2}), pave::Error);
}

TEST(Dbscan, ViewsOfACloudAndOfAMatrixGiveTheSameClusters) {
  const Points p = randomBlobs(800, 3, 3);
  pave::PointCloud cloud;
  for (std::size_t i = 0; i < p.size(); ++i) cloud.push_back(p.x[i], p.y[i], p.z[i]);
  Eigen::MatrixX3d m(p.size(), 3);
  for (std::size_t i = 0; i < p.size(); ++i) m.row(Eigen::Index(i)) << p.x[i], p.y[i], p.z[i];
  const auto direct = pave::dbscan(p.view(), {0.05, 5});
  EXPECT_EQ(pave::dbscan(pave::pointsView(cloud), {0.05, 5}).labels, direct.labels);
  EXPECT_EQ(pave::dbscan(pave::pointsView(m), {0.05, 5}).labels, direct.labels);
}

TEST(Dbscan, SameLabelsOnOneAndTwoThreads) {
  const Points p = surfacePatch(500, 0.0015, 21); // 250 000 points
  const pave::DbscanParams params{0.003, 10};
  pave::Clusters one, two;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = pave::dbscan(p.view(), params);
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    two = pave::dbscan(p.view(), params);
  }
  EXPECT_GT(one.count, 0);
  EXPECT_EQ(one.labels, two.labels);
  EXPECT_EQ(one.roles, two.roles);
}

// ---- silhouette ----

TEST(Silhouette, EqualsDefinitionAndIsUndefinedForFewerThanTwoClusters) {
  const Points p = randomBlobs(600, 3, 5);
  const auto clusters = pave::dbscan(p.view(), {0.05, 5});
  ASSERT_GE(clusters.count, 2);
  EXPECT_NEAR(pave::silhouette(p.view(), clusters.labels).score,
              bruteForceSilhouette(p.view(), clusters.labels), 1e-12);

  std::vector<int> one(p.size(), 0);
  one[0] = kNoise;
  EXPECT_FALSE(pave::silhouette(p.view(), one).defined());
  std::vector<int> singletons(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) singletons[i] = static_cast<int>(i);
  EXPECT_FALSE(pave::silhouette(p.view(), singletons).defined());
  EXPECT_THROW(pave::silhouette(p.view(), std::vector<int>(3, 0)), pave::Error);
}

TEST(Silhouette, SampledEstimateIsCloseToExactAndSeeded) {
  const Points p = randomBlobs(12000, 3, 8);
  const auto clusters = pave::dbscan(p.view(), {0.04, 8});
  ASSERT_GE(clusters.count, 2);
  pave::SilhouetteParams all;
  all.sampleSize = p.size();
  const auto exact = pave::silhouette(p.view(), clusters.labels, all);
  ASSERT_TRUE(exact.exact);
  const auto sampled = pave::silhouette(p.view(), clusters.labels);
  EXPECT_FALSE(sampled.exact);
  EXPECT_EQ(sampled.evaluated, 2000u);
  EXPECT_NEAR(sampled.score, exact.score, 0.02);
  EXPECT_EQ(pave::silhouette(p.view(), clusters.labels).score, sampled.score);
  pave::SilhouetteParams other;
  other.seed = 2;
  EXPECT_NE(pave::silhouette(p.view(), clusters.labels, other).score, sampled.score);
}

// ---- parameter choice ----

TEST(ChooseDbscanParams, SilhouettePicksTheRutPairOverFragmentsAndMerges) {
  const auto& rut = referenceDatasets().at(2);
  ASSERT_EQ(rut.name, "rut_pair");
  pave::DbscanSearchParams search;
  search.eps = {0.01, 0.03, 0.045, 0.5};
  search.minPts = {4, 8};
  const auto choice = pave::chooseDbscanParams(rut.points.view(), search);
  ASSERT_TRUE(choice.found());
  EXPECT_EQ(choice.table.size(), 8u);
  EXPECT_EQ(choice.clusters, 2);
  EXPECT_NEAR(choice.best.eps, 0.045, 1e-12);
  for (const auto& row : choice.table) {
    if (row.params.eps == 0.5) {
      EXPECT_TRUE(row.skipped) << "one cluster: silhouette undefined";
    }
    if (row.params.eps == 0.01) {
      EXPECT_TRUE(row.skipped) << "mostly noise";
    }
    if (!row.skipped) {
      EXPECT_LE(row.silhouette, choice.silhouette);
    }
  }
}

TEST(ChooseDbscanParams, NoCandidateQualifyingIsAValidResult) {
  Points p;
  for (int i = 0; i < 100; ++i) p.add(0.001 * i, 0, 0);
  pave::DbscanSearchParams search;
  search.eps = {0.01};
  search.minPts = {3};
  const auto choice = pave::chooseDbscanParams(p.view(), search);
  EXPECT_FALSE(choice.found());
  ASSERT_EQ(choice.table.size(), 1u);
  EXPECT_EQ(choice.table[0].clusters, 1);
}

TEST(ChooseDbscanParams, DerivesEpsCandidatesFromDensityWhenNoneGiven) {
  const auto& rut = referenceDatasets().at(2);
  pave::DbscanSearchParams search;
  search.minPts = {8};
  const auto choice = pave::chooseDbscanParams(rut.points.view(), search);
  ASSERT_EQ(choice.table.size(), search.epsFactors.size());
  ASSERT_TRUE(choice.found());
  EXPECT_EQ(choice.clusters, 2);
}

TEST(SuggestEps, DensityRuleReproducesTheUavPaperChoice) {
  // UAV paper §3.3: 2028.7 points/m², eps 10 cm, MinPts 50.
  const double spacing = 1.0 / std::sqrt(2028.7);
  Points p;
  for (int r = 0; r < 120; ++r)
    for (int c = 0; c < 120; ++c) p.add(c * spacing, r * spacing, 0.0);
  const auto s = pave::suggestEps(p.view(), {});
  EXPECT_NEAR(s.density, 2028.7, 2028.7 * 0.05);
  EXPECT_NEAR(s.spacing, spacing, spacing * 0.03);
  EXPECT_NEAR(s.densityEps, 0.1, 0.003);
  EXPECT_EQ(s.eps, s.densityEps);
  EXPECT_EQ(pave::suggestMinPts(2028.7, 0.1), 50);
}

TEST(SuggestEps, KneeOfKDistancesLiesBetweenClusterAndNoiseScales) {
  // Two dense ruts (≈ 3 mm spacing) and sparse candidates (≈ 60 mm) over a lane.
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0, 1);
  Points p;
  for (int i = 0; i < 40000; ++i) p.add(2.0 * u(rng), (i % 2 ? 0.45 : -0.45) + 0.2 * (u(rng) - 0.5), -0.01);
  for (int i = 0; i < 800; ++i) p.add(2.0 * u(rng), 1.6 * (u(rng) - 0.5), -0.01);
  pave::EpsParams params;
  params.minPts = 10;
  params.rule = pave::EpsRule::KDistanceKnee;
  const auto s = pave::suggestEps(p.view(), params);
  EXPECT_EQ(s.eps, s.kneeEps);
  EXPECT_GT(s.kneeEps, 0.005);
  EXPECT_LT(s.kneeEps, 0.04);
  const auto clusters = pave::dbscan(p.view(), {s.kneeEps, params.minPts});
  EXPECT_EQ(clusters.count >= 2 && clusters.count <= 6, true) << clusters.count;
  EXPECT_GT(clusters.noise, 400u);
}

} // namespace
