// Full-section stitching compared as in Table 2 of the structured-light paper (§3.2), on synthetic
// sweeps with exact truth (issue 4): 8 frames of 640 × 512 with about 40 % overlap, the paper's three
// scenarios (smooth, manhole, marking) × seeds 1..N (N = 10, or PAVE_BENCH_SEEDS; PAVE_BENCH_SCENARIOS
// =smooth,manhole runs only those; PAVE_BENCH_METHODS=pavecloud,Open3D ICP only the rows whose
// name contains one of those words); and the variety sweeps of `synth frames --variety`
// (synth::drawFrameSweep: scenario, texture, cover or grating, markings, camera tilt and height,
// overlap and frame count drawn per sweep): PAVE_BENCH_VARIETY sweeps (default 30) from seed
// PAVE_BENCH_VARIETY_FIRST (default 6001, a range never looked at while developing; 0 sweeps: none).
// 5001–5030, the range before, decided one choice (the cover rims' trench depth) and is spent.
//
// Methods:
//   pavecloud          stitchFrames with the default StitchParams (what `pavecloud stitch` ships)
//   features only      the same without the fall-backs where matching fails (the cover rims, the
//                      dense band-image correlation)
//   paper per-cell     features only with MatchParams::descriptor = Descriptor::Cell: the paper's
//                      literal matching of each cell's own 1 × 9 wavelet level vector
//   pavecloud FPFH     RegistrationMethod::Fpfh: pavecloud's own FPFH (descriptors as Open3D 0.16's,
//                      its tutorial's parameters: pave/registration.hpp) + RANSAC + ICP on the height grids
//   pavecloud ICP      RegistrationMethod::Icp: point-to-plane ICP on the height grids from the identity
//   Open3D FPFH        Open3D 0.16 FPFH + RANSAC (registration_ransac_based_on_feature_matching) +
//                      point-to-plane ICP, on the levelled frames (pave::levelPlane), voxel-downsampled
//   Open3D ICP         Open3D point-to-plane ICP from the identity on the same levelled frames
// Every method is scored by pave::registrationErrors (include/pave/eval.hpp) against the sweep's true
// camera → lane poses: a pair succeeds when it is registered (its frames end in one section) and its
// mean P-P over the true overlap is at most 2 mm. P-P and P-Pl are means over the registered pairs.
// Time per section is wall time on this machine for all 8 frames (the library's TBB loops use every
// core; Open3D uses its own OpenMP threads), excluding making the sweep.
//
// Built as its own executable with a plain main(): the table is the result, not a counter.
#include "bench_common.hpp"
#include "pave/eval.hpp"
#include "pave/level.hpp"
#include "pave/registration.hpp"
#include "pave/synth.hpp"

#include <optional>

#ifdef PAVE_HAVE_OPEN3D
#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/CorrespondenceChecker.h>
#include <open3d/pipelines/registration/Feature.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace {

// The one place that names the synthetic-data namespace (it may move; change it here only).
namespace synth = pave::synth;

// What a method returns for one sweep: the poses to score, its time and the time of its stages.
struct Run {
  pave::EstimatedPoses poses;
  double seconds = 0;                                 // wall time for the section
  std::vector<std::pair<std::string, double>> stages; // s
};

struct Method {
  std::string name;
  std::function<Run(const std::vector<pave::PointCloud>&)> run;
};

Run runPave(const std::vector<pave::PointCloud>& frames, const pave::StitchParams& params) {
  const pave::Stopwatch t;
  const pave::Stitched s = pave::stitchFrames(frames, params);
  Run out;
  out.seconds = t.seconds();
  out.poses = {s.poses, s.sectionOf};
  const pave::StageTimes& st = s.times;
  out.stages = {{"level", st.level}, {"raster", st.raster}, {"features", st.features},
                {"match", st.match}, {"ransac", st.ransac}, {"correlation", st.correlation},
                {"icp", st.icp},     {"merge", st.merge}};
  return out;
}

#ifdef PAVE_HAVE_OPEN3D

namespace o3d = open3d;
namespace reg = open3d::pipelines::registration;

