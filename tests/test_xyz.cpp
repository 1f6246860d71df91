#include "pave/io.hpp"

#include <gtest/gtest.h>

#include <sstream>
#include <vector>

namespace {

pave::PointCloud readText(const std::string& text, const pave::ReadOptions& options = {}) {
  std::istringstream in(text);
  return pave::readXyz(in, "t.xyz", text.size(), options);
}

// A strict read's error (strict refuses invalid points; every other error is the same either way).
void expectError(const std::string& text, const std::string& place) {
  try {
    readText(text, {.strict = true});
    ADD_FAILURE() << "no error for: " << text;
  } catch (const pave::Error& e) {
    EXPECT_NE(std::string(e.what()).find("t.xyz"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(place), std::string::npos) << e.what();
  }
}

TEST(Xyz, ReadsWhitespaceAndCommaColumnsWithHeader) {
  const auto a = readText("1 2 3\n4\t5  6\r\n");
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a.world(1), Eigen::Vector3d(4, 5, 6));
  const auto b = readText("X,Y,Z,Intensity\n1.5,2.5,3.5,100\n-1e-3,+2,3,7\n");
  ASSERT_EQ(b.size(), 2u);
  ASSERT_EQ(b.attributes.size(), 1u);
  EXPECT_EQ(b.attributes[0].name, "intensity");
  EXPECT_EQ(b.attributes[0].values[1], 7);
  EXPECT_DOUBLE_EQ(b.world(1).x(), -1e-3);
}

TEST(Xyz, HeaderMapsColumnsInAnyOrder) {
  const auto c = readText("# scanner export\n//intensity z x y\n9 3 1 2\n");
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c.world(0), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(c.attributes[0].values[0], 9);
}

TEST(Xyz, LastLineWithoutNewlineIsRead) { EXPECT_EQ(readText("1 2 3\n4 5 6").size(), 2u); }

TEST(Xyz, BadInputNamesTheLine) {
  expectError("1 2 3\n4 5\n", "line 2");
  expectError("1 2 3\n4 5 x\n", "line 2");
  expectError("1 2\n", "line 1");
  expectError("1 2 3\n4 nan 6\n", "line 2: point 1 has a NaN or infinite coordinate");
  expectError("1 2 3\n4 inf 6\n", "line 2");
  expectError("# c\n1 2 3\n0 0 0.0\n", "line 3: point 1 is at (0, 0, 0)");
  expectError("a b c d\n1 2 3\n", "line 2");
  expectError("   \n\n", "no data");
  expectError(std::string("1 2 3\n4 5\0 6", 12), "line 2");
}

TEST(Xyz, InvalidPointsAreDroppedCountedAndIndexed) {
  const auto c = readText("x y z i\nnan 1 2 7\n731245.5 4561020.25 312 8\n0 0 0 9\n# note\n\n"
                          "731246 4561021 -inf 10\n731247 4561022 313 11\n");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.inputPoints(), 5u);
  EXPECT_EQ(c.dropped.index, (std::vector<std::uint64_t>{0, 2, 3})); // data points, not lines
  EXPECT_EQ(c.dropped.nonFinite, 2u);
  EXPECT_EQ(c.dropped.zero, 1u);
  EXPECT_EQ(c.dropped.xyz[1], Eigen::Vector3d::Zero());
  EXPECT_EQ(c.origin, Eigen::Vector3d(731000, 4561000, 0)); // from the first valid point
  EXPECT_EQ(c.world(0), Eigen::Vector3d(731245.5, 4561020.25, 312));
  EXPECT_EQ(c.world(1), Eigen::Vector3d(731247, 4561022, 313));
  EXPECT_EQ(c.attribute("i")->values, (std::vector<double>{8, 11}));
}

TEST(Xyz, RoundTripIsExactAtUtmCoordinates) {
  pave::PointCloud c;
  c.origin = {731000, 4561000, 0};
  c.push_back(731245.1234, 4561020.5678, 312.3456789);
  c.push_back(731245.1235, 4561020.5679, 312.0);
  c.attributes.push_back({"intensity", pave::ScalarType::Float64, {1.0, 65535.0}});
  std::stringstream s;
  pave::writeXyz(c, s);
  const auto back = pave::readXyz(s, "m", s.str().size());
  ASSERT_EQ(back.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) EXPECT_EQ(back.world(i), c.world(i));
  EXPECT_EQ(back.attribute("intensity")->values[1], 65535.0);
}

} // namespace
