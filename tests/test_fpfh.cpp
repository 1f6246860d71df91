// FPFH baseline: descriptors against committed Open3D 0.16 output (tests/data/fpfh_reference.txt,
// made by tests/data/make_fpfh_reference.cpp), normals, downsampling and matching against brute
// force, and registration of a bumpy surface under a known motion.
#include "paths.hpp"
#include "pave/registration.hpp"

#include "motion.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>

namespace {

using pave::test::motion;

struct Reference {
  pave::FpfhFeatureParams params;
  pave::PointCloud cloud;
  std::vector<Eigen::Vector3d> normals;
  std::map<std::size_t, std::vector<double>> fpfh; // point index → 33 values
};

Reference readReference() {
  std::ifstream in(std::string(PAVE_TEST_DATA) + "/fpfh_reference.txt");
  Reference r;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    std::string key;
    s >> key;
    if (key == "search") {
      s >> r.params.search.radius >> r.params.search.maxNeighbours;
    } else if (key == "p") {
      double x, y, z, nx, ny, nz;
      s >> x >> y >> z >> nx >> ny >> nz;
      r.cloud.push_back(x, y, z);
      r.normals.emplace_back(nx, ny, nz);
    } else if (key == "f") {
      std::size_t i;
      s >> i;
      std::vector<double> v(33);
      for (double& x : v) s >> x;
      r.fpfh[i] = v;
    }
  }
  return r;
}

TEST(Fpfh, DescriptorsMatchOpen3dToOneTenThousandth) {
  const Reference r = readReference();
  ASSERT_EQ(r.cloud.size(), 300u);
  ASSERT_EQ(r.fpfh.size(), 101u);
  const pave::FpfhDescriptors f = pave::computeFpfh(r.cloud, r.normals, r.params);
  ASSERT_EQ(f.size(), r.cloud.size());
  double worst = 0;
  for (const auto& [i, expected] : r.fpfh)
    for (int j = 0; j < 33; ++j) {
      const double got = f.at(i)[static_cast<std::size_t>(j)];
      EXPECT_NEAR(got, expected[static_cast<std::size_t>(j)], 1e-4) << "point " << i << " bin " << j;
      worst = std::max(worst, std::abs(got - expected[static_cast<std::size_t>(j)]));
    }
  std::printf("max |FPFH − Open3D| = %.3g (reference rounded to 5e-6)\n", worst);
  // the isolated last point has no neighbours: all zeros; the others sum to 200 per sub-histogram
  for (double v : f.at(299)) EXPECT_EQ(v, 0.0);
  for (int h = 0; h < 3; ++h) {
    double sum = 0;
    for (int j = 0; j < 11; ++j) sum += f.at(0)[static_cast<std::size_t>(11 * h + j)];
    EXPECT_NEAR(sum, 200.0, 1e-9);
  }
}

TEST(Fpfh, DescriptorsDoNotDependOnThreadCount) {
  const Reference r = readReference();
  const pave::FpfhDescriptors many = pave::computeFpfh(r.cloud, r.normals, r.params);
  const tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  EXPECT_EQ(pave::computeFpfh(r.cloud, r.normals, r.params).values, many.values);
}

TEST(Fpfh, NormalsOfATiltedPlaneAreItsUpwardNormal) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  const Eigen::Vector3d n = Eigen::Vector3d(0.2, -0.1, 1.0).normalized();
  pave::PointCloud c;
  for (int i = 0; i < 2000; ++i) {
    const double x = u(rng), y = u(rng);
    c.push_back(x, y, 0.3 - (n.x() * x + n.y() * y) / n.z()); // n · p = const
  }
  const std::vector<Eigen::Vector3d> normals = pave::estimateNormals(c);
  ASSERT_EQ(normals.size(), c.size());
  double worst = 0;
  for (const Eigen::Vector3d& m : normals) worst = std::max(worst, (m - n).norm());
  EXPECT_LT(worst, 1e-9);
  // pointing down instead when asked to
  pave::NormalParams down;
  down.up = -Eigen::Vector3d::UnitZ();
  EXPECT_LT((pave::estimateNormals(c, down)[0] + n).norm(), 1e-9);
}

