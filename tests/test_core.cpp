#include "pave/core.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <new>
#include <string>
#include <vector>

namespace {

TEST(Core, ErrorMessageNamesStageFilePlace) {
  const pave::Error e("ply", "scan.ply", "byte 40", "truncated");
  EXPECT_STREQ(e.what(), "ply: scan.ply: byte 40: truncated");
  EXPECT_EQ(e.place(), "byte 40");
  EXPECT_STREQ(pave::Error("plain").what(), "plain");
}

TEST(Core, OriginKeepsWorldCoordinatesOfUtmPoints) {
  pave::PointCloud c;
  c.origin = pave::suggestedOrigin({731245.1234, 4561020.5678, 312.0});
  EXPECT_EQ(c.origin, Eigen::Vector3d(731000, 4561000, 0));
  c.push_back(731245.1234, 4561020.5678, 312.0);
  EXPECT_NEAR(c.x[0], 245.1234, 1e-9);
  c.setOrigin({700000, 4500000, 300});
  EXPECT_NEAR(c.world(0).x(), 731245.1234, 1e-9);
  EXPECT_NEAR(c.world(0).y(), 4561020.5678, 1e-9);
  EXPECT_NEAR(c.z[0], 12.0, 1e-12);
}

TEST(Core, ValidateRejectsNanAndAttributeLengthMismatch) {
  pave::PointCloud c;
  c.push_back(0, 0, 0);
  c.push_back(1, std::numeric_limits<double>::quiet_NaN(), 0);
  EXPECT_THROW(c.validate("f"), pave::Error);
  c.y[1] = 0;
  EXPECT_NO_THROW(c.validate("f"));
  c.attributes.push_back({"intensity", pave::ScalarType::UInt16, {1.0}});
  EXPECT_THROW(c.validate("f"), pave::Error);
}

TEST(Core, AddAttributeReturnsExistingOrFilledNew) {
  pave::PointCloud c;
  c.push_back(0, 0, 0);
  c.push_back(1, 1, 1);
  auto& a = c.addAttribute("class", pave::ScalarType::Int32, -1);
  ASSERT_EQ(a.values.size(), 2u);
  EXPECT_EQ(a.values[1], -1);
  a.values[0] = 3;
  EXPECT_EQ(c.addAttribute("class", pave::ScalarType::Int32).values[0], 3);
  EXPECT_EQ(c.attribute("missing"), nullptr);
}

TEST(Core, TransformedMatchesDirectApplicationInWorldFrame) {
  pave::PointCloud c;
  c.origin = {500000, 4000000, 100};
  c.push_back(500001, 4000002, 103);
  pave::RigidTransform T = pave::RigidTransform::Identity();
  T.rotate(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  T.pretranslate(Eigen::Vector3d(1, -2, 0.5));
  const Eigen::Vector3d expected = T * Eigen::Vector3d(500001, 4000002, 103);
  const pave::PointCloud t = pave::transformed(c, T);
  EXPECT_LT((t.world(0) - expected).norm(), 1e-6);
}

TEST(Core, BoundsAndStatsOfRegularGrid) {
  pave::PointCloud c;
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < 100; ++j) c.push_back(i * 0.01, j * 0.01, 0.001 * i);
  const pave::CloudStats s = pave::cloudStats(c);
  EXPECT_EQ(s.points, 10000u);
  EXPECT_NEAR(s.bounds.max.x(), 0.99, 1e-12);
  EXPECT_NEAR(s.bounds.max.z(), 0.099, 1e-12);
  // 10 000 points on 1 m² at 1 cm spacing: 10 000 points/m², within the cell quantisation.
  EXPECT_NEAR(s.density, 10000, 1500);
  EXPECT_NEAR(s.spacing, 0.01, 0.001);
  EXPECT_TRUE(pave::cloudStats(pave::PointCloud{}).bounds.empty());
}

TEST(Core, HeightGridCellOfAndCentre) {
  pave::HeightGrid g(10.0, 20.0, 0.5, 4, 6);
  EXPECT_TRUE(std::isnan(g.at(3, 5)));
  g.at(1, 2) = 1.5f;
  EXPECT_TRUE(g.filled(1, 2));
  const auto rc = g.cellOf(11.2, 20.7);
  ASSERT_TRUE(rc);
  EXPECT_EQ(rc->first, 1);
  EXPECT_EQ(rc->second, 2);
  EXPECT_EQ(g.cellCentre(1, 2), Eigen::Vector2d(11.25, 20.75));
  EXPECT_FALSE(g.cellOf(9.99, 20.0));
  EXPECT_FALSE(g.cellOf(13.0, 20.0));
  EXPECT_THROW(pave::HeightGrid(0, 0, 0.0, 1, 1), pave::Error);
}

// The allocator tuning of the command: blocks still come and go as before, and where the kernel
// gives transparent huge pages on request (its "madvise" or "always" mode), a large block is backed
// by them once retainFreedMemory has been called (4 KiB pages cost a fault each on first touch).
TEST(Core, RetainFreedMemoryBacksLargeBlocksByHugePages) {
  std::ifstream mode("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string modes;
  std::getline(mode, modes);
  if (modes.find("[never]") != std::string::npos || modes.empty())
    GTEST_SKIP() << "transparent huge pages are off here: " << modes;
  const auto anonHuge = [] {
    std::ifstream smaps("/proc/self/smaps_rollup");
    std::string key;
    long kb = 0;
    while (smaps >> key)
      if (key == "AnonHugePages:" && smaps >> kb) return kb;
    return -1L;
  };
  if (anonHuge() < 0) GTEST_SKIP() << "no /proc/self/smaps_rollup";
  pave::retainFreedMemory();
  const long before = anonHuge();
  std::vector<double> v(std::size_t{8} << 20, 1.0); // 64 MiB, touched
  EXPECT_GE(anonHuge() - before, 32 * 1024) << "KiB of huge pages for a 64 MiB block";
  v.assign(16, 2.0);
  std::vector<std::vector<float>> small(1000, std::vector<float>(100, 3.0f));
  EXPECT_EQ(small[999][99], 3.0f);
  volatile std::size_t huge = std::size_t{1} << 62; // no address space holds it
  char* volatile kept = nullptr;
  EXPECT_THROW(kept = new char[huge], std::bad_alloc);
  delete[] kept;
}

} // namespace
