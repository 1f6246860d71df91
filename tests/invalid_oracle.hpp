// A reader's invalid points against a one-by-one oracle, shared by the PLY and PCD tests: points in
// UTM coordinates with a NaN or an exact (0, 0, 0) at a leading run, at regular strides, around a
// block edge and at the end; which of them a reader must keep (in order) and drop (their indices).
#pragma once

#include "pave/core.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace pave::test {

struct InvalidOracle {
  std::vector<Eigen::Vector3d> points; // as written (z rounded to float: the files store it so)
  std::vector<std::uint64_t> dropped;  // indices of the invalid ones
  std::vector<Eigen::Vector3d> kept;   // the valid ones, in order
};

// n points; the ten either side of `blockEdge` (a reader's block boundary) are NaN.
inline InvalidOracle invalidOracle(std::uint64_t seed, std::uint64_t n, std::uint64_t blockEdge) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 5);
  InvalidOracle o;
  for (std::uint64_t i = 0; i < n; ++i) {
    Eigen::Vector3d p(731245 + u(rng), 4561020 + u(rng), static_cast<float>(312 + u(rng)));
    const bool nan = i < 3 || i % 997 == 0 || (i + 10 >= blockEdge && i < blockEdge + 10);
    const bool zero = i % 1301 == 5 || i == n - 1;
    if (nan) p.y() = NAN;
    if (zero) p.setZero();
    (nan || zero ? o.dropped.push_back(i) : o.kept.push_back(p));
    o.points.push_back(p);
  }
  return o;
}

// The cloud read from the oracle's points, each written with a uint "index" attribute: kept and
// dropped as the oracle says, the origin from the first valid point, every index where it was.
inline void expectAsOracle(const PointCloud& c, const InvalidOracle& o) {
  ASSERT_EQ(c.size(), o.kept.size());
  EXPECT_EQ(c.dropped.index, o.dropped);
  EXPECT_EQ(c.origin, Eigen::Vector3d(731000, 4561000, 0));
  const Attribute& index = *c.attribute("index");
  for (std::size_t i = 0; i < c.size(); ++i) {
    ASSERT_EQ(c.world(i), o.kept[i]) << i;
    ASSERT_EQ(static_cast<std::uint64_t>(index.values[i]), inputIndex(c, i)) << i;
  }
}

} // namespace pave::test