TEST(Fpfh, VoxelDownsampleGivesCentroidsInVoxelOrder) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0.0, 0.02);
  pave::PointCloud c;
  c.origin = {700000.0, 5000000.0, 100.0};
  for (int i = 0; i < 500; ++i) {
    c.x.push_back(u(rng));
    c.y.push_back(u(rng));
    c.z.push_back(0.25 * u(rng));
  }
  const double voxel = 0.004;
  // brute force: Open3D's grid from the minimum corner less half a voxel
  Eigen::Vector3d lo = c.local(0);
  for (std::size_t i = 0; i < c.size(); ++i) lo = lo.cwiseMin(c.local(i));
  lo.array() -= 0.5 * voxel;
  std::map<std::array<long, 3>, std::pair<Eigen::Vector3d, int>> cells;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3d r = (c.local(i) - lo) / voxel;
    auto& cell = cells[{std::lround(std::floor(r.x())), std::lround(std::floor(r.y())),
                        std::lround(std::floor(r.z()))}];
    if (cell.second == 0) cell.first.setZero();
    cell.first += c.local(i);
    ++cell.second;
  }
  const pave::PointCloud d = pave::voxelDownsample(c, voxel);
  EXPECT_EQ(d.origin, c.origin);
  ASSERT_EQ(d.size(), cells.size());
  std::size_t k = 0;
  for (const auto& [key, cell] : cells) EXPECT_LT((d.local(k++) - cell.first / cell.second).norm(), 1e-15);
  // the input order does not matter
  pave::PointCloud reversed = c;
  std::reverse(reversed.x.begin(), reversed.x.end());
  std::reverse(reversed.y.begin(), reversed.y.end());
  std::reverse(reversed.z.begin(), reversed.z.end());
  const pave::PointCloud e = pave::voxelDownsample(reversed, voxel);
  ASSERT_EQ(e.size(), d.size());
  for (std::size_t i = 0; i < d.size(); ++i) EXPECT_LT((e.local(i) - d.local(i)).norm(), 1e-15);
}

TEST(Fpfh, MutualMatchesAgreeWithBruteForce) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 20.0);
  pave::FpfhDescriptors a, b;
  for (int i = 0; i < 150 * 33; ++i) a.values.push_back(u(rng));
  for (int i = 0; i < 170 * 33; ++i) b.values.push_back(u(rng));
  // half of a reappear in b, slightly perturbed, so that there are mutual pairs
  for (std::size_t i = 0; i < 75; ++i)
    for (std::size_t j = 0; j < 33; ++j) b.values[(2 * i) * 33 + j] = a.values[i * 33 + j] + 0.01 * u(rng);
  const auto nearestOf = [](const pave::FpfhDescriptors& from, std::size_t i,
                            const pave::FpfhDescriptors& in) {
    std::size_t best = 0;
    double bestD = INFINITY;
    for (std::size_t j = 0; j < in.size(); ++j) {
      double d = 0;
      for (std::size_t k = 0; k < 33; ++k) d += std::pow(from.at(i)[k] - in.at(j)[k], 2);
      if (d < bestD) {
        bestD = d;
        best = j;
      }
    }
    return best;
  };
  std::vector<std::pair<int, int>> expected;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::size_t j = nearestOf(a, i, b);
    if (nearestOf(b, j, a) == i) expected.emplace_back(static_cast<int>(i), static_cast<int>(j));
  }
  std::vector<std::pair<int, int>> got;
  for (const pave::Match& m : pave::matchFpfh(a, b)) got.emplace_back(m.source, m.target);
  EXPECT_GE(expected.size(), 75u);
  EXPECT_EQ(got, expected);
  EXPECT_EQ(pave::matchFpfh(a, b, false).size(), a.size());
}