// Open3D parameters, after its own global-registration tutorial (normals at 2–2.5 voxels, FPFH at
// 5, RANSAC distance 1.5 voxels, mutual filter, edge-length check 0.9, 100 000 iterations), at the 3 mm voxel
// that keeps ≈ 50 000 points a frame: finer voxels make FPFH + RANSAC far slower without helping on flat,
// fine-textured pavement.
struct Open3dParams {
  double voxel = 0.003;           // m, voxel-grid downsampling
  double normalRadius = 0.0075;   // m, normal estimation (hybrid search, ≤ 30 neighbours)
  double fpfhRadius = 0.015;      // m, FPFH neighbourhood (hybrid search, ≤ 100 neighbours)
  double ransacDistance = 0.0045; // m, RANSAC inlier distance and distance checker
  bool mutualFilter = true; // keep mutual feature matches only (the tutorial; 0/7 → 1/7 on a manhole sweep)
  int ransacIterations = 100000;         // RANSACConvergenceCriteria(max_iteration, confidence 0.999)
  double icpDistance = 0.003;            // m, refinement ICP correspondence distance
  double icpFromIdentityDistance = 0.05; // m, ICP from the identity: generous, to give it a chance
  int icpIterations = 50;
  double minFitness = 0.1; // fraction of source points with a partner: the same floor as
                           // StitchParams::minOverlap, below it a pair is "not registered"
};

struct Open3dFrame {
  pave::Levelling levelling;
  std::shared_ptr<o3d::geometry::PointCloud> cloud; // levelled, downsampled, with normals
  std::shared_ptr<reg::Feature> fpfh;
};

Open3dFrame prepare(const pave::PointCloud& raw, const Open3dParams& p, bool features) {
  Open3dFrame f;
  f.levelling = pave::levelPlane(raw);
  const pave::PointCloud lev = pave::levelled(raw, f.levelling);
  o3d::geometry::PointCloud full;
  full.points_.reserve(lev.size());
  for (std::size_t i = 0; i < lev.size(); ++i) full.points_.push_back(lev.world(i));
  f.cloud = full.VoxelDownSample(p.voxel);
  f.cloud->EstimateNormals(o3d::geometry::KDTreeSearchParamHybrid(p.normalRadius, 30));
  f.cloud->OrientNormalsToAlignWithDirection(Eigen::Vector3d::UnitZ()); // levelled: z up
  if (features)
    f.fpfh = reg::ComputeFPFHFeature(*f.cloud, o3d::geometry::KDTreeSearchParamHybrid(p.fpfhRadius, 100));
  return f;
}

// Registers frame i onto frame i − 1 for every i, composes the motions into sections (a new one
// where a pair is not registered), as stitchFrames does.
Run runOpen3d(const std::vector<pave::PointCloud>& frames, bool fpfh, const Open3dParams& p = {}) {
  Run out;
  const pave::Stopwatch t0;
  double tPrepare = 0, tGlobal = 0, tIcp = 0;
  std::vector<Open3dFrame> f;
  for (const pave::PointCloud& c : frames) {
    const pave::Stopwatch t;
    f.push_back(prepare(c, p, fpfh));
    tPrepare += t.seconds();
  }
  const std::size_t n = frames.size();
  out.poses.poses.resize(n);
  out.poses.sectionOf.resize(n);
  out.poses.poses[0] = f[0].levelling.transform;
  int section = 0;
  for (std::size_t i = 1; i < n; ++i) {
    Eigen::Matrix4d start = Eigen::Matrix4d::Identity();
    bool found = true;
    if (fpfh) {
      const pave::Stopwatch t;
      const reg::CorrespondenceCheckerBasedOnEdgeLength edge(0.9);
      const reg::CorrespondenceCheckerBasedOnDistance distance(p.ransacDistance);
      const reg::RegistrationResult r = reg::RegistrationRANSACBasedOnFeatureMatching(
          *f[i].cloud, *f[i - 1].cloud, *f[i].fpfh, *f[i - 1].fpfh, p.mutualFilter, p.ransacDistance,
          reg::TransformationEstimationPointToPoint(false), 3, {edge, distance},
          reg::RANSACConvergenceCriteria(p.ransacIterations, 0.999));
      tGlobal += t.seconds();
      start = r.transformation_;
      found = r.correspondence_set_.size() >= 3;
    }
    reg::RegistrationResult icp;
    if (found) {
      const pave::Stopwatch t;
      icp =
          reg::RegistrationICP(*f[i].cloud, *f[i - 1].cloud, fpfh ? p.icpDistance : p.icpFromIdentityDistance,
                               start, reg::TransformationEstimationPointToPlane(),
                               reg::ICPConvergenceCriteria(1e-7, 1e-7, p.icpIterations));
      tIcp += t.seconds();
    }
    if (found && icp.fitness_ >= p.minFitness) {
      pave::RigidTransform toPrevious;
      toPrevious.matrix() = icp.transformation_;
      out.poses.poses[i] = out.poses.poses[i - 1] * f[i - 1].levelling.transform.inverse() * toPrevious *
                           f[i].levelling.transform;
    } else {
      ++section;
      out.poses.poses[i] = f[i].levelling.transform;
    }
    out.poses.sectionOf[i] = section;
  }
  out.seconds = t0.seconds();
  out.stages = {{fpfh ? "level+voxel+normals+fpfh" : "level+voxel+normals", tPrepare},
                {"ransac", tGlobal},
                {"icp", tIcp}};
  return out;
}

