// Stitching end to end (issue 4): a synthetic sweep registered and scored against its true poses by
// pave::registrationErrors, a frame from elsewhere refused and split off with its reason, and
// `pavecloud stitch` with each --method as users script it.
#include "pave/eval.hpp"
#include "pave/registration.hpp"
#include "pave/synth.hpp"

#include "cli_run.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

namespace {

using pave::test::pavecloud;

pave::synth::FrameSweep sweep(std::uint64_t seed, int frames) {
  pave::synth::FrameSweepParams p;
  p.seed = seed;
  p.sweep.frames = frames;
  return pave::synth::makeFrameSweep(p);
}

pave::synth::FrameSweep manholeSweep(std::uint64_t seed) {
  pave::synth::FrameSweepParams p;
  p.seed = seed;
  p.lane.scenario = pave::synth::Scenario::Manhole;
  return pave::synth::makeFrameSweep(p);
}

std::vector<pave::PointCloud> cloudsOf(const pave::synth::FrameSweep& s) {
  std::vector<pave::PointCloud> out;
  for (const auto& f : s.frames) out.push_back(f.cloud);
  return out;
}

std::vector<pave::RigidTransform> truthOf(const pave::synth::FrameSweep& s) {
  std::vector<pave::RigidTransform> out;
  for (const auto& f : s.frames) out.push_back(f.cameraToLane);
  return out;
}

TEST(Stitch, ThreeFrameSweepIsOneSectionWithinTheSensorsRepeatability) {
  const auto s = sweep(3, 3);
  const std::vector<pave::PointCloud> frames = cloudsOf(s);
  const pave::Stitched st = pave::stitchFrames(frames);
  ASSERT_EQ(st.sections.size(), 1u);
  for (std::size_t i = 1; i < frames.size(); ++i) EXPECT_TRUE(st.pairs[i].registered) << st.pairs[i].reason;
  const pave::RegistrationErrors e = pave::registrationErrors(frames, {st.poses, st.sectionOf}, truthOf(s));
  EXPECT_EQ(e.summary.succeeded, 2u);
  EXPECT_LT(e.summary.meanPointToPoint, 0.0003); // the limit: the sensor's 0.25 mm repeatability
  EXPECT_LT(e.summary.maxPointToPoint, 0.002);
  // Every point of the section comes from one frame, and knows which.
  const pave::Section& section = st.sections[0];
  ASSERT_EQ(section.frameOfPoint.values.size(), section.cloud.size());
  std::size_t total = 0;
  for (const auto& f : frames) total += f.size();
  EXPECT_LT(section.cloud.size(), total); // overlaps merged, not double-counted
  EXPECT_GT(section.cloud.size(), total / 2);
}

// The same frames give the same bits: the pairs run side by side, and ICP's sums are joined in one
// order whatever the threads do (they were not: its last bits depended on the scheduling). The
// dense correlation is made to run too, its turns side by side.
TEST(Stitch, TheSameFramesGiveTheSamePosesToTheLastBit) {
  const auto s = sweep(3, 3);
  const std::vector<pave::PointCloud> frames = cloudsOf(s);
  pave::StitchParams p;
  p.ransac.minInliers = 1000000;
  for (const pave::StitchParams& params : {pave::StitchParams{}, p}) {
    const pave::Stitched first = pave::stitchFrames(frames, params);
    for (int run = 0; run < 2; ++run) {
      const pave::Stitched again = pave::stitchFrames(frames, params);
      for (std::size_t i = 0; i < frames.size(); ++i)
        EXPECT_EQ(again.poses[i].matrix(), first.poses[i].matrix()) << "frame " << i << ", run " << run;
    }
  }
}

TEST(Stitch, DenseCorrelationAloneRegistersThePairsFromTheScreenedHypotheses) {
  // Feature matching made to fail: every pair falls back to the 24 correlation peaks, which are
  // screened by coarse ICP and the best refined.
  const auto s = sweep(3, 3);
  const std::vector<pave::PointCloud> frames = cloudsOf(s);
  pave::StitchParams p;
  p.ransac.minInliers = 1000000;
  const pave::Stitched st = pave::stitchFrames(frames, p);
  for (std::size_t i = 1; i < frames.size(); ++i) {
    EXPECT_TRUE(st.pairs[i].registered) << st.pairs[i].reason;
    EXPECT_EQ(st.pairs[i].coarse, pave::CoarseMethod::Correlation);
  }
  const pave::RegistrationErrors e = pave::registrationErrors(frames, {st.poses, st.sectionOf}, truthOf(s));
  EXPECT_EQ(e.summary.succeeded, 2u);
  EXPECT_LT(e.summary.meanPointToPoint, 0.0003);
}

TEST(Stitch, AFrameFromElsewhereIsRefusedWithItsReasonAndStartsANewSection) {
  const auto s = sweep(3, 3);
  std::vector<pave::PointCloud> frames = cloudsOf(s);
  frames[2] = sweep(8, 8).frames[7].cloud; // another lane: nothing in common with frame 1
  const pave::Stitched st = pave::stitchFrames(frames);
  EXPECT_TRUE(st.pairs[1].registered) << st.pairs[1].reason;
  EXPECT_FALSE(st.pairs[2].registered);
  EXPECT_FALSE(st.pairs[2].reason.empty());
  ASSERT_EQ(st.sections.size(), 2u);
  EXPECT_EQ(st.sectionOf, (std::vector<int>{0, 0, 1}));
}

TEST(Stitch, ACoversRimRegistersAPairOverARibLatticeWhoseFitsAPeriodApartAreAsGood) {
  // Manhole sweep 3: the overlap of frames 3 and 4 is all rib lattice (40 mm period), and fits a
  // period apart leave the same residuals; each frame sees a different arc of the cover's rim.
  const pave::synth::FrameSweep s = manholeSweep(3);
  const std::vector<pave::PointCloud> frames{s.frames[3].cloud, s.frames[4].cloud};
  const std::vector<pave::RigidTransform> truth{s.frames[3].cameraToLane, s.frames[4].cameraToLane};
  pave::StitchParams p;
  p.coverRims = false;
  const pave::Stitched blind = pave::stitchFrames(frames, p);
  EXPECT_FALSE(blind.pairs[1].registered);
  EXPECT_NE(blind.pairs[1].reason.find("ambiguous"), std::string::npos) << blind.pairs[1].reason;
  const pave::Stitched st = pave::stitchFrames(frames);
  ASSERT_TRUE(st.pairs[1].registered) << st.pairs[1].reason;
  EXPECT_EQ(st.pairs[1].coarse, pave::CoarseMethod::CoverRim);
  const pave::RegistrationErrors e = pave::registrationErrors(frames, {st.poses, st.sectionOf}, truth);
  EXPECT_EQ(e.summary.succeeded, 1u);
  EXPECT_LT(e.summary.maxPointToPoint, 0.002);
}

TEST(Stitch, FramesSeeingTwoCoversOfOneRadiusAreRefusedNotLaidRimOnRim) {
  // Sweeps 3 and 2 have covers of 652 mm within 0.1 mm; frame 3 of one and frame 0 of the other
  // each see a rim, but share no ground.
  const pave::Stitched st =
      pave::stitchFrames({manholeSweep(3).frames[3].cloud, manholeSweep(2).frames[0].cloud});
  EXPECT_FALSE(st.pairs[1].registered);
  EXPECT_NE(st.pairs[1].reason.find("cover rims: surfaces disagree"), std::string::npos)
      << st.pairs[1].reason;
  EXPECT_EQ(st.sections.size(), 2u);
}

// Frames `first` and first + 1 of variety sweep `seed`, stitched and scored against the truth.
struct VarietyPair {
  pave::Stitched stitched;
  pave::RegistrationErrors errors;
};

// Frames `first` and first + 1 of variety sweep `seed`, with their true poses.
struct VarietyFrames {
  std::vector<pave::PointCloud> frames;
  std::vector<pave::RigidTransform> truth;
};

VarietyFrames varietyFrames(std::uint64_t seed, std::size_t first) {
  pave::synth::FrameSweepParams p;
  p.seed = seed;
  const pave::synth::FrameSweep s = pave::synth::makeFrameSweep(pave::synth::drawFrameSweep(p));
  EXPECT_GT(s.frames.size(), first + 1);
  return {{s.frames[first].cloud, s.frames[first + 1].cloud},
          {s.frames[first].cameraToLane, s.frames[first + 1].cameraToLane}};
}

VarietyPair stitchVarietyPair(const VarietyFrames& v, const pave::StitchParams& params = {}) {
  VarietyPair out{pave::stitchFrames(v.frames, params), {}};
  out.errors = pave::registrationErrors(v.frames, {out.stitched.poses, out.stitched.sectionOf}, v.truth);
  return out;
}

VarietyPair stitchVarietyPair(std::uint64_t seed, std::size_t first) {
  return stitchVarietyPair(varietyFrames(seed, first));
}

TEST(Stitch, APairWhoseSurfacesAgreeNowhereIsRefusedNotTakenAtZeroRms) {
  // Variety sweep 2 (worn texture, the camera tilted 4° and more): for frames 6 and 7 the dense
  // correlation's best peak lays frame 7 where ICP uses no sample; its RMS, then 0, passed every test
  // and the frame was placed 340 mm from the truth.
  const VarietyPair v = stitchVarietyPair(2, 6);
  // Refused, or placed right: never misplaced.
  EXPECT_EQ(v.errors.summary.registered, v.errors.summary.succeeded) << v.stitched.pairs[1].reason;
  if (v.stitched.pairs[1].registered) {
    EXPECT_GT(v.stitched.pairs[1].icpRms, 0);
  }
}

// A grid cell's height sits at the cell's centre, up to half a cell from the point it came from: the
// fit of the grids left tined pairs (sweep 21, the square cover beside tining of sweep 4) and a dense
// one (sweep 7) 0.19–0.68 mm from the truth (P-P), the fit of the frames' own points after it
// 0.006–0.034 mm.
TEST(Stitch, TheFitRefinedOnTheFramesPointsEndsNearerTheTruthThanTheGridsFit) {
  pave::StitchParams grids;
  grids.refineOnPoints = false;
  for (const auto& [seed, first] : {std::pair<std::uint64_t, std::size_t>{21, 1}, {4, 1}, {7, 1}}) {
    const VarietyFrames frames = varietyFrames(seed, first);
    const VarietyPair before = stitchVarietyPair(frames, grids), after = stitchVarietyPair(frames);
    ASSERT_TRUE(before.stitched.pairs[1].registered && after.stitched.pairs[1].registered)
        << "sweep " << seed;
    const double was = before.errors.pairs[0].pointToPoint, is = after.errors.pairs[0].pointToPoint;
    EXPECT_GT(was, 0.15e-3) << "sweep " << seed;
    EXPECT_LT(is, 0.06e-3) << "sweep " << seed << ": " << 1e3 * was << " → " << 1e3 * is << " mm";
  }
}

// Tined concrete (3 mm grooves 13–26 mm apart): the correlation's peak is blunt along the grooves and
// lies 40–70 mm from the truth, from where ICP reaches it; and the grooves' edges leave a right fit
// 0.35 mm RMS on sweep 19, over the 0.3 mm the limit was before it followed the frames' noise floor.
// Before, both pairs were refused ("ICP left the coarse estimate by more than 20 mm").
TEST(Stitch, TinedConcreteRegistersThoughICPSlidesFarAlongTheGrooves) {
  for (const auto& [seed, first] : {std::pair<std::uint64_t, std::size_t>{5, 0}, {19, 0}}) {
    const VarietyPair v = stitchVarietyPair(seed, first);
    EXPECT_TRUE(v.stitched.pairs[1].registered) << "sweep " << seed << ": " << v.stitched.pairs[1].reason;
    EXPECT_EQ(v.errors.summary.succeeded, 1u) << "sweep " << seed;
    EXPECT_EQ(v.stitched.pairs[1].coarse, pave::CoarseMethod::Correlation) << "sweep " << seed;
  }
}

// Square covers' rib lattices (no circle to find), sweeps 4 and 65: on sweep 4 the fits a period apart
// leave 0.46–0.49 mm and the right one 0.47 mm; with the RMS limit following the frames' noise floor,
// the best of the four screened fits refined was taken as a distinct optimum, 81 mm from the truth
// (the fifth, a period away, was as good), and is now refused as ambiguous, the screen refined while a
// fit may tie. On sweep 65 ICP slid 117 mm from its estimate along the lattice to a fit of 0.31 mm
// (2.75 noise floors) whose band images correlate as well, distinct among those found, where the right
// one (0.28 mm) was never found: distinct fits are now taken only up to 2.6 floors.
TEST(Stitch, ACoverLatticeSeenWithoutARimIsRefusedNotMisplaced) {
  for (const auto& [seed, first] : {std::pair<std::uint64_t, std::size_t>{4, 2}, {65, 3}}) {
    const VarietyPair v = stitchVarietyPair(seed, first);
    EXPECT_EQ(v.errors.summary.registered, v.errors.summary.succeeded)
        << "sweep " << seed << ": " << v.stitched.pairs[1].reason;
  }
}

// Sweep 68's round cover seen by frames 3 and 4: both rims found, and the fit about them good at
// 0.16 mm RMS, but turned 2° about the rim 0.15 mm: the rim fixes the shift, not the turn, and the
// pair was misplaced. It is now refused from the rims ("the rim leaves the turn open").
TEST(Stitch, ARimThatLeavesTheTurnOpenDoesNotRegisterThePair) {
  const VarietyPair v = stitchVarietyPair(68, 3);
  EXPECT_EQ(v.errors.summary.registered, v.errors.summary.succeeded) << v.stitched.pairs[1].reason;
  if (!v.stitched.pairs[1].registered) {
    EXPECT_NE(v.stitched.pairs[1].reason.find("the rim leaves the turn open"), std::string::npos)
        << v.stitched.pairs[1].reason;
  }
}

// Sweep 28's round cover: a gap 12 mm wide and 8 mm deep, a chequered pattern 4.7 mm high. The trench
// test compared cells 6 mm either side, inside such a gap, and wanted them 6 mm higher: frames 3 and 4
// saw no rim, their lattice fits tied and the pair was refused (or, with the RMS limit following the
// noise floor alone, misplaced 130 mm). Now both frames see the rim and it registers the pair.
TEST(Stitch, AWideGapsRimRegistersACoverLatticePair) {
  const VarietyPair v = stitchVarietyPair(28, 3);
  EXPECT_TRUE(v.stitched.pairs[1].registered) << v.stitched.pairs[1].reason;
  EXPECT_EQ(v.stitched.pairs[1].coarse, pave::CoarseMethod::CoverRim);
  EXPECT_EQ(v.errors.summary.succeeded, 1u);
}

// Frames levelled each on its own plane, which a rut tilts, lie 8–25 mm apart in height at a corner,
// and the correlation's estimate is a turn about z and a shift: sweep 11's tined pair, its peak 1 mm
// from the truth in the plane, and sweep 2's worn pair were refused as "ICP left the coarse estimate
// by more than 20 mm", the height counted as a move. The estimate is now judged in the plane.
TEST(Stitch, ACoarseEstimateIsJudgedInThePlaneNotByTheHeightsOfFramesLevelledApart) {
  for (const auto& [seed, first] : {std::pair<std::uint64_t, std::size_t>{11, 0}, {2, 6}}) {
    const VarietyPair v = stitchVarietyPair(seed, first);
    EXPECT_TRUE(v.stitched.pairs[1].registered) << "sweep " << seed << ": " << v.stitched.pairs[1].reason;
    EXPECT_EQ(v.errors.summary.succeeded, 1u) << "sweep " << seed;
  }
}

// Sweep 18's plain cover fills frames 3–5: the band images' best peaks stand 5.2–5.6 σ, where the
// best of the ~10⁶ shifts and turns scored reaches 5.3 σ by chance, and ICP laid the smooth cover on
// itself 135 and 282 mm from the truth at 1.3 noise floors, as well as the right fit. Both pairs were
// misplaced; peaks that do not stand out of chance are no hypotheses now, and the pairs are refused.
TEST(Stitch, APlainCoverFillingTheFramesIsRefusedNotLaidWhereChanceFits) {
  for (std::size_t first : {3, 4}) {
    const VarietyPair v = stitchVarietyPair(18, first);
    EXPECT_FALSE(v.stitched.pairs[1].registered) << "frames " << first << "–" << first + 1;
    EXPECT_NE(v.stitched.pairs[1].reason.find("stands out of chance"), std::string::npos)
        << v.stitched.pairs[1].reason;
  }
}

// Sweep 68's frames 6–7, tined concrete beside a cover: ICP stopped in one of the shallow optima that
// the mortar's faint texture leaves along the grooves, 0.28 mm RMS within the limit, and the pair was
// placed 8 mm off (P-P); the fit is as good 3 mm on, and the pair is now refused with the shift it
// leaves open.
TEST(Stitch, AFitNoBetterThanItselfShiftedAlongTheGroovesIsRefusedNotMisplaced) {
  const VarietyPair v = stitchVarietyPair(68, 6);
  EXPECT_EQ(v.errors.summary.registered, v.errors.summary.succeeded) << v.stitched.pairs[1].reason;
  EXPECT_FALSE(v.stitched.pairs[1].registered);
  EXPECT_NE(v.stitched.pairs[1].reason.find("the surfaces leave the shift open"), std::string::npos)
      << v.stitched.pairs[1].reason;
}

TEST(StitchCli, EveryMethodWritesTheSectionAndPosesAndBadInputWritesNothing) {
  pave::test::Scratch dir;
  const std::string sw = (dir / "sweep").string();
  ASSERT_EQ(pavecloud("synth frames -q -o " + sw + " --frames 3 --seed 3", dir).status, 0);
  std::string frames;
  for (int i = 0; i < 3; ++i) frames += " " + sw + "/frame_00" + std::to_string(i) + ".ply";
  for (const std::string method : {"wavelet", "fpfh", "icp"}) {
    const std::string out = (dir / (method + ".ply")).string(), poses = (dir / (method + ".json")).string();
    const pave::test::CliRun r =
        pavecloud("stitch -q" + frames + " -o " + out + " --poses " + poses + " --method " + method +
                      (method == "fpfh" ? " --fpfh-iterations 20000" : ""),
                  dir);
    ASSERT_EQ(r.status, 0) << method << ": " << r.err;
    EXPECT_TRUE(std::filesystem::exists(out)) << method;
    std::ifstream in(poses);
    const nlohmann::json j = nlohmann::json::parse(in);
    ASSERT_EQ(j["frames"].size(), 3u) << method;
    if (method == "wavelet") {
      EXPECT_TRUE(r.err.empty()) << r.err; // every pair registered: one section, no warning
      const pave::test::CliRun e =
          pavecloud("eval registration -q --json --poses " + poses + " --truth " + sw, dir);
      ASSERT_EQ(e.status, 0) << e.err;
      EXPECT_EQ(nlohmann::json::parse(e.out)["summary"]["succeeded"], 2);
    } else {
      // A baseline that fails says so per pair, one line each, and the sections are split there.
      std::istringstream lines(r.err);
      for (std::string line; std::getline(lines, line);)
        EXPECT_EQ(line.rfind("pavecloud: stitch: ", 0), 0u) << line;
    }
  }
  // A missing frame: one line naming it, a non-zero exit, and no section written.
  const std::string out = (dir / "bad.ply").string();
  const pave::test::CliRun r = pavecloud("stitch" + frames + " " + sw + "/missing.ply -o " + out, dir);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("missing.ply"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
  // Frames are read side by side; of two bad ones, the first in sweep order is named, as when they
  // were read one after the other.
  {
    std::ofstream cut(sw + "/cut.ply", std::ios::binary);
    std::ifstream whole(sw + "/frame_001.ply", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(whole)), std::istreambuf_iterator<char>());
    cut << bytes.substr(0, bytes.size() / 2);
  }
  const pave::test::CliRun two =
      pavecloud("stitch" + frames + " " + sw + "/cut.ply " + sw + "/missing.ply -o " + out, dir);
  EXPECT_NE(two.status, 0);
  EXPECT_NE(two.err.find("cut.ply"), std::string::npos) << two.err;
  EXPECT_EQ(two.err.find("missing.ply"), std::string::npos) << two.err;
  EXPECT_EQ(std::count(two.err.begin(), two.err.end(), '\n'), 1) << two.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

} // namespace
