#include "pave/registration.hpp"

#include "motion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <random>

namespace {

using pave::test::motion;

double maxPointError(const pave::RigidTransform& a, const pave::RigidTransform& b, double radius) {
  double worst = 0;
  for (double x : {-radius, radius})
    for (double y : {-radius, radius})
      worst = std::max(worst, (a * Eigen::Vector3d(x, y, 0) - b * Eigen::Vector3d(x, y, 0)).norm());
  return worst;
}

TEST(Registration, KabschRecoversExactMotion) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  const pave::RigidTransform T = motion(0.2, 0.02, -0.03, {0.4, -0.1, 0.005});
  std::vector<Eigen::Vector3d> s, t;
  for (int i = 0; i < 30; ++i) {
    s.emplace_back(u(rng), u(rng), 0.01 * u(rng));
    t.push_back(T * s.back());
  }
  EXPECT_LT(maxPointError(pave::kabsch(s, t), T, 0.3), 1e-12);
  EXPECT_NEAR(pave::kabsch(s, t).linear().determinant(), 1.0, 1e-12);
  EXPECT_THROW(pave::kabsch(std::span(s).first(2), std::span(t).first(2)), pave::Error);
}

// Keypoints are where the levels the descriptor reads are strongest: a cell whose energy lies in a
// coarser level alone (the 32–64 mm level of a 1 mm grid: a cover's edge, a marking's) has nothing
// the descriptor sees, and is no keypoint, however strong; and every keypoint's descriptor is the
// block sums of its patch, cell by cell.
TEST(Registration, KeypointsAreWhereTheDescribedLevelsAreStrongest) {
  pave::TextureFeatures f;
  f.rows = 120, f.cols = 140, f.levels = 6;
  f.values.assign(static_cast<std::size_t>(f.features()) * f.rows * f.cols, 0.0f);
  const auto set = [&](int r, int c, int k, float v) {
    f.values[(static_cast<std::size_t>(k) * f.rows + r) * f.cols + c] = v;
  };
  std::mt19937_64 rng(5);
  std::normal_distribution<float> texture(0.0f, 1e-5f);
  for (int k = 0; k < 5; ++k)
    for (int r = 0; r < f.rows; ++r)
      for (int c = 0; c < f.cols; ++c) set(r, c, k, texture(rng));
  set(40, 50, 1, 4e-4f); // described: level 2
  set(80, 90, 5, 4e-3f); // level 6 alone, ten times stronger
  pave::HeightGrid grid(0, 0, 0.001, f.rows, f.cols);
  std::fill(grid.z.begin(), grid.z.end(), 0.0f);
  pave::MatchParams p;
  p.keypoints = 20;
  ASSERT_EQ(p.detailLevels, 5);
  const pave::FrameFeatures kp = pave::describeFrame(grid, f, p);
  ASSERT_GT(kp.size(), 0u);
  EXPECT_LE(std::hypot(kp.row[0] - 40, kp.col[0] - 50), std::hypot(p.energyWindow, p.energyWindow))
      << kp.row[0] << ", " << kp.col[0]; // the strongest: its window holds the level-2 cell
  for (std::size_t i = 0; i < kp.size(); ++i)
    EXPECT_GT(std::hypot(kp.row[i] - 80, kp.col[i] - 90), p.energyWindow) << i;
  // The descriptor of a keypoint: each level's sum over each block of the patch.
  const int size = 2 * p.patchRadius + 1, b = p.patchBlocks, L = 5;
  ASSERT_EQ(kp.dims, b * b * L);
  for (std::size_t i = 0; i < std::min<std::size_t>(kp.size(), 5); ++i)
    for (int br = 0; br < b; ++br)
      for (int bc = 0; bc < b; ++bc)
        for (int k = 0; k < L; ++k) {
          double sum = 0;
          for (int dr = 0; dr < size; ++dr)
            for (int dc = 0; dc < size; ++dc)
              if (dr * b / size == br && dc * b / size == bc)
                sum += f.at(kp.row[i] - p.patchRadius + dr, kp.col[i] - p.patchRadius + dc, k);
          EXPECT_NEAR(kp.at(i)[static_cast<std::size_t>((br * b + bc) * L + k)], sum, 1e-9)
              << i << " block " << br << "," << bc << " level " << k + 1;
        }
}