#endif

// Sums over the sweeps of one scenario for one method.
struct Tally {
  std::size_t sweeps = 0, pairs = 0, registered = 0, succeeded = 0, successCount = 0, planeCount = 0;
  double pp = 0, ppSuccess = 0, ppl = 0, floor = 0, section = 0, seconds = 0, worst = 0;
  std::size_t sectionCount = 0;
  std::map<std::string, double> stages;
  std::vector<std::string> stageOrder;
};

void add(Tally& t, const pave::RegistrationErrors& e, const Run& run) {
  ++t.sweeps;
  t.seconds += run.seconds;
  for (const auto& [name, s] : run.stages) {
    if (!t.stages.count(name)) t.stageOrder.push_back(name);
    t.stages[name] += s;
  }
  for (const pave::PairError& p : e.pairs) {
    ++t.pairs;
    t.floor += p.pointToPlaneTruth;
    if (!p.registered) continue;
    ++t.registered;
    t.pp += p.pointToPoint;
    t.worst = std::max(t.worst, p.pointToPoint);
    if (std::isfinite(p.pointToPlane)) {
      t.ppl += p.pointToPlane;
      ++t.planeCount;
    }
    if (p.success) {
      ++t.succeeded;
      t.ppSuccess += p.pointToPoint;
      ++t.successCount;
    }
  }
  if (std::isfinite(e.summary.sectionMean)) {
    t.section += e.summary.sectionMean;
    ++t.sectionCount;
  }
}

std::string mm(double sum, std::size_t count) {
  char buf[32];
  if (count == 0)
    std::snprintf(buf, sizeof buf, "%9s", "-");
  else
    std::snprintf(buf, sizeof buf, "%9.3f", 1e3 * sum / static_cast<double>(count));
  return buf;
}

std::string percent(std::size_t part, std::size_t whole) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%6.1f %%",
                whole ? 100.0 * static_cast<double>(part) / static_cast<double>(whole) : 0.0);
  return buf;
}

using bench::scenariosFromEnvironment;
using bench::seedsFromEnvironment;

// The rows: every method, or those PAVE_BENCH_METHODS names.
std::vector<Method> methodsFromEnvironment() {
  std::vector<Method> methods;
  methods.push_back({"pavecloud (shipped)", [](const auto& f) { return runPave(f, {}); }});
  methods.push_back({"pavecloud features only", [](const auto& f) {
                       pave::StitchParams p;
                       p.denseFallback = false;
                       p.coverRims = false;
                       return runPave(f, p);
                     }});
  methods.push_back({"paper per-cell match", [](const auto& f) {
                       pave::StitchParams p;
                       p.match.descriptor = pave::Descriptor::Cell;
                       p.denseFallback = false;
                       p.coverRims = false;
                       return runPave(f, p);
                     }});
  methods.push_back({"pavecloud FPFH+RANSAC+ICP", [](const auto& f) {
                       pave::StitchParams p;
                       p.method = pave::RegistrationMethod::Fpfh;
                       return runPave(f, p);
                     }});
  methods.push_back({"pavecloud ICP (identity)", [](const auto& f) {
                       pave::StitchParams p;
                       p.method = pave::RegistrationMethod::Icp;
                       return runPave(f, p);
                     }});
#ifdef PAVE_HAVE_OPEN3D
  methods.push_back({"Open3D FPFH+RANSAC+ICP", [](const auto& f) { return runOpen3d(f, true); }});
  methods.push_back({"Open3D ICP (identity)", [](const auto& f) { return runOpen3d(f, false); }});
#endif
  // PAVE_BENCH_METHODS=pavecloud,Open3D ICP keeps the rows whose name contains one of the words.
  if (const char* only = std::getenv("PAVE_BENCH_METHODS"); only && *only) {
    std::vector<std::string> words;
    for (std::string list = only; !list.empty();) {
      const std::size_t end = std::min(list.find(','), list.size());
      if (end > 0) words.push_back(list.substr(0, end));
      list.erase(0, std::min(end + 1, list.size()));
    }
    std::erase_if(methods, [&](const Method& m) {
      return std::none_of(words.begin(), words.end(),
                          [&](const std::string& w) { return m.name.find(w) != std::string::npos; });
    });
  }
  return methods;
}

