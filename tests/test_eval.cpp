#include "pave/eval.hpp"

#include "cli_run.hpp"
#include "motion.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <fstream>
#include <numeric>
#include <random>
#include <sys/wait.h>

namespace {

using pave::test::CliRun;
using pave::test::motion;
using pave::test::pavecloud;

// A flat, jittered 2 mm lattice of a × b metres at height z, in its own (frame) coordinates.
pave::PointCloud flatFrame(double a, double b, double z, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.0005, 0.0005);
  pave::PointCloud c;
  for (double x = 0; x < a; x += 0.002)
    for (double y = 0; y < b; y += 0.002) c.push_back(x + jitter(rng), y + jitter(rng), z);
  return c;
}

// Three frames 0.1 m apart along x, each 0.2 m wide (50 % overlap), placed in the "lane" by `truth`.
struct Sweep {
  std::vector<pave::PointCloud> frames;
  std::vector<pave::RigidTransform> truth;
};
Sweep flatSweep() {
  Sweep s;
  for (int i = 0; i < 3; ++i) {
    s.frames.push_back(flatFrame(0.2, 0.1, 0.0, 10 + i));
    // Each frame in its own raw coordinates: turned and shifted, as a camera would see it.
    const pave::RigidTransform raw = motion(0.1 * i, 0.02, -0.01 * i, {0.01 * i, -0.02, 0.6});
    s.frames.back() = pave::transformed(s.frames.back(), raw);
    s.truth.push_back(pave::RigidTransform(Eigen::Translation3d(0.1 * i, 0, 0)) * raw.inverse());
  }
  return s;
}

TEST(Eval, IdenticalPosesScoreZero) {
  const Sweep s = flatSweep();
  // Estimated poses may live in any frame of their own (the gauge): here the lane turned and moved.
  const pave::RigidTransform gauge = motion(0.7, 0.1, -0.2, {3, -4, 5});
  pave::EstimatedPoses e;
  for (const auto& g : s.truth) e.poses.push_back(gauge * g);
  const pave::RegistrationErrors r = pave::registrationErrors(s.frames, e, s.truth);
  ASSERT_EQ(r.pairs.size(), 2u);
  for (const pave::PairError& p : r.pairs) {
    EXPECT_TRUE(p.registered);
    EXPECT_TRUE(p.success);
    EXPECT_NEAR(p.overlap, 0.5, 0.03);
    EXPECT_LT(p.pointToPoint, 1e-12);
    EXPECT_LT(p.pointToPointMax, 1e-12);
    EXPECT_LT(p.pointToPlane, 1e-9);
    EXPECT_LT(p.rotationError, 1e-7);
  }
  EXPECT_EQ(r.summary.succeeded, 2u);
  EXPECT_DOUBLE_EQ(r.summary.successFraction, 1.0);
  ASSERT_EQ(r.sections.size(), 1u);
  EXPECT_LT(r.sections[0].mean, 1e-9);
  EXPECT_LT(r.summary.sectionMean, 1e-9);
}

TEST(Eval, OneMillimetreShiftOfAFrameGivesOneMillimetrePointToPoint) {
  const Sweep s = flatSweep();
  pave::EstimatedPoses e{s.truth, {}};
  // Frame 2 shifted by 1 mm in the section, in a direction with a component along the surface normal.
  const Eigen::Vector3d shift = Eigen::Vector3d(0.3, -0.4, 0.5).normalized() * 0.001;
  e.poses[2] = Eigen::Translation3d(shift) * e.poses[2];
  const pave::RegistrationErrors r = pave::registrationErrors(s.frames, e, s.truth);
  EXPECT_LT(r.pairs[0].pointToPoint, 1e-12);
  EXPECT_NEAR(r.pairs[1].pointToPoint, 0.001, 1e-12);
  EXPECT_NEAR(r.pairs[1].pointToPointMax, 0.001, 1e-12);
  // The frames' plane is z = 0 in the lane, so the registered points sit the shift's z above it.
  EXPECT_NEAR(r.pairs[1].pointToPlane, std::abs(shift.z()), 1e-9);
  EXPECT_EQ(r.summary.worstPair, 2);
  EXPECT_NEAR(r.summary.worstPointToPoint, 0.001, 1e-12);
  EXPECT_TRUE(r.pairs[1].success); // 1 mm is within the default 2 mm
}