TEST(Registration, RansacFindsMotionAmongSixtyPercentOutliers) {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  std::normal_distribution<double> noise(0, 0.0003);
  const pave::RigidTransform T = motion(-0.05, 0.01, 0.0, {0.45, 0.02, -0.002});
  std::vector<Eigen::Vector3d> s, t;
  for (int i = 0; i < 200; ++i) {
    s.emplace_back(u(rng), u(rng), 0.005 * u(rng));
    t.push_back(i % 5 < 2
                    ? Eigen::Vector3d(T * s.back() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)))
                    : Eigen::Vector3d(u(rng), u(rng), 0.005 * u(rng)));
  }
  const pave::RigidEstimate e = pave::ransacRigid(s, t);
  ASSERT_TRUE(e.found);
  EXPECT_GE(e.inliers.size(), 78u);
  EXPECT_LT(maxPointError(e.transform, T, 0.3), 0.0005);
  // Pure noise pairs: nothing consistent.
  std::vector<Eigen::Vector3d> r;
  for (int i = 0; i < 200; ++i) r.emplace_back(u(rng), u(rng), 0.005 * u(rng));
  EXPECT_FALSE(pave::ransacRigid(s, r).found);
}

// A textured surface: random-direction waves of 4–40 mm, 0.2 mm each, on a gentle slope.
struct Texture {
  std::vector<Eigen::Vector4d> waves;                             // kx, ky, phase, amplitude
  explicit Texture(std::uint64_t seed, double shortest = 0.004) { // m, the shortest wavelength
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> dir(0, 2 * std::numbers::pi), len(shortest, 0.040);
    for (int i = 0; i < 40; ++i) {
      const double a = dir(rng), k = 2 * std::numbers::pi / len(rng);
      waves.emplace_back(k * std::cos(a), k * std::sin(a), dir(rng), 0.0002);
    }
  }
  double operator()(double x, double y) const {
    double z = 0.002 * x;
    for (const auto& w : waves) z += w[3] * std::sin(w[0] * x + w[1] * y + w[2]);
    return z;
  }
};

// The grid a sensor at pose M (frame → world) measures of the surface, in its own frame.
pave::HeightGrid observe(const Texture& surface, const pave::RigidTransform& M, double x0, double size) {
  pave::HeightGrid g(x0, x0, 0.001, static_cast<int>(size / 0.001), static_cast<int>(size / 0.001));
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c) {
      const Eigen::Vector2d xy = g.cellCentre(r, c);
      double h = 0;
      for (int k = 0; k < 6; ++k) { // the frame height whose world point lies on the surface
        const Eigen::Vector3d w = M * Eigen::Vector3d(xy.x(), xy.y(), h);
        h += (surface(w.x(), w.y()) - w.z()) / M.linear()(2, 2);
      }
      g.at(r, c) = static_cast<float>(h);
    }
  return g;
}

TEST(Registration, GridIcpConvergesFromMillimetresToMicrometres) {
  const Texture surface(3);
  const pave::HeightGrid target = observe(surface, pave::RigidTransform::Identity(), 0.0, 0.2);
  const pave::RigidTransform truth = motion(0.03, 0.01, -0.008, {0.08, 0.01, 0.001}); // source → target
  const pave::HeightGrid source = observe(surface, truth, 0.0, 0.2);
  const pave::RigidTransform start = motion(0.0, 0.0, 0.0, {0.004, -0.003, 0.0}) * truth;
  EXPECT_GT(maxPointError(start, truth, 0.1), 0.003);
  const pave::IcpResult r = pave::icpPointToPlane(source, target, start);
  EXPECT_LT(maxPointError(r.transform, truth, 0.1), 5e-5);
  EXPECT_LT(r.rms, 1e-4); // bilinear interpolation of 4 mm waves on 1 mm cells
  EXPECT_NEAR(r.overlap, 0.52, 0.1);
}

