#include "pave/level.hpp"

#include "pave/geometry.hpp"

#include <gtest/gtest.h>

#include <algorithm>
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

// The rejection band's σ is the median of a regular subsample of the residuals (a full frame holds
// 300 000 points): the plane it leaves is the plane of every residual's median, to a few µrad and a
// µm, and it keeps as many points: a subsample taken from one end of the frame would not.
TEST(Level, TheRejectionBandFromASubsampleOfResidualsLeavesThePlaneOfThemAll) {
  const Eigen::Matrix3d tilt =
      (Eigen::AngleAxisd(0.04, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitY()))
          .toRotationMatrix();
  // Rows of a camera frame in scan order, rougher (1 mm against 0.3 mm) and rutted in the later
  // rows only: a σ from the first rows would reject a fifth of the frame.
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0, 1.0);
  pave::PointCloud frame;
  for (int r = 0; r < 500; ++r)
    for (int c = 0; c < 600; ++c) {
      const double x = -0.3 + c * 0.001, y = -0.25 + r * 0.001;
      const double rut = r > 300 && std::abs(x - 0.1) < 0.1 ? 0.02 : 0.0;
      const double roughness = r > 250 ? 0.001 : 0.0003; // m, σ
      const Eigen::Vector3d p =
          tilt * Eigen::Vector3d(x, y, rut + roughness * noise(rng)) + Eigen::Vector3d(0, 0, 0.6);
      frame.push_back(p.x(), p.y(), p.z());
    }
  pave::LevelParams all;
  all.scaleSamples = frame.size();
  const pave::Levelling whole = pave::levelPlane(frame, all), sampled = pave::levelPlane(frame);
  EXPECT_LT(std::acos(std::min(1.0, whole.normal.dot(sampled.normal))), 5e-6);
  EXPECT_NEAR(whole.coefficients[0], sampled.coefficients[0], 1e-6);
  EXPECT_NEAR(whole.inlierFraction, sampled.inlierFraction, 0.002);
  const Eigen::Vector3d trueNormal = tilt * Eigen::Vector3d(0, 0, -1);
  EXPECT_LT(std::acos(std::min(1.0, sampled.normal.dot(trueNormal))), 1e-4);
}

TEST(Level, RejectsDegenerateInput) {
  pave::PointCloud line;
  for (int i = 0; i < 10; ++i) line.push_back(i, 0, 1);
  EXPECT_THROW(pave::levelPlane(line), pave::Error);
  EXPECT_THROW(pave::levelPlane(pave::PointCloud{}), pave::Error);
}

// The RANSAC plane (pave::ransacPlane, geometry): points exactly on a known plane among outliers
// kept off it by more than the threshold. The best triple is three inliers, so its plane is the true
// one to rounding, and it counts the plane's points and nothing else.
TEST(RansacPlane, FindsTheTruePlaneAmongFortyPercentOutliers) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1), off(0.02, 0.2);
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.8, 0.5).normalized(), p0(0.2, 0.1, -0.3);
  const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 3000; ++i) {
    const double s = u(rng), t = u(rng);
    const Eigen::Vector3d q = p0 + s * e1 + t * e2;
    const double side = u(rng) < 0 ? -1.0 : 1.0, away = off(rng);
    pts.push_back(i % 5 < 3 ? q : q + side * away * n);
  }
  const pave::RansacPlane r = pave::ransacPlane(pts, {.iterations = 200, .threshold = 0.005, .seed = 3});
  EXPECT_EQ(r.inliers, 1800u);
  EXPECT_NEAR(std::abs(r.normal.dot(n)), 1.0, 1e-9);
  EXPECT_NEAR(n.dot(r.point - p0), 0.0, 1e-12);
  std::size_t within = 0;
  for (const auto& q : pts) within += r.distanceTo(q) <= 0.005;
  EXPECT_EQ(within, 1800u);
  // Its coefficients are the plane's as a height function (eq. (1)): slopes −n_x / n_z, −n_y / n_z.
  EXPECT_NEAR(r.coefficients[1], -n.x() / n.z(), 1e-9);
  EXPECT_NEAR(r.coefficients[2], -n.y() / n.z(), 1e-9);
}

