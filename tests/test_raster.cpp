#include "pave/raster.hpp"

#include <gtest/gtest.h>

#include <random>

namespace {

TEST(Raster, CellHeightIsMedianOfItsPoints) {
  pave::PointCloud c;
  for (double z : {0.001, 0.002, 0.010}) c.push_back(0.0005, 0.0005, z);
  c.push_back(0.0035, 0.0005, 0.004);
  pave::RasterParams p;
  p.rejectSpikes = false;
  const pave::Raster r = pave::rasterize(c, p);
  ASSERT_EQ(r.grid.rows, 1);
  ASSERT_EQ(r.grid.cols, 4);
  EXPECT_FLOAT_EQ(r.grid.at(0, 0), 0.002f);
  EXPECT_FLOAT_EQ(r.grid.at(0, 3), 0.004f);
  // The two empty cells between are filled linearly.
  EXPECT_NEAR(r.grid.at(0, 1), 0.002 + (0.004 - 0.002) / 3, 1e-7);
  EXPECT_EQ(r.state[1], pave::CellState::Interpolated);
  EXPECT_EQ(r.pointCell[3], 3);
  EXPECT_EQ(r.measuredCells, 2u);
  EXPECT_EQ(r.interpolatedCells, 2u);
}

TEST(Raster, InterpolatesPlaneExactlyAndRemovesSpikes) {
  // Points on a plane, 1.3 mm jittered spacing (sparser than the 1 mm cells), with spikes.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> j(-0.0004, 0.0004);
  pave::PointCloud c;
  std::vector<std::size_t> spikes;
  for (int a = 0; a < 150; ++a)
    for (int b = 0; b < 150; ++b) {
      const double x = a * 0.0013 + j(rng), y = b * 0.0013 + j(rng);
      double z = 0.01 * x - 0.02 * y;
      if ((a * 150 + b) % 997 == 0) {
        z += 0.03;
        spikes.push_back(c.size());
      }
      c.push_back(x, y, z);
    }
  const pave::Raster r = pave::rasterize(c);
  for (std::size_t s : spikes) EXPECT_EQ(r.pointCell[s], -1) << s;
  EXPECT_EQ(r.spikeCells, spikes.size());
  // Every filled cell lies on the plane to within the in-cell spread (slope · half a cell).
  double worst = 0;
  for (int row = 2; row < r.grid.rows - 2; ++row)
    for (int col = 2; col < r.grid.cols - 2; ++col) {
      ASSERT_TRUE(r.grid.filled(row, col));
      const Eigen::Vector2d xy = r.grid.cellCentre(row, col);
      worst = std::max(worst, std::abs(r.grid.at(row, col) - (0.01 * xy.x() - 0.02 * xy.y())));
    }
  EXPECT_LT(worst, 0.00003);
}

TEST(Raster, EmptyCloudIsAnError) { EXPECT_THROW(pave::rasterize(pave::PointCloud{}), pave::Error); }

} // namespace