// ICP stops when an update moves no sample by more than its convergence. Stopping at a tenth of the
// noise (0.01 mm over 0.1 mm; a stitch stops at half that, StitchParams::icpConvergence) ends
// within twice that of the fit that goes on to 1 µm, and in fewer iterations; a stop that ignored
// the turn's arc across the grid (2.7 times it), or one after a step, fails it.
TEST(Registration, GridIcpStoppedAtATenthOfTheNoiseEndsWhereTheMicrometreFitDoes) {
  const Texture surface(7);
  const pave::RigidTransform truth = motion(0.02, -0.01, 0.012, {0.12, 0.02, 0.001});
  pave::HeightGrid target = observe(surface, pave::RigidTransform::Identity(), 0.0, 0.3);
  pave::HeightGrid source = observe(surface, truth, 0.0, 0.3);
  std::mt19937_64 rng(11);
  std::normal_distribution<float> noise(0.0f, 1e-4f);
  for (float& z : target.z) z += noise(rng);
  for (float& z : source.z) z += noise(rng);
  const pave::RigidTransform start = motion(0.0, 0.0, 0.003, {0.003, -0.002, 0.0005}) * truth;
  pave::IcpParams tight, loose;
  tight.convergence = 1e-6;
  loose.convergence = 1e-5;
  const pave::IcpResult a = pave::icpPointToPlane(source, target, start, tight);
  const pave::IcpResult b = pave::icpPointToPlane(source, target, start, loose);
  EXPECT_LT(maxPointError(a.transform, truth, 0.15), 1e-4);
  EXPECT_LT(maxPointError(b.transform, a.transform, 0.15), 2 * loose.convergence);
  EXPECT_LT(b.iterations, a.iterations);
  EXPECT_GT(b.iterations, 3); // three pyramid levels, each a step at least
}

// The points a sensor at pose M (frame → world) measures of the surface, in its own frame, at random
// places (a camera's pixels do not fall on cell centres), about 1.25 mm apart as a frame's are.
pave::PointCloud scatter(const Texture& surface, const pave::RigidTransform& M, double size,
                         std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, size);
  pave::PointCloud cloud;
  const int n = static_cast<int>(size * size / (0.00125 * 0.00125));
  for (int i = 0; i < n; ++i) {
    const double x = u(rng), y = u(rng);
    double h = 0;
    for (int k = 0; k < 6; ++k) {
      const Eigen::Vector3d w = M * Eigen::Vector3d(x, y, h);
      h += (surface(w.x(), w.y()) - w.z()) / M.linear()(2, 2);
    }
    cloud.push_back(x, y, h);
  }
  return cloud;
}

// The plane of a cell's points is theirs: on a plane, its height and gradient to rounding; across a
// 3 mm step none, where the points must lie within 0.3 mm of it; along a line none.
TEST(Registration, TheLocalPlaneOfAFramesPointsIsTheirPlaneAndNoneAcrossAStep) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 0.05);
  pave::PointCloud plane, step, line;
  for (int i = 0; i < 2000; ++i) {
    const double x = u(rng), y = u(rng);
    plane.push_back(x, y, 0.01 + 0.2 * x - 0.1 * y);
    step.push_back(x, y, x < 0.025 ? 0.0 : 0.003);
    line.push_back(x, 0.02, 0.0);
  }
  const auto fit = [](const pave::PointCloud& c, double x, double y, const pave::LocalPlaneParams& p,
                      double& z, double& gx, double& gy) {
    return pave::CellPoints(c, pave::rasterize(c)).plane(x, y, p, z, gx, gy);
  };
  pave::LocalPlaneParams p;
  p.maxRoughness = 3e-4;
  double z, gx, gy;
  ASSERT_TRUE(fit(plane, 0.0123, 0.0311, p, z, gx, gy));
  EXPECT_NEAR(z, 0.01 + 0.2 * 0.0123 - 0.1 * 0.0311, 1e-7); // the points are floats
  EXPECT_NEAR(gx, 0.2, 1e-4);
  EXPECT_NEAR(gy, -0.1, 1e-4);
  EXPECT_TRUE(fit(step, 0.0125, 0.02, p, z, gx, gy)); // one side
  EXPECT_NEAR(z, 0.0, 1e-9);
  EXPECT_FALSE(fit(step, 0.0250, 0.02, p, z, gx, gy)); // astride
  p.maxRoughness = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(fit(step, 0.0250, 0.02, p, z, gx, gy));
  EXPECT_FALSE(fit(line, 0.0250, 0.02, p, z, gx, gy));
}