TEST(Eval, PlaneShiftedAlongItsNormalByDGivesPointToPlaneD) {
  const Sweep s = flatSweep();
  for (double d : {0.0002, 0.001, 0.005}) {
    pave::EstimatedPoses e{s.truth, {}};
    // Frames 1 and 2 lifted off the lane's plane z = 0 together: frame 2 rides on frame 1.
    for (int i : {1, 2})
      e.poses[static_cast<std::size_t>(i)] =
          Eigen::Translation3d(0, 0, d) * e.poses[static_cast<std::size_t>(i)];
    const pave::RegistrationErrors r = pave::registrationErrors(s.frames, e, s.truth);
    EXPECT_NEAR(r.pairs[0].pointToPlane, d, 1e-9) << d;
    EXPECT_NEAR(r.pairs[0].pointToPlaneMedian, d, 1e-9) << d;
    EXPECT_NEAR(r.pairs[0].pointToPoint, d, 1e-12) << d;
    EXPECT_LT(r.pairs[1].pointToPoint, 1e-12);
    EXPECT_LT(r.pairs[1].pointToPlane, 1e-9);
    // Aligned as a whole, the section keeps part of the step between frame 0 and the others.
    EXPECT_GT(r.summary.sectionMean, 0.05 * d);
    EXPECT_LT(r.summary.sectionMean, 0.5 * d);
  }
}

TEST(Eval, LocalPlaneDistanceMatchesBruteForce) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.02, 0.02);
  std::normal_distribution<double> noise(0, 0.0003);
  pave::PointCloud ref;
  ref.origin = {700000, 4500000, 400}; // the kernel must work on world coordinates far from zero
  for (int i = 0; i < 400; ++i) {
    const double x = u(rng), y = u(rng);
    ref.x.push_back(x);
    ref.y.push_back(y);
    ref.z.push_back(0.1 * x - 0.05 * y + 20 * x * y + noise(rng)); // a curved, noisy surface
  }
  std::vector<Eigen::Vector3d> queries;
  for (int i = 0; i < 50; ++i) queries.push_back(ref.origin + Eigen::Vector3d(u(rng), u(rng), u(rng) * 0.1));
  const int k = 9;
  const std::vector<double> fast = pave::localPlaneDistances(ref, queries, k);
  ASSERT_EQ(fast.size(), queries.size());
  for (std::size_t q = 0; q < queries.size(); ++q) {
    std::vector<std::size_t> order(ref.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return (ref.world(a) - queries[q]).squaredNorm() < (ref.world(b) - queries[q]).squaredNorm();
    });
    Eigen::MatrixXd m(k, 3);
    for (int j = 0; j < k; ++j) m.row(j) = ref.world(order[static_cast<std::size_t>(j)]).transpose();
    const Eigen::RowVector3d centroid = m.colwise().mean();
    m.rowwise() -= centroid;
    // The plane normal by SVD of the centred neighbours (a different route from the eigen-solver).
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(m, Eigen::ComputeFullV);
    const Eigen::Vector3d n = svd.matrixV().col(2);
    const double brute = std::abs(n.dot(queries[q] - centroid.transpose()));
    EXPECT_NEAR(fast[q], brute, 1e-9) << q;
  }
  EXPECT_TRUE(std::isnan(pave::localPlaneDistances(pave::PointCloud{}, queries, k)[0]));
}

TEST(Eval, PairsInDifferentSectionsAreNotRegistered) {
  const Sweep s = flatSweep();
  pave::EstimatedPoses e{s.truth, {0, 0, 1}};
  e.poses[2] = pave::RigidTransform::Identity(); // a section of its own: any gauge
  const pave::RegistrationErrors r = pave::registrationErrors(s.frames, e, s.truth);
  EXPECT_TRUE(r.pairs[0].registered);
  EXPECT_FALSE(r.pairs[1].registered);
  EXPECT_FALSE(r.pairs[1].success);
  EXPECT_TRUE(std::isnan(r.pairs[1].pointToPoint));
  EXPECT_LT(r.pairs[1].pointToPlaneTruth, 1e-9); // the floor does not need the estimate
  EXPECT_EQ(r.summary.registered, 1u);
  EXPECT_DOUBLE_EQ(r.summary.registeredFraction, 0.5);
  ASSERT_EQ(r.sections.size(), 2u);
  EXPECT_EQ(r.sections[1].frames, std::vector<int>{2});
  EXPECT_EQ(r.sections[1].mean, 0.0);
}

