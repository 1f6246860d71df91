// Full-section stitching of structured-light frames (structured-light paper §2.1–2.2): every frame
// is levelled, rasterised and described by wavelet texture features; frame i is registered to
// frame i − 1 along the sweep; the motions are composed into one section, whose overlapping cells
// are merged, each taken from one frame only.
//
// Frames come as the sensor delivers them: camera coordinates, z = range toward the road, metres.
// The section is z up, in the levelled frame of its first frame. A frame that cannot be registered
// (too little overlap or texture) is reported with the reason, and a new section starts there:
// frames are never silently misplaced. Thread-safety: a pure function (TBB inside).
#pragma once

#include "pave/fpfh.hpp"
#include "pave/level.hpp"
#include "pave/raster.hpp"
#include "pave/registration.hpp"
#include "pave/wavelet.hpp"

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace pave {

enum class RegistrationMethod : std::uint8_t {
  Wavelet, // wavelet texture matching + RANSAC/Kabsch + point-to-plane ICP (pavecloud)
  Icp,     // baseline: point-to-plane ICP from the identity
  Fpfh,    // baseline: FPFH + RANSAC (pave/fpfh.hpp, as Open3D 0.16) + point-to-plane ICP
};

struct StitchParams {
  RegistrationMethod method = RegistrationMethod::Wavelet;
  LevelParams level;
  RasterParams raster;
  TextureParams texture;
  MatchParams match;
  RansacRigidParams ransac;
  FpfhParams fpfh; // RegistrationMethod::Fpfh
  IcpParams icp;
  // Where feature matching fails, the dense correlation of the band images (correlateFrames) gives
  // the coarse hypotheses instead.
  bool denseFallback = true;
  CorrelationParams correlation;
  double minOverlap = 0.1; // fraction of a frame's cells over its predecessor after ICP, at least
  // m, point-to-plane RMS after ICP, at most: correct pairs of the 0.1 mm-noise camera give
  // 0.14 mm (0.2–0.27 mm over a manhole's edges); a smooth surface laid flat on another at a wrong
  // place 0.3 mm and more, a wrong alignment on repetitive texture 0.4–1.7 mm.
  double maxIcpRms = 0.0003;
  double acceptIcpRms = 0.0002; // m, a hypothesis refined to this RMS is taken without trying the next
  // More coarse hypotheses than this (dense correlation gives 24) are screened by ICP at the
  // pyramid's coarsest level alone, at most screenIterations; the best refineHypotheses distinct
  // fits of the screen, best first, are refined through the finer levels. The right fit settles
  // in 5–15 iterations of the screen and screens best or nearly, and the finer levels cost about
  // 10 times the coarsest.
  int refineHypotheses = 4;
  int screenIterations = 15;
  // A fit up to maxDistinctIcpRms is also accepted when it is a distinct optimum: at most
  // distinctRatio of the RMS of the best other fit, one that ends more than distinctDistance away
  // (a frame corner). Over a manhole cover's rib lattice the right fit gives 0.32–0.37 mm (the ring
  // gap is seen differently from each side) and the lattice's other periods 0.34–1.7 mm: where the
  // runner-up is as good, the pair is ambiguous and refused rather than guessed.
  double maxDistinctIcpRms = 0.0004; // m
  double distinctRatio = 0.8;
  double distinctDistance = 0.005; // m
  double maxCoarseToFine = 0.02;   // m, ICP may move a frame corner this far from the coarse estimate
  // A pair whose frames both see a manhole cover's rim (findCoverRim; radii within rimTolerance)
  // is registered first from the rims' centres (its coarse estimate "cover rim"), and the fit must
  // keep them within rimTolerance: a rim seen over 60–200° of arc gives its centre within 2–6 mm,
  // and a cover's rib lattice repeats every 40 mm, so fits a period apart, which the surfaces alone
  // cannot tell apart, are told apart by the rim.
  bool coverRims = true;
  CoverRimParams rim;
  double rimTolerance = 0.01; // m
};

// How a pair's coarse estimate was found (POSES.json "coarse").
enum class CoarseMethod : std::uint8_t { None, CoverRim, Features, Correlation, Fpfh };
std::string_view coarseMethodName(CoarseMethod m); // "", "cover rim", "features", "correlation", "fpfh"

struct PairRegistration {
  bool registered = false;
  std::string reason;                                     // why not, when not registered
  CoarseMethod coarse = CoarseMethod::None;               // the last tried
  std::size_t matches = 0;                                // feature matches
  std::size_t inliers = 0;                                // RANSAC-consistent matches
  double coarseRms = 0;                                   // m, RANSAC inlier RMS
  double correlation = 0;                                 // best band-image correlation, when tried
  double icpRms = 0;                                      // m, point-to-plane RMS after ICP
  double overlap = 0;                                     // fraction of the frame over its predecessor
  RigidTransform toPrevious = RigidTransform::Identity(); // levelled frame i → levelled frame i − 1
};

struct StageTimes {
  double level = 0, raster = 0, features = 0, match = 0, ransac = 0, correlation = 0, icp = 0, merge = 0; // s
  double total() const { return level + raster + features + match + ransac + correlation + icp + merge; }
};

struct Section {
  std::vector<int> frames; // indices of its frames, in sweep order
  PointCloud cloud;        // merged points, z up, each point from one frame only
  HeightGrid grid;         // merged heights
  Attribute frameOfPoint{"frame", ScalarType::Int32, {}}; // which frame each point of `cloud` came from
  Attribute pointOfFrame{"point", ScalarType::Int32, {}}; // and its index in that frame's input
};

struct Stitched {
  std::vector<RigidTransform> poses;   // per frame: raw frame coordinates → its section's coordinates
  std::vector<int> sectionOf;          // per frame: index into `sections`
  std::vector<Levelling> levelling;    // per frame
  std::vector<PairRegistration> pairs; // pairs[i]: frame i onto frame i − 1 (pairs[0] unused)
  std::vector<std::string> notes;      // e.g. fewer wavelet levels than asked
  std::vector<Section> sections;
  StageTimes times;
};

// Throws pave::Error when `frames` is empty or a frame has fewer than 3 points.
Stitched stitchFrames(const std::vector<PointCloud>& frames, const StitchParams& params = {});

} // namespace pave