// ICP on points from a fit 0.5 mm and 3 mrad off ends on the true motion: noise-free points scattered
// as a camera's are, each partner plane fitted to the target's own points, over texture of 20–40 mm
// wavelengths. The planes' curvature over 3 × 3 mm leaves 13 µm (a tenth of a camera's noise); the
// fit of the same points' grids, each cell's height at its centre, ends 0.22 mm off.
TEST(Registration, IcpOnPointsRecoversTheMotionOfScatteredPointsWhereTheirGridsFitOff) {
  const Texture surface(4, 0.020);
  const pave::RigidTransform truth = motion(0.02, -0.01, 0.012, {0.06, 0.02, 0.001});
  const pave::PointCloud target = scatter(surface, pave::RigidTransform::Identity(), 0.15, 1);
  const pave::PointCloud source = scatter(surface, truth, 0.15, 2);
  const pave::Raster targetRaster = pave::rasterize(target), sourceRaster = pave::rasterize(source);
  const pave::CellPoints t(target, targetRaster), s(source, sourceRaster);
  const pave::RigidTransform start = motion(0.0, 0.0, 0.003, {0.0004, -0.0003, 0.0001}) * truth;
  ASSERT_GT(maxPointError(start, truth, 0.075), 4e-4);
  const pave::IcpResult points = pave::icpOnPoints(s, t, start);
  EXPECT_LT(maxPointError(points.transform, truth, 0.075), 2e-5);
  EXPECT_GT(points.samples, 1000u);
  EXPECT_LT(points.rms, 3e-5);
  const pave::IcpResult grids = pave::icpPointToPlane(sourceRaster.grid, targetRaster.grid, start);
  EXPECT_GT(maxPointError(grids.transform, truth, 0.075), 1e-4);
}

// A frame's pyramid is made once for its many ICP runs: the same fit as from the grids, and a run
// whose params name a level the pyramid lacks makes it (the screen's, the residual probe's).
TEST(Registration, GridIcpOnPyramidsIsTheIcpOnTheGrids) {
  const Texture surface(3);
  const pave::HeightGrid target = observe(surface, pave::RigidTransform::Identity(), 0.0, 0.2);
  const pave::RigidTransform truth = motion(0.03, 0.01, -0.008, {0.08, 0.01, 0.001});
  const pave::HeightGrid source = observe(surface, truth, 0.0, 0.2);
  const pave::RigidTransform start = motion(0.0, 0.0, 0.0, {0.004, -0.003, 0.0}) * truth;
  const pave::IcpParams p;
  const pave::GridPyramid s(source, p.pyramid), t(target, p.pyramid);
  ASSERT_NE(s.level(2), nullptr);
  EXPECT_EQ(s.level(2)->z, pave::coarsen(source, 2).z);
  EXPECT_EQ(s.level(8), nullptr);
  const pave::IcpResult fromGrids = pave::icpPointToPlane(source, target, start, p);
  const pave::IcpResult fromPyramids = pave::icpPointToPlane(s, t, start, p);
  EXPECT_LT(maxPointError(fromPyramids.transform, fromGrids.transform, 0.1), 1e-9);
  EXPECT_EQ(fromPyramids.samples, fromGrids.samples);
  pave::IcpParams deeper = p;
  deeper.pyramid = {8, 4, 2, 1};
  const pave::IcpResult made = pave::icpPointToPlane(s, t, start, deeper);
  EXPECT_LT(maxPointError(made.transform, truth, 0.1), 5e-5);
}