using Tallies = std::map<std::pair<int, std::size_t>, Tally>; // (scenario, method)

// One method on one sweep. A method that throws registers nothing: every frame its own section.
Run runOrNothing(const Method& method, const std::vector<pave::PointCloud>& frames,
                 const std::vector<pave::RigidTransform>& truth) {
  Run run;
  try {
    run = method.run(frames);
  } catch (const std::exception& ex) {
    std::fprintf(stderr, " [%s failed: %s]", method.name.c_str(), ex.what());
    run.poses.poses = truth;
    run.poses.sectionOf.resize(frames.size());
    for (std::size_t i = 0; i < frames.size(); ++i) run.poses.sectionOf[i] = static_cast<int>(i);
  }
  return run;
}

// A row of the table: sweeps of one scenario, or the variety sweeps.
struct Row {
  std::string name;
  std::optional<synth::Scenario> scenario; // none: the variety sweeps
  int firstSeed = 1, seeds = 0;
};

std::vector<Row> rowsFromEnvironment() {
  std::vector<Row> rows;
  const int seeds = seedsFromEnvironment();
  for (synth::Scenario sc : scenariosFromEnvironment())
    rows.push_back({std::string(synth::scenarioName(sc)), sc, 1, seeds});
  const int variety = bench::intFromEnvironment("PAVE_BENCH_VARIETY", 30, 0);
  if (variety > 0)
    rows.push_back(
        {"variety", std::nullopt, bench::intFromEnvironment("PAVE_BENCH_VARIETY_FIRST", 6001, 1), variety});
  return rows;
}

// Every method on the sweep of one row (the si-th) and seed.
void scoreSweep(const std::vector<Method>& methods, const Row& row, std::size_t si, int seed,
                Tallies& tallies) {
  synth::FrameSweepParams sp;
  sp.seed = static_cast<std::uint64_t>(seed);
  if (row.scenario)
    sp.lane.scenario = *row.scenario;
  else
    sp = synth::drawFrameSweep(sp);
  const pave::Stopwatch t;
  const synth::FrameSweep sweep = synth::makeFrameSweep(sp);
  std::vector<pave::PointCloud> frames;
  std::vector<pave::RigidTransform> truth;
  for (const auto& f : sweep.frames) {
    frames.push_back(f.cloud);
    truth.push_back(f.cameraToLane);
  }
  std::fprintf(
      stderr, "%s seed %d (%s, %s, %zu frames, overlap %.2f): sweep made in %.1f s;", row.name.c_str(), seed,
      std::string(synth::scenarioName(sp.lane.scenario)).c_str(),
      std::string(synth::texturePresetName(sp.lane.texture.value_or(synth::TexturePreset::Dense))).c_str(),
      sweep.frames.size(), sp.sweep.overlap, t.seconds());
  for (std::size_t m = 0; m < methods.size(); ++m) {
    const Run run = runOrNothing(methods[m], frames, truth);
    const pave::RegistrationErrors e = pave::registrationErrors(frames, run.poses, truth);
    add(tallies[{static_cast<int>(si), m}], e, run);
    std::fprintf(stderr, " %s %zu/%zu ok (%zu misplaced, %zu refused) %.2f s;", methods[m].name.c_str(),
                 e.summary.succeeded, e.summary.pairs, e.summary.registered - e.summary.succeeded,
                 e.summary.pairs - e.summary.registered, run.seconds);
  }
  std::fprintf(stderr, "\n");
}

void printTable2(const std::vector<Row>& rows, const std::vector<Method>& methods, const Tallies& tallies) {
  std::printf("\nTable 2 (structured-light paper §3.2) on synthetic sweeps: frames of 640 × 512;");
  for (const Row& r : rows)
    std::printf(" %s seeds %d..%d", r.name.c_str(), r.firstSeed, r.firstSeed + r.seeds - 1);
  std::printf(" (the scenarios: 8 frames, ~40 %% overlap; variety: drawn per sweep)\n");
  std::printf(
      "success: registered and mean P-P ≤ 2 mm against the truth; P-P, P-Pl: means over registered pairs "
      "(mm);\nP-Pl floor: P-Pl with the true motion (noise + texture); section: Kabsch-aligned section error "
      "(mm)\n\n");
  std::printf("%-9s %-26s %6s %10s %9s %9s %9s %9s %9s %9s %9s %10s\n", "scenario", "method", "pairs",
              "registered", "success", "P-P", "P-P succ", "P-P worst", "P-Pl", "P-Pl flr", "section",
              "s/section");
  for (std::size_t si = 0; si < rows.size(); ++si) {
    for (std::size_t m = 0; m < methods.size(); ++m) {
      const Tally& t = tallies.at({static_cast<int>(si), m});
      std::printf("%-9s %-26s %6zu %10s %9s %s %s %s %s %s %s %10.3f\n", rows[si].name.c_str(),
                  methods[m].name.c_str(), t.pairs, percent(t.registered, t.pairs).c_str(),
                  percent(t.succeeded, t.pairs).c_str(), mm(t.pp, t.registered).c_str(),
                  mm(t.ppSuccess, t.successCount).c_str(), mm(t.worst, t.registered ? 1 : 0).c_str(),
                  mm(t.ppl, t.planeCount).c_str(), mm(t.floor, t.pairs).c_str(),
                  mm(t.section, t.sectionCount).c_str(),
                  t.sweeps ? t.seconds / static_cast<double>(t.sweeps) : 0.0);
    }
  }
}