TEST(Eval, MismatchedCountsAreErrors) {
  const Sweep s = flatSweep();
  EXPECT_THROW(pave::registrationErrors(s.frames, {{s.truth[0]}, {}}, s.truth), pave::Error);
  EXPECT_THROW(pave::registrationErrors(s.frames, {s.truth, {0, 0}}, s.truth), pave::Error);
  EXPECT_THROW(pave::registrationErrors(s.frames, {s.truth, {}}, {s.truth[0]}), pave::Error);
  std::vector<pave::PointCloud> empty = s.frames;
  empty[1] = {};
  EXPECT_THROW(pave::registrationErrors(empty, {s.truth, {}}, s.truth), pave::Error);
}

// ---------------------------------------------------------------------------------------------
// pavecloud eval registration, as users script it

TEST(EvalCli, SynthTruthScoresZeroAndAShiftedFrameItsShift) {
  pave::test::Scratch dir;
  const std::string sweep = (dir / "sweep").string();
  ASSERT_EQ(
      pavecloud("synth frames -q -o " + sweep + " --frames 3 --columns 160 --rows 128 --seed 2", dir).status,
      0);
  // The truth against itself; the frames named by POSES.json's "file"s, relative to its folder.
  CliRun r = pavecloud("eval registration -q --json --poses " + sweep + "/poses.json --truth " + sweep, dir);
  ASSERT_EQ(r.status, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["summary"]["pairs"], 2);
  EXPECT_EQ(j["summary"]["succeeded"], 2);
  EXPECT_EQ(j["summary"]["p_p_mean_m"].get<double>(), 0.0);
  EXPECT_GT(j["pairs"][0]["overlap"].get<double>(), 0.25);

  // Frame 2 moved 1 mm along the lane in the "section": pair 1 → 2 is off by exactly that.
  std::ifstream in(sweep + "/poses.json");
  nlohmann::json poses = nlohmann::json::parse(in);
  poses["frames"][2]["transform"][1][3] = poses["frames"][2]["transform"][1][3].get<double>() + 0.001;
  poses["frames"][2]["section"] = 0;
  poses["frames"][0]["section"] = 0;
  poses["frames"][1]["section"] = 0;
  std::ofstream(dir / "shifted.json") << poses.dump();
  std::string frames;
  for (int i = 0; i < 3; ++i) frames += " " + sweep + "/frame_00" + std::to_string(i) + ".ply";
  r = pavecloud("eval registration -q --json --poses " + (dir / "shifted.json").string() + " --truth " +
                    sweep + "/poses.json" + frames,
                dir);
  ASSERT_EQ(r.status, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["pairs"][0]["p_p_mean_m"].get<double>(), 0.0);
  EXPECT_NEAR(j["pairs"][1]["p_p_mean_m"].get<double>(), 0.001, 1e-9);
  EXPECT_EQ(j["summary"]["worst_pair"], 2);

  // A split sweep: frame 2 in a section of its own is not registered.
  poses["frames"][2]["section"] = 1;
  std::ofstream(dir / "split.json") << poses.dump();
  r = pavecloud(
      "eval registration -q --poses " + (dir / "split.json").string() + " --truth " + sweep + frames, dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("1 of 2 pairs registered"), std::string::npos) << r.out;

  // Bad input: a truth with another frame count gives a one-line reason and a non-zero exit.
  poses["frames"].erase(2);
  std::ofstream(dir / "two.json") << poses.dump();
  r = pavecloud("eval registration --poses " + sweep + "/poses.json --truth " + (dir / "two.json").string(),
                dir);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("2 true poses for 3 frames"), std::string::npos) << r.err;
}

} // namespace