// Surfaces that overlap but agree nowhere within maxDistance at any pyramid level (the source 30 mm
// above the target; the coarsest level takes residuals up to 16 mm):
// no sample is used, so there is no RMS to speak of (∞, not 0) and no agreement.
TEST(Registration, GridIcpWithNoSampleAgreeingHasNoRmsAndNoAgreement) {
  const Texture surface(3);
  const pave::HeightGrid target = observe(surface, pave::RigidTransform::Identity(), 0.0, 0.2);
  const pave::HeightGrid source = target;
  pave::RigidTransform lifted = pave::RigidTransform::Identity();
  lifted.translation().z() = 0.03;
  const pave::IcpResult r = pave::icpPointToPlane(source, target, lifted);
  EXPECT_GT(r.overlap, 0.9);
  EXPECT_EQ(r.samples, 0u);
  EXPECT_TRUE(std::isinf(r.rms)) << r.rms;
  EXPECT_EQ(r.agreement, 0.0);
  // From the truth, every sample agrees.
  const pave::IcpResult right = pave::icpPointToPlane(source, target, pave::RigidTransform::Identity());
  EXPECT_GT(right.agreement, 0.999);
}

// Oracle: the motion the grids were observed under. Half the frame overlaps, turned by 4°.
TEST(Registration, BandCorrelationFindsTurnAndShiftOfHalfOverlappingFrames) {
  const Texture surface(5);
  const pave::HeightGrid target = observe(surface, pave::RigidTransform::Identity(), 0.0, 0.3);
  const pave::RigidTransform truth = motion(0.07, 0.01, -0.008, {0.15, 0.03, 0.001}); // source → target
  const pave::HeightGrid source = observe(surface, truth, 0.0, 0.3);
  const pave::TextureFeatures fs = pave::textureFeatures(source), ft = pave::textureFeatures(target);
  const std::vector<pave::CorrelationPeak> peaks = pave::correlateFrames(source, fs, target, ft);
  ASSERT_FALSE(peaks.empty());
  EXPECT_LT(maxPointError(peaks[0].transform, truth, 0.15), 0.004); // within the 4 mm correlation cell
  EXPECT_NEAR(peaks[0].yaw, 0.07, 0.0175);
  EXPECT_NEAR(peaks[0].overlap, 0.45, 0.1);
  EXPECT_GT(peaks[0].score, 0.6);
  // ICP from there reaches the truth.
  const pave::IcpResult r = pave::icpPointToPlane(source, target, peaks[0].transform);
  EXPECT_LT(maxPointError(r.transform, truth, 0.15), 1e-4);
}

// Oracle: extreme-value statistics. The best of N unrelated scores, each ~ N(0, 1) in significance,
// comes to about √(2 ln N): frames of two different white-noise surfaces peak near `chance`
// (neighbouring shifts are not independent, so a little below it), frames of one surface far above it.
TEST(Registration, BandCorrelationPeaksOfUnrelatedSurfacesStandAtChance) {
  const auto noise = [](std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> height(0.0, 2e-4);
    pave::HeightGrid g(0, 0, 0.001, 400, 400);
    for (float& z : g.z) z = static_cast<float>(height(rng));
    return g;
  };
  const auto crop = [](const pave::HeightGrid& g, int r0, int c0) { // 300 × 300 cells from (r0, c0)
    pave::HeightGrid out(g.x0 + c0 * g.cell, g.y0 + r0 * g.cell, g.cell, 300, 300);
    for (int r = 0; r < out.rows; ++r)
      for (int c = 0; c < out.cols; ++c) out.at(r, c) = g.at(r0 + r, c0 + c);
    return out;
  };
  const pave::HeightGrid one = noise(5), other = noise(6);
  const pave::HeightGrid target = crop(one, 0, 0);
  const auto best = [&](const pave::HeightGrid& source) {
    const std::vector<pave::CorrelationPeak> peaks =
        pave::correlateFrames(source, pave::textureFeatures(source), target, pave::textureFeatures(target));
    EXPECT_FALSE(peaks.empty());
    return peaks.empty() ? pave::CorrelationPeak{} : peaks[0];
  };
  const pave::CorrelationPeak unrelated = best(crop(other, 60, 40)), related = best(crop(one, 60, 40));
  EXPECT_GT(unrelated.chance, 4.0); // over 10⁴ shifts and turns at least
  EXPECT_NEAR(unrelated.significance, unrelated.chance, 1.0);
  EXPECT_LT(unrelated.significance, unrelated.chance + pave::CorrelationParams{}.minSignificance);
  EXPECT_GT(related.significance, 3 * related.chance);
}