// Gaussian bumps of 2–8 mm and 8–20 mm width on a plane: a surface with distinctive local shape.
struct Bumps {
  std::vector<Eigen::Vector4d> bumps; // x, y, height, width (m)
  explicit Bumps(std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> pos(-0.02, 0.30), h(0.002, 0.008), w(0.008, 0.02);
    for (int i = 0; i < 90; ++i) bumps.emplace_back(pos(rng), pos(rng), h(rng), w(rng));
  }
  double operator()(double x, double y) const {
    double z = 0;
    for (const Eigen::Vector4d& b : bumps)
      z += b[2] * std::exp(-(std::pow(x - b[0], 2) + std::pow(y - b[1], 2)) / (2 * b[3] * b[3]));
    return z;
  }
};

// The surface sampled on a jittered 1 mm grid over [x0, x0 + 0.2] × [0, 0.2], each point moved by T.
pave::PointCloud sample(const Bumps& s, double x0, const pave::RigidTransform& T, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.0004, 0.0004);
  pave::PointCloud c;
  for (int i = 0; i < 200; ++i)
    for (int j = 0; j < 200; ++j) {
      const double x = x0 + 0.001 * j + jitter(rng), y = 0.001 * i + jitter(rng);
      const Eigen::Vector3d p = T * Eigen::Vector3d(x, y, s(x, y));
      c.push_back(p.x(), p.y(), p.z());
    }
  return c;
}

TEST(Fpfh, RegistersABumpySurfaceUnderAKnownMotionToAMillimetre) {
  const Bumps surface(6);
  const pave::RigidTransform T = motion(0.12, 0.01, -0.015, {0.05, -0.02, 0.003});
  // target: the surface in its own frame; source: an overlapping part (70 %) in the moved frame
  const pave::PointCloud target = sample(surface, 0.0, pave::RigidTransform::Identity(), 7);
  const pave::PointCloud source = sample(surface, 0.06, T.inverse(), 8);
  const pave::RigidEstimate e = pave::registerFpfh(source, target);
  ASSERT_TRUE(e.found);
  double worst = 0;
  for (double x : {0.06, 0.2})
    for (double y : {0.0, 0.2}) {
      const Eigen::Vector3d p = T.inverse() * Eigen::Vector3d(x, y, 0.0);
      worst = std::max(worst, (e.transform * p - T * p).norm());
    }
  EXPECT_LT(worst, 0.001) << "inliers " << e.inliers.size() << ", rms " << e.rms;
}

TEST(Fpfh, RejectsEmptyCloudsAndNonPositiveVoxels) {
  pave::PointCloud c;
  for (int i = 0; i < 10; ++i) c.push_back(0.01 * i, 0.003 * i * i, 0.0);
  const pave::PointCloud empty;
  EXPECT_THROW(pave::registerFpfh(empty, c), pave::Error);
  EXPECT_THROW(pave::registerFpfh(c, empty), pave::Error);
  EXPECT_THROW(pave::describeFpfh(empty), pave::Error);
  EXPECT_THROW(pave::voxelDownsample(c, 0.0), pave::Error);
  EXPECT_THROW(pave::voxelDownsample(c, -0.003), pave::Error);
  EXPECT_THROW(pave::voxelDownsample(c, NAN), pave::Error);
  EXPECT_TRUE(pave::voxelDownsample(empty, 0.003).empty());
  pave::FpfhParams p;
  p.voxel = 0;
  EXPECT_THROW(pave::registerFpfh(c, c, p), pave::Error);
  const std::vector<Eigen::Vector3d> tooFew(3, Eigen::Vector3d::UnitZ());
  EXPECT_THROW(pave::computeFpfh(c, tooFew), pave::Error);
  pave::NormalParams n;
  n.search.radius = 0;
  EXPECT_THROW(pave::estimateNormals(c, n), pave::Error);
}

} // namespace