// A wall with more points than the road: in any orientation RANSAC takes the wall; with vertical
// distances and planes within 60° of level (the levelling's start) it takes the road, whose
// coefficients it recovers.
TEST(RansacPlane, VerticalDistanceWithinSixtyDegreesFindsTheRoadBesideALargerWall) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1), up(0.2, 2.0), off(0.02, 0.2);
  const auto road = [](double x, double y) { return 0.05 + 0.02 * x - 0.01 * y; };
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 1500; ++i) {
    const double x = -0.3 + 0.7 * u(rng), y = u(rng); // x in [−1, 0.4], beside the wall
    pts.emplace_back(x, y, road(x, y));
  }
  for (int i = 0; i < 2500; ++i) {
    const double y = u(rng), z = up(rng);
    pts.emplace_back(0.5, y, z); // the wall x = 0.5, above the road
  }
  for (int i = 0; i < 500; ++i) {
    const double x = -0.3 + 0.7 * u(rng), y = u(rng), dz = off(rng);
    pts.emplace_back(x, y, road(x, y) + dz);
  }
  const pave::RansacPlane wall = pave::ransacPlane(pts, {.iterations = 500, .threshold = 0.003, .seed = 5});
  EXPECT_EQ(wall.inliers, 2500u);
  EXPECT_NEAR(std::abs(wall.normal.x()), 1.0, 1e-9);
  const pave::RansacPlane r = pave::ransacPlane(pts, {.iterations = 500,
                                                      .threshold = 0.003,
                                                      .distance = pave::PlaneDistance::Vertical,
                                                      .minNormalZ = 0.5,
                                                      .seed = 5});
  EXPECT_EQ(r.inliers, 1500u);
  EXPECT_NEAR(r.coefficients[0], 0.05, 1e-9);
  EXPECT_NEAR(r.coefficients[1], 0.02, 1e-9);
  EXPECT_NEAR(r.coefficients[2], -0.01, 1e-9);
  EXPECT_NEAR(std::abs(r.normal.dot(Eigen::Vector3d(-0.02, 0.01, 1.0).normalized())), 1.0, 1e-9);
  EXPECT_NEAR(r.distanceTo({0.0, 0.0, 0.06}), 0.01, 1e-12);
}

TEST(RansacPlane, NoPlaneFromTooFewPointsOrNoIterations) {
  const std::vector<Eigen::Vector3d> two{{0, 0, 0}, {1, 0, 0}};
  EXPECT_EQ(pave::ransacPlane(two).inliers, 0u);
  const std::vector<Eigen::Vector3d> three{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  EXPECT_EQ(pave::ransacPlane(three, {.iterations = 0}).inliers, 0u);
}

// The fit–reject–refit band: max(rejectSigma · 1.4826 · median |r|, the floor).
TEST(RansacPlane, RejectionBandIsTheScaledMedianAboveItsFloor) {
  std::vector<double> r{0.009, 0.001, 0.005, 0.003, 0.007, 0.002, 0.008, 0.004, 0.006};
  EXPECT_DOUBLE_EQ(pave::rejectionBand(r, 2.0, 0.001), 2.0 * 1.4826 * 0.005);
  EXPECT_DOUBLE_EQ(pave::rejectionBand(r, 2.0, 0.02), 0.02);
}

} // namespace

// The levelling rotation against its definition: it takes the direction onto +z, is a proper
// rotation, and is the least one (it turns about up × z, by the angle between them).
TEST(RotationToZ, TakesTheDirectionOntoZAboutTheirCommonPerpendicular) {
  std::mt19937 rng(11);
  std::normal_distribution<double> g;
  for (int k = 0; k < 200; ++k) {
    Eigen::Vector3d up(g(rng), g(rng), g(rng));
    if (k % 4 == 0) up = Eigen::Vector3d(1e-3 * g(rng), 1e-3 * g(rng), 1.0); // near level
    if (k == 1) up = -Eigen::Vector3d::UnitZ();                              // upside down
    const Eigen::Vector3d u = up.normalized();
    const Eigen::Matrix3d R = pave::rotationToZ(up);
    EXPECT_NEAR((R * u - Eigen::Vector3d::UnitZ()).norm(), 0, 1e-12) << k;
    EXPECT_NEAR((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12) << k;
    EXPECT_NEAR(R.determinant(), 1, 1e-12) << k;
    const Eigen::Vector3d axis = u.cross(Eigen::Vector3d::UnitZ());
    if (axis.norm() > 1e-6) {
      EXPECT_NEAR((R * axis - axis).norm(), 0, 1e-12) << k;
      const double angle = std::acos(std::clamp(R.trace() * 0.5 - 0.5, -1.0, 1.0));
      EXPECT_NEAR(angle, std::acos(std::clamp(u.z(), -1.0, 1.0)), 1e-7) << k;
    }
  }
}
