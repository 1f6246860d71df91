#include "pave/level.hpp"

#include <gtest/gtest.h>

#include <numbers>
#include <random>

namespace {

// A camera frame: a tilted plane about 0.6 m in front of the camera (z = range), with a rut
// (points 20 mm farther away) and a few outliers; the regression must ignore both.
pave::PointCloud cameraFrame(const Eigen::Matrix3d& tilt, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, 0.0001);
  std::uniform_real_distribution<double> u(-0.35, 0.35), outlier(-0.05, 0.05);
  pave::PointCloud c;
  for (int i = 0; i < 20000; ++i) {
    const double x = u(rng), y = u(rng) * 0.8;
    const double rut = std::abs(x - 0.1) < 0.1 ? 0.02 : 0.0; // deeper = farther from the camera
    Eigen::Vector3d p(x, y, 0.6 + rut + noise(rng));
    if (i % 500 == 0) p.z() += outlier(rng);
    p = tilt * (p - Eigen::Vector3d(0, 0, 0.6)) + Eigen::Vector3d(0, 0, 0.6);
    c.push_back(p.x(), p.y(), p.z());
  }
  return c;
}

TEST(Level, RecoversTiltOfCameraFrameIgnoringRutAndOutliers) {
  const Eigen::Matrix3d tilt =
      (Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(-0.03, Eigen::Vector3d::UnitY()))
          .toRotationMatrix();
  const pave::PointCloud frame = cameraFrame(tilt, 3);
  const pave::Levelling lv = pave::levelPlane(frame);
  const Eigen::Vector3d trueNormal = tilt * Eigen::Vector3d(0, 0, -1); // toward the camera
  EXPECT_LT(std::acos(std::min(1.0, lv.normal.dot(trueNormal))), 1e-3);
  EXPECT_NEAR(lv.residualRms, 0.0001, 0.00005);
  // The levelled frame: intact road at z = 0, the rut 20 mm below, the camera above.
  const pave::PointCloud flat = pave::levelled(frame, lv);
  int rutPoints = 0;
  for (std::size_t i = 0; i < flat.size(); ++i) {
    if (i % 500 == 0) continue;
    const Eigen::Vector3d raw = tilt.transpose() * (frame.local(i) - Eigen::Vector3d(0, 0, 0.6));
    const bool inRut = std::abs(raw.x() - 0.1) < 0.1;
    EXPECT_NEAR(flat.z[i], inRut ? -0.02 : 0.0, 0.0008) << i;
    rutPoints += inRut;
  }
  EXPECT_GT(rutPoints, 1000);
  EXPECT_GT((lv.transform * Eigen::Vector3d::Zero()).z(), 0.55);
  // Camera x stays x, camera y (down in the image) becomes −y: a proper rotation, no mirror.
  EXPECT_GT(lv.transform.linear()(0, 0), 0.99);
  EXPECT_LT(lv.transform.linear()(1, 1), -0.99);
  EXPECT_NEAR(lv.transform.linear().determinant(), 1.0, 1e-12);
}

TEST(Level, AxesAreStableAcrossSmallTilts) {
  // Near a straight-down view the levelling rotation must not jump between tilts of ±0.1 mrad.
  for (double a : {-1e-4, 0.0, 1e-4}) {
    const pave::Levelling lv =
        pave::levelPlane(cameraFrame(Eigen::Matrix3d(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY())), 5));
    EXPECT_GT(lv.transform.linear()(0, 0), 0.999) << a;
  }
}

TEST(Level, RejectsDegenerateInput) {
  pave::PointCloud line;
  for (int i = 0; i < 10; ++i) line.push_back(i, 0, 1);
  EXPECT_THROW(pave::levelPlane(line), pave::Error);
  EXPECT_THROW(pave::levelPlane(pave::PointCloud{}), pave::Error);
}

} // namespace