// Oracle: the correlation's own score. At the peak's motion (its sub-cell shift, nearer the truth
// than the 4 mm cell and 1° turn the FFT scored) the band images correlate at least as well as the
// FFT scored them, and at a motion 40 mm away as unrelated texture.
TEST(Registration, BandCorrelationAtAPeakIsAtLeastThePeaksScore) {
  const Texture surface(5);
  const pave::HeightGrid target = observe(surface, pave::RigidTransform::Identity(), 0.0, 0.3);
  const pave::RigidTransform truth = motion(0.05, 0.0, 0.0, {0.15, 0.03, 0.0});
  const pave::HeightGrid source = observe(surface, truth, 0.0, 0.3);
  const pave::HeightGrid bs = pave::correlationBands(source, pave::textureFeatures(source)),
                         bt = pave::correlationBands(target, pave::textureFeatures(target));
  const std::vector<pave::CorrelationPeak> peaks = pave::correlateFrames(bs, bt);
  ASSERT_FALSE(peaks.empty());
  const double atPeak = pave::bandCorrelation(bs, bt, peaks[0].transform);
  EXPECT_GE(atPeak, peaks[0].score - 0.01);
  EXPECT_LE(atPeak, 1.0);
  const pave::RigidTransform off = motion(0.0, 0.0, 0.0, {0.04, 0.0, 0.0}) * peaks[0].transform;
  EXPECT_LT(std::abs(pave::bandCorrelation(bs, bt, off)), 0.15);
  EXPECT_TRUE(std::isnan(pave::bandCorrelation(bs, bt, motion(0.0, 0.0, 0.0, {5.0, 0.0, 0.0}))));
}

// Oracle: the noise drawn. White noise σ on a tilted plane gives √1.25 σ; ribs over a third of the
// grid (0.45 mm, 6 mm period: structure that ICP fits, not noise) leave the floor where it was, while
// they raise the RMS of the whole grid.
TEST(Registration, NoiseFloorIsTheNoiseOfThePlainestPartOfTheGrid) {
  constexpr double sigma = 1e-4;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, sigma);
  pave::HeightGrid plain(0, 0, 0.001, 300, 300);
  for (int r = 0; r < plain.rows; ++r)
    for (int c = 0; c < plain.cols; ++c) plain.at(r, c) = static_cast<float>(0.03 * c * 0.001 + noise(rng));
  pave::HeightGrid ribbed = plain;
  for (int r = 0; r < ribbed.rows; ++r)
    for (int c = 0; c < ribbed.cols / 3; ++c)
      ribbed.at(r, c) += static_cast<float>(0.00045 * std::sin(2 * std::numbers::pi * c / 6.0));
  const double expected = std::sqrt(1.25) * sigma;
  EXPECT_NEAR(pave::noiseFloor(plain, 0.5), expected, 0.05 * expected);
  EXPECT_NEAR(pave::noiseFloor(ribbed, 0.5), expected, 0.05 * expected);
  double ss = 0;
  int n = 0;
  for (int r = 1; r + 1 < ribbed.rows; ++r)
    for (int c = 1; c + 1 < ribbed.cols; ++c) {
      const double d = ribbed.at(r, c) - 0.25 * (ribbed.at(r - 1, c) + ribbed.at(r + 1, c) +
                                                 ribbed.at(r, c - 1) + ribbed.at(r, c + 1));
      ss += d * d;
      ++n;
    }
  EXPECT_GT(std::sqrt(ss / n), 1.05 * expected); // what a floor over the whole grid would be
  EXPECT_EQ(pave::noiseFloor(pave::HeightGrid(0, 0, 0.001, 10, 10), 0.5), 0.0); // nothing measured
}