void printStageTimes(const std::vector<Row>& rows, const std::vector<Method>& methods,
                     const Tallies& tallies) {
  std::printf("\nStage times, mean per section (s)\n");
  for (std::size_t m = 0; m < methods.size(); ++m) {
    for (std::size_t si = 0; si < rows.size(); ++si) {
      const Tally& t = tallies.at({static_cast<int>(si), m});
      std::printf("%-9s %-26s", rows[si].name.c_str(), methods[m].name.c_str());
      for (const std::string& name : t.stageOrder)
        std::printf("  %s %.3f", name.c_str(), t.stages.at(name) / static_cast<double>(t.sweeps));
      std::printf("  | total %.3f\n", t.seconds / static_cast<double>(t.sweeps));
    }
  }
}

// Issue 4's acceptance for the shipped method (the first method) on the scenarios, and issue 16's on
// the variety sweeps, reported, not assumed.
void printAcceptance(const std::vector<Row>& rows, const Tallies& tallies) {
  std::size_t pairs = 0, succeeded = 0, registered = 0, sweeps = 0;
  double pp = 0, seconds = 0;
  for (std::size_t si = 0; si < rows.size(); ++si) {
    if (!rows[si].scenario) {
      const Tally& t = tallies.at({static_cast<int>(si), 0});
      const double mean = t.registered ? t.pp / static_cast<double>(t.registered) : NAN;
      std::printf(
          "\nacceptance (issue 16), pavecloud (shipped) on %zu variety pairs: misplaced (> 2 mm) %zu, "
          "refused %zu, mean P-P %.3f mm (≥ 200 pairs, 0, 0, ≤ 0.05 mm: %s)\n",
          t.pairs, t.registered - t.succeeded, t.pairs - t.registered, 1e3 * mean,
          t.pairs >= 200 && t.succeeded == t.pairs && mean <= 0.00005 ? "yes" : "NO");
      continue;
    }
    const Tally& t = tallies.at({static_cast<int>(si), 0});
    pairs += t.pairs;
    succeeded += t.succeeded;
    registered += t.registered;
    pp += t.pp;
    seconds += t.seconds;
    sweeps += t.sweeps;
  }
  if (pairs == 0) return;
  const double meanPp = registered ? pp / static_cast<double>(registered) : NAN;
  const double meanSeconds = sweeps ? seconds / static_cast<double>(sweeps) : NAN;
  std::printf(
      "\nacceptance (issue 4), pavecloud (shipped): every pair registered within 2 mm: %s (%zu of %zu); "
      "mean P-P ≤ 0.3 mm: %s (%.3f mm); section < 1.5 s: %s (%.3f s)\n",
      succeeded == pairs ? "yes" : "NO", succeeded, pairs, meanPp <= 0.0003 ? "yes" : "NO", 1e3 * meanPp,
      meanSeconds < 1.5 ? "yes" : "NO", meanSeconds);
}

int run() {
  const std::vector<Method> methods = methodsFromEnvironment();
  const std::vector<Row> rows = rowsFromEnvironment();
  Tallies tallies;
  for (std::size_t si = 0; si < rows.size(); ++si)
    for (int seed = rows[si].firstSeed; seed < rows[si].firstSeed + rows[si].seeds; ++seed)
      scoreSweep(methods, rows[si], si, seed, tallies);
  printTable2(rows, methods, tallies);
  printStageTimes(rows, methods, tallies);
  printAcceptance(rows, tallies);
#ifndef PAVE_HAVE_OPEN3D
  std::printf("(built without Open3D: install libopen3d-dev and reconfigure for the Open3D baselines)\n");
#endif
  return 0;
}

} // namespace

int main() { return bench::mainOf("pavecloud-bench-stitch", run); }