// Oracle: the circle the gap was drawn on. A cover of radius 0.3 m with a rib lattice, seen over
// about 110° of its rim from a frame of textured asphalt, with two thirds of the gap's cells hidden.
TEST(Registration, CoverRimIsFoundFromAPartialArcOfItsGap) {
  const Texture surface(7);
  const Eigen::Vector2d centre(0.62, 0.21);
  const double R = 0.3, gap = 0.005;
  pave::HeightGrid g(0, 0, 0.001, 450, 500);
  std::mt19937_64 rng(3);
  std::bernoulli_distribution hidden(2.0 / 3);
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c) {
      const Eigen::Vector2d xy = g.cellCentre(r, c);
      const double d = (xy - centre).norm();
      const bool rib =
          std::fmod(xy.x() + xy.y() + 10, 0.04) < 0.008 || std::fmod(xy.x() - xy.y() + 10, 0.04) < 0.008;
      double z = d < R ? -0.004 + (rib ? 0.003 : 0.0) : surface(xy.x(), xy.y());
      if (d >= R && d < R + gap) z = hidden(rng) ? std::numeric_limits<double>::quiet_NaN() : -0.03;
      g.at(r, c) = static_cast<float>(z);
    }
  const std::optional<pave::CoverRim> rim = pave::findCoverRim(g);
  ASSERT_TRUE(rim);
  EXPECT_LT((rim->centre - centre).norm(), 0.001);
  EXPECT_NEAR(rim->radius, R + gap / 2, 0.001);
  EXPECT_GT(rim->arc, 1.6);
  EXPECT_LT(rim->arc, 2.4);

  // The same asphalt with a straight crack, 4 mm wide and 20 mm deep, and no cover: no rim.
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c) {
      const Eigen::Vector2d xy = g.cellCentre(r, c);
      g.at(r, c) = static_cast<float>(surface(xy.x(), xy.y()) -
                                      (std::abs(xy.y() - 0.3 - 0.2 * xy.x()) < 0.002 ? 0.02 : 0.0));
    }
  EXPECT_FALSE(pave::findCoverRim(g));
}

// Oracle: the circle the gap was drawn on. The gap of issue 16's cover, 12 mm wide and 8 mm deep
// (the trench test's cells 6 mm either side fell in the gap, so no rim was found), on a cover with a
// chequered pattern 4.7 mm high, lines 9 mm wide every 51 mm: a rim within 2 mm. The pattern alone,
// with no gap, gives none.
TEST(Registration, CoverRimOfAWideGapIsFoundAndAHighPatternIsNotAGap) {
  const Texture surface(7);
  const Eigen::Vector2d centre(0.62, 0.21);
  const double R = 0.3, gap = 0.012;
  const auto chequer = [](const Eigen::Vector2d& xy) {
    return std::fmod(xy.x() + 10, 0.051) < 0.009 || std::fmod(xy.y() + 10, 0.051) < 0.009;
  };
  pave::HeightGrid g(0, 0, 0.001, 450, 500), pattern = g;
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c) {
      const Eigen::Vector2d xy = g.cellCentre(r, c);
      const double d = (xy - centre).norm(), plate = -0.006 + (chequer(xy) ? 0.0047 : 0.0);
      double z = d < R ? plate : surface(xy.x(), xy.y());
      if (d >= R && d < R + gap) z = -0.008;
      g.at(r, c) = static_cast<float>(z);
      pattern.at(r, c) = static_cast<float>(plate);
    }
  const std::optional<pave::CoverRim> rim = pave::findCoverRim(g);
  ASSERT_TRUE(rim);
  EXPECT_LT((rim->centre - centre).norm(), 0.002);
  EXPECT_NEAR(rim->radius, R + gap / 2, 0.003);
  EXPECT_FALSE(pave::findCoverRim(pattern));
  pave::CoverRimParams old; // the trench test before: one reach of 6 mm, 6 mm deep
  old.trenchReaches = {0.006};
  old.trenchDepth = 0.006;
  EXPECT_FALSE(pave::findCoverRim(g, old));
}

TEST(Registration, CoarsenAveragesFullBlocks) {
  pave::HeightGrid g(0, 0, 0.001, 4, 4);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) g.at(r, c) = static_cast<float>(r * 4 + c);
  g.at(3, 3) = std::numeric_limits<float>::quiet_NaN();
  const pave::HeightGrid h = pave::coarsen(g, 2);
  EXPECT_EQ(h.rows, 2);
  EXPECT_FLOAT_EQ(h.at(0, 0), 2.5f);
  EXPECT_DOUBLE_EQ(h.cell, 0.002);
  EXPECT_FALSE(h.filled(1, 1)); // a block with a hole
}

} // namespace
