// Rut segmentation compared as in Table 3 of the structured-light paper (§3.3), on stitched synthetic
// sections with exact per-point truth (issue 5): 8 frames of 640 × 512 stitched by stitchFrames (the
// shipped defaults), the paper's three scenarios (smooth, manhole, marking) × seeds 1..N (N = 10, or
// PAVE_BENCH_SEEDS; PAVE_BENCH_SCENARIOS=smooth,manhole runs only those). synth's default lanes: ruts
// in both wheel paths spanning the lane, 3–40 mm deep, half of them with heave, a pothole and a crack
// near them.
//
// Methods (rows):
//   pavecloud ransac-dbscan   detectDistresses with the default DetectParams (what `pavecloud detect`
//                             ships): RANSAC reference surface, silhouette-tuned DBSCAN, rut filter
//   RANSAC plane deviation    pave::planeDeviation: a plain RANSAC plane, points ≥ 1.5 mm below it are rut
//   region growing            pave::regionGrowing with its defaults: 1 cm voxels, k = 15 normals and
//                             curvature, regions of normals within 1° of their first seed's, the largest
//                             the road, the regions below it rut (own code: PCL is not installed)
//   region growing, PCL tutorial  the same on the points with PCL's tutorial parameters (k = 30, 3°,
//                             smooth mode, curvature 1.0, regions of 50 points)
// The baselines' defaults are the best of a grid by the mean rut F1 on the sections of seed 101 (not
// one of the benchmark's seeds): the plane's threshold over 1–5 mm; region growing over voxels
// {none, 3, 6, 10, 15 mm} × k {15, 30} × smooth mode or not × 1–8° × minimum region size. So the
// baselines are as good as they get here; the tutorial row shows what untuned region growing does.
// Scores (pave::segmentationScores): per-point precision, recall and F1 of the rut class against the
// rest, the truth of a section point being the class of the frame point it came from (Section's
// "frame" and "point" attributes). Each cell is the mean over the scenario's sections (a section where
// a method marks no rut point has precision 0 there). Time: wall time of the segmentation call per
// section on this machine (TBB on every core), excluding making the sweep and stitching it.
//
// Also: the other classes of pavecloud; each true rut's max depth against the truth (the found
// distress most of its points fall in); straightedge rut depth per profile and wheel path against the
// same straightedge on the noise-free Surface::height at the same stations (its mean over each
// station's raster cell, the profile's resolution), mapped into the lane frame (section → lane: the Kabsch
// fit of every section point to its lane position through the true camera → lane pose of its frame), where
// the true deepest point is on a rut (elsewhere — a pothole, a crack, a manhole's ring gap the camera does
// not see to the bottom — apart); DBSCAN on the same candidates by pavecloud and by Open3D 0.16
// (open3d::geometry::PointCloud::ClusterDBSCAN, same Eps and MinPts on (x, y, 0)); and the segmentation of a
// 2 M point section.
//
// PAVE_BENCH_SECTIONS=truth scores sections merged by the true poses instead (segmentation without
// registration errors); PAVE_BENCH_VERBOSE=1 prints what the rut filter saw of every large cluster.
//
// Built as its own executable with a plain main(): the table is the result, not a counter.
#include "bench_common.hpp"
#include "pave/cluster.hpp"
#include "pave/eval.hpp"
#include "pave/pipeline.hpp"
#include "pave/raster.hpp"
#include "pave/registration.hpp"
#include "pave/segment.hpp"
#include "pave/synth.hpp"

#ifdef PAVE_HAVE_OPEN3D
#include <open3d/geometry/PointCloud.h>
#endif

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <numbers>
#include <string>
#include <vector>

namespace {

// The one place that names the synthetic-data namespace (it may move; change it here only).
namespace synth = pave::synth;

using bench::scenariosFromEnvironment;
using bench::seedsFromEnvironment;

// ---------------------------------------------------------------------------------------------
// One stitched section with its truth

struct Case {
  synth::FrameSweep sweep;
  pave::Section section;                      // the section holding the most frames
  int frames = 0;                             // of the sweep in it
  std::vector<int> truthClass, truthDistress; // per section point
  pave::RigidTransform toLane;                // section → lane frame
  double sweepSeconds = 0, stitchSeconds = 0;
};

// Kabsch (Umeyama without scale) of every section point onto its lane position.
pave::RigidTransform sectionToLane(const pave::Section& s, const std::vector<pave::PointCloud>& frames,
                                   const synth::FrameSweep& sweep) {
  const std::size_t n = s.cloud.size(), stride = std::max<std::size_t>(1, n / 50000);
  const std::size_t m = (n + stride - 1) / stride;
  Eigen::Matrix3Xd from(3, m), to(3, m);
  for (std::size_t k = 0, j = 0; k < m; ++k, j += stride) {
    const auto f = static_cast<std::size_t>(s.frameOfPoint.values[j]);
    const auto p = static_cast<std::size_t>(s.pointOfFrame.values[j]);
    from.col(static_cast<Eigen::Index>(k)) = s.cloud.world(j);
    to.col(static_cast<Eigen::Index>(k)) = sweep.frames[f].cameraToLane * frames[f].world(p);
  }
  pave::RigidTransform T;
  T.matrix() = Eigen::umeyama(from, to, false);
  return T;
}

// The section the true poses give (PAVE_BENCH_SECTIONS=truth), to tell segmentation errors from
// registration errors: every frame placed in the lane frame by its true camera → lane pose, each 1 cm
// cell of the lane taken from one frame only (of the frames with points there, the one whose camera
// is nearest, as stitchFrames merges), spikes left out (stitchFrames' raster rejects them).
pave::Section trueSection(const synth::FrameSweep& sweep) {
  constexpr double kCell = 0.01;
  const auto key = [](const Eigen::Vector3d& q) {
    return (static_cast<std::int64_t>(std::floor(q.x() / kCell)) << 32) ^
           static_cast<std::int64_t>(std::floor(q.y() / kCell) + 1e6);
  };
  std::map<std::int64_t, std::uint32_t> covered; // cell → frames with a point there (bit mask)
  for (std::size_t f = 0; f < sweep.frames.size(); ++f)
    for (std::size_t p = 0; p < sweep.frames[f].cloud.size(); ++p)
      covered[key(sweep.frames[f].cameraToLane * sweep.frames[f].cloud.world(p))] |= 1u << f;
  pave::Section s;
  for (std::size_t f = 0; f < sweep.frames.size(); ++f) {
    s.frames.push_back(static_cast<int>(f));
    const synth::Frame& frame = sweep.frames[f];
    for (std::size_t p = 0; p < frame.cloud.size(); ++p) {
      if (frame.outlier[p]) continue;
      const Eigen::Vector3d q = frame.cameraToLane * frame.cloud.world(p);
      const std::uint32_t mask = covered[key(q)];
      std::size_t owner = f;
      double best = INFINITY;
      for (std::size_t g = 0; g < sweep.frames.size(); ++g)
        if (mask & (1u << g)) {
          const double d = (sweep.frames[g].cameraToLane.translation().head<2>() - q.head<2>()).squaredNorm();
          if (d < best) best = d, owner = g;
        }
      if (owner != f) continue;
      s.cloud.push_back(q.x(), q.y(), q.z());
      s.frameOfPoint.values.push_back(static_cast<double>(f));
      s.pointOfFrame.values.push_back(static_cast<double>(p));
    }
  }
  return s;
}

Case makeCase(synth::Scenario scenario, int seed, bool truePoses) {
  Case c;
  synth::FrameSweepParams sp;
  sp.seed = static_cast<std::uint64_t>(seed);
  sp.lane.scenario = scenario;
  pave::Stopwatch t;
  c.sweep = synth::makeFrameSweep(sp);
  c.sweepSeconds = t.seconds();
  std::vector<pave::PointCloud> frames;
  for (const auto& f : c.sweep.frames) frames.push_back(f.cloud);
  t.restart();
  if (truePoses) {
    c.section = trueSection(c.sweep);
  } else {
    pave::Stitched st = pave::stitchFrames(frames);
    std::size_t best = 0;
    for (std::size_t k = 1; k < st.sections.size(); ++k)
      if (st.sections[k].frames.size() > st.sections[best].frames.size()) best = k;
    c.section = std::move(st.sections[best]);
  }
  c.stitchSeconds = t.seconds();
  c.frames = static_cast<int>(c.section.frames.size());
  const std::size_t n = c.section.cloud.size();
  c.truthClass.resize(n);
  c.truthDistress.resize(n);
  for (std::size_t j = 0; j < n; ++j) {
    const synth::Frame& f = c.sweep.frames[static_cast<std::size_t>(c.section.frameOfPoint.values[j])];
    const auto p = static_cast<std::size_t>(c.section.pointOfFrame.values[j]);
    c.truthClass[j] = static_cast<int>(f.cls[p]);
    c.truthDistress[j] = f.distress[p];
  }
  c.toLane = sectionToLane(c.section, frames, c.sweep);
  return c;
}

std::vector<int> asInts(const std::vector<pave::DistressClass>& v) {
  std::vector<int> out(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) out[i] = static_cast<int>(v[i]);
  return out;
}

// ---------------------------------------------------------------------------------------------
// DBSCAN on the candidates of segmentRuts

// The candidates, rebuilt from the segmentation's per-point depths by the rule RutParams documents:
// cell means of the depth on cells of RutParams::cell from the points' least corner, their median
// over (2·smoothing + 1)² cells, a point a candidate when its cell's median exceeds the candidate
// depth used or its mean the strong depth used. Checked against RutSegmentation::candidates by the caller.
std::vector<std::uint32_t> candidatesOf(const pave::PointCloud& c, const pave::RutSegmentation& seg,
                                        const pave::RutParams& p) {
  const std::vector<float>& depth = seg.reference.depth;
  const std::size_t n = c.size();
  const double x0 = *std::min_element(c.x.begin(), c.x.end()), y0 = *std::min_element(c.y.begin(), c.y.end());
  const double x1 = *std::max_element(c.x.begin(), c.x.end()), y1 = *std::max_element(c.y.begin(), c.y.end());
  const auto nx = static_cast<std::int64_t>(std::floor((x1 - x0) / p.cell)) + 1;
  const auto ny = static_cast<std::int64_t>(std::floor((y1 - y0) / p.cell)) + 1;
  const auto cellOf = [&](std::size_t i) {
    const auto ix = std::min<std::int64_t>(static_cast<std::int64_t>((c.x[i] - x0) / p.cell), nx - 1);
    const auto iy = std::min<std::int64_t>(static_cast<std::int64_t>((c.y[i] - y0) / p.cell), ny - 1);
    return static_cast<std::size_t>(iy * nx + ix);
  };
  std::vector<float> mean(static_cast<std::size_t>(nx * ny), 0.0f);
  std::vector<std::uint32_t> count(mean.size(), 0);
  for (std::size_t i = 0; i < n; ++i) {
    mean[cellOf(i)] += depth[i];
    ++count[cellOf(i)];
  }
  for (std::size_t k = 0; k < mean.size(); ++k)
    mean[k] = count[k] ? mean[k] / static_cast<float>(count[k]) : std::numeric_limits<float>::quiet_NaN();
  const int r = p.smoothing;
  std::vector<std::uint8_t> candidate(mean.size(), 0);
  std::vector<float> window;
  for (std::int64_t iy = 0; iy < ny; ++iy)
    for (std::int64_t ix = 0; ix < nx; ++ix) {
      const auto k = static_cast<std::size_t>(iy * nx + ix);
      if (std::isnan(mean[k])) continue;
      window.clear();
      for (std::int64_t jy = std::max<std::int64_t>(iy - r, 0); jy <= std::min<std::int64_t>(iy + r, ny - 1);
           ++jy)
        for (std::int64_t jx = std::max<std::int64_t>(ix - r, 0);
             jx <= std::min<std::int64_t>(ix + r, nx - 1); ++jx) {
          const float v = mean[static_cast<std::size_t>(jy * nx + jx)];
          if (!std::isnan(v)) window.push_back(v);
        }
      const auto mid = window.begin() + static_cast<std::ptrdiff_t>(window.size() / 2);
      std::nth_element(window.begin(), mid, window.end());
      candidate[k] =
          *mid > static_cast<float>(seg.candidateDepth) || mean[k] > static_cast<float>(seg.strongDepth);
    }
  std::vector<std::uint32_t> out;
  for (std::size_t i = 0; i < n; ++i)
    if (candidate[cellOf(i)]) out.push_back(static_cast<std::uint32_t>(i));
  return out;
}

struct DbscanTiming {
  std::size_t candidates = 0;
  bool sameCandidates = false; // the rebuilt candidates are as many as segmentRuts found
  double pave = 0;             // s, pave::dbscan
  int paveClusters = 0;
  double open3d = NAN; // s, Open3D ClusterDBSCAN
  int open3dClusters = -1;
};

DbscanTiming timeDbscan(const pave::PointCloud& cloud, const pave::RutSegmentation& seg,
                        const pave::RutParams& p) {
  DbscanTiming out;
  const std::vector<std::uint32_t> idx = candidatesOf(cloud, seg, p);
  out.candidates = idx.size();
  out.sameCandidates = idx.size() == seg.candidates;
  std::vector<double> x(idx.size()), y(idx.size());
  for (std::size_t j = 0; j < idx.size(); ++j) x[j] = cloud.x[idx[j]], y[j] = cloud.y[idx[j]];
  pave::Stopwatch t;
  const pave::Clusters c = pave::dbscan(pave::PointsView{x, y, {}}, seg.dbscan);
  out.pave = t.seconds();
  out.paveClusters = c.count;
#ifdef PAVE_HAVE_OPEN3D
  open3d::geometry::PointCloud o;
  o.points_.resize(idx.size());
  for (std::size_t j = 0; j < idx.size(); ++j) o.points_[j] = Eigen::Vector3d(x[j], y[j], 0.0);
  t.restart();
  const std::vector<int> labels =
      o.ClusterDBSCAN(seg.dbscan.eps, static_cast<std::size_t>(seg.dbscan.minPts), false);
  out.open3d = t.seconds();
  out.open3dClusters = labels.empty() ? 0 : *std::max_element(labels.begin(), labels.end()) + 1;
#endif
  return out;
}

// ---------------------------------------------------------------------------------------------
// Rut depths against the truth

struct DepthErrors {
  std::vector<double> maxDepth;      // m, found − truth (measureDistresses), per true rut found as a rut
  std::vector<double> maxDepthLocal; // m, found − the deepest noise-free depth at the section's points
  int ruts = 0, missed = 0;          // true ruts in the sections (1000 points or more); not found as a rut
  std::vector<double>
      straightedge; // m, measured − true, per profile and wheel path whose true deepest point is on a rut
  std::vector<double> straightedgeElsewhere; // m, the same where it is not
};

void rutDepthErrors(const Case& c, const pave::Detection& d, DepthErrors& e, bool verbose) {
  const pave::RutSegmentation& s = d.segmentation;
  const synth::Surface& surface = c.sweep.surface;
  for (const synth::DistressTruth& t : c.sweep.distresses) {
    if (t.cls != synth::PointClass::Rut) continue;
    // A rut the section holds (a section of part of the sweep may miss one altogether).
    if (std::count(c.truthDistress.begin(), c.truthDistress.end(), t.id) < 1000) continue;
    ++e.ruts;
    std::map<int, std::size_t> votes;
    double local = 0;
    for (std::size_t j = 0; j < c.truthDistress.size(); ++j) {
      if (c.truthDistress[j] != t.id) continue;
      if (s.pointDistress[j] != 0) ++votes[s.pointDistress[j]];
      const Eigen::Vector3d q = c.toLane * c.section.cloud.world(j);
      local = std::max(local, surface.distressDepth(t.id, q.x(), q.y()));
    }
    const auto best = std::max_element(votes.begin(), votes.end(),
                                       [](const auto& a, const auto& b) { return a.second < b.second; });
    const pave::Distress* found = nullptr;
    if (best != votes.end())
      for (const pave::Distress& x : s.distresses)
        if (x.id == best->first) found = &x;
    if (!found || found->cls != pave::DistressClass::Rut) {
      ++e.missed;
      if (verbose) {
        double xLo = INFINITY, xHi = -INFINITY;
        std::size_t total = 0;
        for (std::size_t j = 0; j < c.truthDistress.size(); ++j)
          if (c.truthDistress[j] == t.id)
            ++total, xLo = std::min(xLo, c.section.cloud.x[j]), xHi = std::max(xHi, c.section.cloud.x[j]);
        std::fprintf(stderr, "\n  rut %d not found: %zu points at x %.3f … %.3f", t.id, total, xLo, xHi);
      }
      continue;
    }
    if (verbose) {
      std::size_t total = 0, labelled = 0;
      double xLo = INFINITY, xHi = -INFINITY;
      for (std::size_t j = 0; j < c.truthDistress.size(); ++j) {
        if (c.truthDistress[j] != t.id) continue;
        ++total;
        if (s.pointClass[j] == pave::DistressClass::Rut) {
          ++labelled;
        } else {
          xLo = std::min(xLo, c.section.cloud.x[j]), xHi = std::max(xHi, c.section.cloud.x[j]);
        }
      }
      std::fprintf(stderr, "\n  rut %d: %zu of %zu points labelled rut; the others at x %.3f … %.3f", t.id,
                   labelled, total, xLo, xHi);
    }
    e.maxDepth.push_back(found->maxDepth - t.maxDepth);
    e.maxDepthLocal.push_back(found->maxDepth - local);
    if (verbose)
      std::fprintf(stderr, "\n  rut %d: max depth %.2f mm, truth %.2f mm (at the section's points %.2f mm)",
                   t.id, 1e3 * found->maxDepth, 1e3 * t.maxDepth, 1e3 * local);
  }
}

// Straightedge per profile: the detection's profiles (rebuilt from the same raster and parameters)
// against the same straightedge on Surface::height at the same stations in the lane frame.
void straightedgeErrors(const Case& c, const pave::Detection& d, const pave::DetectParams& p, DepthErrors& e,
                        bool verbose) {
  pave::RasterParams raster;
  raster.cell = p.profileCell;
  const pave::Raster grid = pave::rasterize(c.section.cloud, raster);
  pave::ProfileParams pp = p.profiles;
  if (p.ruts.measure.laneAxis) pp.along = *p.ruts.measure.laneAxis;
  const std::vector<pave::TransverseProfile> lines = pave::transverseProfiles(grid.grid, pp);
  const Eigen::Vector2d along = pp.along.normalized(), across(along.y(), -along.x());
  const Eigen::Vector2d origin = pp.origin.value_or(Eigen::Vector2d(grid.grid.x0, grid.grid.y0));
  const Eigen::AlignedBox2d domain = c.sweep.surface.domain();
  for (std::size_t k = 0; k < lines.size(); ++k) {
    const pave::TransverseProfile& line = lines[k];
    pave::TransverseProfile truth = line;
    for (std::size_t i = 0; i < line.u.size(); ++i) {
      if (std::isnan(line.z[i])) continue;
      // The surface seen at the profile's resolution: its mean over the station's raster cell
      // (kSub × kSub samples). A profile cannot resolve texture finer than its cell, and a point
      // sample of it would put a stone's tip or a pit between stones into the true depth.
      constexpr int kSub = 4;
      double sum = 0;
      int inside = 0;
      for (int a = 0; a < kSub; ++a)
        for (int b = 0; b < kSub; ++b) {
          const double da = ((a + 0.5) / kSub - 0.5) * raster.cell,
                       db = ((b + 0.5) / kSub - 0.5) * raster.cell;
          const Eigen::Vector2d xy = origin + (line.position + da) * along + (line.u[i] + db) * across;
          const Eigen::Vector3d q =
              c.toLane * (c.section.cloud.origin + Eigen::Vector3d(xy.x(), xy.y(), line.z[i]));
          if (!domain.contains(q.head<2>())) continue;
          sum += c.sweep.surface.height(q.x(), q.y());
          ++inside;
        }
      truth.z[i] = inside == kSub * kSub ? sum / inside : std::numeric_limits<double>::quiet_NaN();
    }
    const pave::WheelPathRuts measured = pave::straightedgeRuts(line, p.rutDepth);
    const pave::WheelPathRuts expected = pave::straightedgeRuts(truth, p.rutDepth);
    // The detection's own numbers: the same profiles, so the same depths.
    const auto same = [](const pave::RutDepth& a, const pave::RutDepth& b) {
      return a.depth == b.depth || (!a.measured() && !b.measured());
    };
    if (k >= d.profiles.size() || d.profiles[k].position != line.position ||
        !same(d.profiles[k].straightedge.left, measured.left) ||
        !same(d.profiles[k].straightedge.right, measured.right))
      std::fprintf(stderr, " [profile %zu differs from the detection's]", k);
    const auto classAt = [&](double u) {
      const Eigen::Vector2d xy = origin + line.position * along + u * across;
      const Eigen::Vector3d q = c.toLane * (c.section.cloud.origin + Eigen::Vector3d(xy.x(), xy.y(), 0.0));
      return c.sweep.surface.sample(q.x(), q.y()).cls;
    };
    for (const auto& [m, t] :
         {std::pair{measured.left, expected.left}, std::pair{measured.right, expected.right}}) {
      if (!m.measured() || !t.measured()) continue;
      // A rut depth where the true deepest point under the straightedge is on a rut; elsewhere (a
      // pothole, a crack, a manhole's ring gap, which the sensor does not see to the bottom) apart.
      const bool onRut = classAt(t.station) == synth::PointClass::Rut;
      (onRut ? e.straightedge : e.straightedgeElsewhere).push_back(m.depth - t.depth);
      if (verbose && std::abs(m.depth - t.depth) > 0.001)
        std::fprintf(stderr,
                     "\n  profile %.2f: straightedge %.2f mm at %.3f (%s), truth %.2f mm at %.3f (%s)",
                     line.position, 1e3 * m.depth, m.station,
                     std::string(synth::className(classAt(m.station))).c_str(), 1e3 * t.depth, t.station,
                     std::string(synth::className(classAt(t.station))).c_str());
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Tallies and the table

struct Tally {
  int sections = 0;
  double precision = 0, recall = 0, f1 = 0, seconds = 0;
  std::size_t points = 0;
  void add(const pave::ClassScore& s, double t, std::size_t n) {
    ++sections;
    precision += std::isnan(s.precision) ? 0.0 : s.precision;
    recall += std::isnan(s.recall) ? 0.0 : s.recall;
    f1 += std::isnan(s.f1) ? 0.0 : s.f1;
    seconds += t;
    points += n;
  }
  Tally& operator+=(const Tally& o) {
    sections += o.sections, precision += o.precision, recall += o.recall, f1 += o.f1;
    seconds += o.seconds, points += o.points;
    return *this;
  }
  double mean(double v) const { return sections ? v / sections : NAN; }
};

double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? NAN : std::sqrt(s / static_cast<double>(v.size()));
}
double maxAbs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return v.empty() ? NAN : m;
}

// The tally of a key, empty where no section added to it (a class no section's truth has).
template <class Key> Tally tallyAt(const std::map<Key, Tally>& tallies, const Key& key) {
  const auto it = tallies.find(key);
  return it != tallies.end() ? it->second : Tally{};
}

// ---------------------------------------------------------------------------------------------
// The run: what the environment picks, the sections scored, the speed section, the report

struct Settings {
  int seeds = 0;          // 0: the speed section only
  bool verbose = false;   // every large cluster on stderr
  bool truePoses = false; // sections merged by the true poses instead of stitched
  std::vector<synth::Scenario> scenarios;
  std::vector<std::string> methods = {"pavecloud ransac-dbscan", "RANSAC plane deviation", "region growing",
                                      "region growing, PCL tutorial"};
  pave::DetectParams detect;
  pave::PlaneDeviationParams plane;
  pave::RegionGrowingParams growing, tutorial;
};

Settings settingsFromEnvironment() {
  Settings s;
  s.seeds = seedsFromEnvironment(0);
  s.verbose = std::getenv("PAVE_BENCH_VERBOSE") != nullptr;
  const char* sections = std::getenv("PAVE_BENCH_SECTIONS");
  s.truePoses = sections && std::string(sections) == "truth";
  s.scenarios = scenariosFromEnvironment();
  // PAVE_BENCH_SURFACE=plane|quadratic|…: pavecloud's reference model (default auto).
  if (const char* m = std::getenv("PAVE_BENCH_SURFACE"); m && *m) {
    for (const auto model : {pave::SurfaceModel::Auto, pave::SurfaceModel::Plane, pave::SurfaceModel::Crowned,
                             pave::SurfaceModel::CrownLine, pave::SurfaceModel::Quadratic})
      if (pave::surfaceModelName(model) == m) s.detect.ruts.reference.model = model;
  }
  s.detect.profiles.origin = Eigen::Vector2d::Zero(); // stations measured from the section's origin
  // PCL's region-growing tutorial: on the points, k = 30, 3°, smooth mode, curvature 1.0, regions of 50.
  s.tutorial.voxel = 0;
  s.tutorial.neighbours = 30;
  s.tutorial.smoothness = 3.0 * std::numbers::pi / 180.0;
  s.tutorial.smoothMode = true;
  s.tutorial.curvature = 1.0;
  s.tutorial.minRegion = 50;
  return s;
}

// Sums over the sections scored.
struct Results {
  std::map<std::pair<std::size_t, std::size_t>, Tally> tally; // (scenario, method)
  std::map<std::pair<std::size_t, int>, Tally> classTally;    // (scenario, class) of pavecloud
  DepthErrors depth;
  std::vector<DbscanTiming> dbscans;
  int partial = 0; // sections holding fewer than all the sweep's frames
};

// PAVE_BENCH_VERBOSE: the reference surface against the intact road, median depth of intact points by x.
void printReference(const Case& c, const pave::ReferenceSurface& ref) {
  std::fprintf(stderr, "\n  reference: inliers %.3f, rms %.3f mm, band %.2f mm; intact depth by x (mm):",
               ref.inlierFraction, 1e3 * ref.residualRms, 1e3 * ref.inlierThreshold);
  std::map<int, std::vector<float>> bins;
  for (std::size_t j = 0; j < c.section.cloud.size(); j += 7)
    if (c.truthClass[j] == 0)
      bins[static_cast<int>(std::floor(c.section.cloud.x[j] / 0.25))].push_back(ref.depth[j]);
  for (auto& [b, v] : bins) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    std::fprintf(stderr, " %.2f:%+.2f", 0.25 * b, 1e3 * v[v.size() / 2]);
  }
}

// PAVE_BENCH_VERBOSE: what the rut filter saw of every large cluster, kept or rejected.
void printClusters(const pave::RutSegmentation& seg) {
  for (const auto* list : {&seg.distresses, &seg.rejected})
    for (const pave::Distress& x : *list)
      if (x.points >= 1000)
        std::fprintf(stderr,
                     "\n  %-7s %7zu points at (%.2f, %.2f): along %.3f across %.3f depth %.1f mm fill %.2f "
                     "gap %.3f span %.3f bowl %.2f diameter %.3f caliper %.3f holes %.4f",
                     std::string(pave::distressClassName(x.cls)).c_str(), x.points, x.centroid.x(),
                     x.centroid.y(), x.extentAlong, x.extentAcross, 1e3 * x.maxDepth,
                     x.maxDepth > 0 ? x.meanDepth / x.maxDepth : 0.0, x.maxGap, x.sectionSpan, x.bowl,
                     x.diameter, x.caliperWidth, x.holes);
}

// pavecloud's row, its other classes, its rut depths and its DBSCAN on one section.
void scorePavecloud(const Settings& s, std::size_t si, const Case& c, Results& r) {
  const std::size_t n = c.section.cloud.size();
  const pave::Detection d = pave::detectDistresses(c.section.cloud, s.detect);
  if (d.orientation != pave::Orientation::ZUp || !d.toLevelled.isApprox(Eigen::Affine3d::Identity()))
    std::fprintf(stderr, " [the section was re-oriented: %s]", d.orientationNote.c_str());
  const pave::SegmentationScores ours =
      pave::segmentationScores(asInts(d.segmentation.pointClass), c.truthClass);
  r.tally[{si, 0}].add(ours.positive, d.segmentation.timings.total, n);
  for (const int cls : {2, 3}) {
    const auto it = std::find_if(ours.classes.begin(), ours.classes.end(),
                                 [&](const pave::ClassScore& x) { return x.cls == cls; });
    if (it != ours.classes.end() && it->truth > 0) r.classTally[{si, cls}].add(*it, 0, n);
  }
  rutDepthErrors(c, d, r.depth, s.verbose);
  straightedgeErrors(c, d, s.detect, r.depth, s.verbose);
  r.dbscans.push_back(timeDbscan(c.section.cloud, d.segmentation, s.detect.ruts));
  if (s.verbose) {
    printReference(c, d.segmentation.reference);
    printClusters(d.segmentation);
  }
  std::map<pave::DistressClass, int> kinds;
  for (const pave::Distress& x : d.segmentation.distresses) ++kinds[x.cls];
  std::fprintf(stderr, " pavecloud F1 %.3f (%d rut, %d pothole, %d crack) %.2f s;", ours.positive.f1,
               kinds[pave::DistressClass::Rut], kinds[pave::DistressClass::Pothole],
               kinds[pave::DistressClass::Crack], d.segmentation.timings.total);
}

// The baseline rows on one section.
void scoreBaselines(const Settings& s, std::size_t si, const Case& c, Results& r) {
  const std::size_t n = c.section.cloud.size();
  const pave::PlaneDeviation pd = pave::planeDeviation(c.section.cloud, s.plane);
  const pave::SegmentationScores ps = pave::segmentationScores(asInts(pd.pointClass), c.truthClass);
  r.tally[{si, 1}].add(ps.positive, pd.seconds, n);
  std::fprintf(stderr, " plane F1 %.3f %.2f s;", ps.positive.f1, pd.seconds);

  const pave::RegionGrowing rg = pave::regionGrowing(c.section.cloud, s.growing);
  const pave::SegmentationScores gs = pave::segmentationScores(asInts(rg.pointClass), c.truthClass);
  r.tally[{si, 2}].add(gs.positive, rg.timings.total, n);
  std::fprintf(stderr, " growing F1 %.3f (%d regions, road %.0f %%) %.2f s;", gs.positive.f1, rg.regions,
               rg.regions ? 100.0 * static_cast<double>(rg.regionSize[0]) / static_cast<double>(n) : 0.0,
               rg.timings.total);

  const pave::RegionGrowing pcl = pave::regionGrowing(c.section.cloud, s.tutorial);
  const pave::SegmentationScores ts = pave::segmentationScores(asInts(pcl.pointClass), c.truthClass);
  r.tally[{si, 3}].add(ts.positive, pcl.timings.total, n);
  std::fprintf(stderr, " PCL-tutorial growing F1 %.3f %.2f s;", ts.positive.f1, pcl.timings.total);
}

void scoreCase(const Settings& s, std::size_t si, int seed, Results& r) {
  const pave::Stopwatch caseStarted;
  const Case c = makeCase(s.scenarios[si], seed, s.truePoses);
  r.partial += c.frames != static_cast<int>(c.sweep.frames.size());
  std::fprintf(stderr, "%s seed %d: sweep %.1f s, stitch %.1f s, %d of %zu frames, %zu points;",
               std::string(synth::scenarioName(s.scenarios[si])).c_str(), seed, c.sweepSeconds,
               c.stitchSeconds, c.frames, c.sweep.frames.size(), c.section.cloud.size());
  scorePavecloud(s, si, c, r);
  scoreBaselines(s, si, c, r);
  std::fprintf(stderr, " case %.0f s\n", caseStarted.seconds());
}

// Speed on a section of 2 M points or more: a 4.5 m lane swept by 10 frames, merged by the true
// poses (what stitching gives when every pair registers; the time does not depend on how).
struct Speed {
  std::size_t points = 0;
  pave::RutTimings timings; // the fastest of three segmentations
  DbscanTiming dbscan;
};

Speed measureSpeed(const pave::RutParams& ruts) {
  Speed out;
  synth::FrameSweepParams sp;
  sp.seed = 1;
  sp.lane.width = 4.5;
  sp.sweep.frames = 10;
  const pave::Section section = trueSection(synth::makeFrameSweep(sp));
  out.points = section.cloud.size();
  pave::RutSegmentation seg = pave::segmentRuts(section.cloud, ruts); // warm (page faults, threads)
  for (int run = 0; run < 3; ++run) { // the fastest of three: the machine is shared
    seg = pave::segmentRuts(section.cloud, ruts);
    if (run == 0 || seg.timings.total < out.timings.total) out.timings = seg.timings;
  }
  out.dbscan = timeDbscan(section.cloud, seg, ruts);
  std::fprintf(stderr, "speed: %zu points, segmented in %.3f s\n", out.points, out.timings.total);
  return out;
}

void printSpeed(const Speed& s) {
  std::printf("\nSpeed on a %.2f M point section (a 4.5 m lane, 10 frames, merged by the true poses): "
              "segmentRuts %.3f s "
              "(reference %.3f, "
              "candidates %.3f, Eps/MinPts by silhouette %.3f, DBSCAN %.3f, measure and filter %.3f); its "
              "%zu candidates: "
              "pavecloud DBSCAN %.4f s",
              1e-6 * static_cast<double>(s.points), s.timings.total, s.timings.reference,
              s.timings.candidates, s.timings.choice, s.timings.dbscan, s.timings.measure,
              s.dbscan.candidates, s.dbscan.pave);
  if (std::isfinite(s.dbscan.open3d))
    std::printf(", Open3D ClusterDBSCAN %.4f s (%.1f×)", s.dbscan.open3d, s.dbscan.open3d / s.dbscan.pave);
  std::printf("\n");
}

// Table 3; returns each method's mean rut F1.
std::vector<double> printTable3(const Settings& s, const Results& r) {
  std::printf(
      "\nTable 3 (structured-light paper §3.3) on %s synthetic sections: 8 frames of 640 × 512 %s, seeds "
      "1..%d per scenario\n",
      s.truePoses ? "true-pose" : "stitched",
      s.truePoses ? "merged by their true poses (PAVE_BENCH_SECTIONS=truth)" : "stitched by pavecloud",
      s.seeds);
  std::printf("per-point precision P, recall R, F1 of the rut class against the rest (means over the "
              "sections); time: segmentation wall time per section (s)\n\n");
  std::printf("| %-28s |", "method");
  for (const auto scenario : s.scenarios) {
    const std::string name(synth::scenarioName(scenario));
    std::printf(" %s P | %s R | %s F1 |", name.c_str(), name.c_str(), name.c_str());
  }
  std::printf(" mean P | mean R | mean F1 | time s |\n|%s|", std::string(30, '-').c_str());
  for (std::size_t k = 0; k < 3 * s.scenarios.size() + 4; ++k) std::printf("------:|");
  std::printf("\n");
  std::vector<double> meanF1(s.methods.size());
  for (std::size_t m = 0; m < s.methods.size(); ++m) {
    Tally all;
    std::printf("| %-28s |", s.methods[m].c_str());
    for (std::size_t si = 0; si < s.scenarios.size(); ++si) {
      const Tally t = tallyAt(r.tally, {si, m});
      std::printf(" %.3f | %.3f | %.3f |", t.mean(t.precision), t.mean(t.recall), t.mean(t.f1));
      all += t;
    }
    meanF1[m] = all.mean(all.f1);
    std::printf(" %.3f | %.3f | %.3f | %.3f |\n", all.mean(all.precision), all.mean(all.recall), meanF1[m],
                all.mean(all.seconds));
  }
  return meanF1;
}

// The sections scored and their size; returns how many.
int printSections(const Settings& s, const Results& r) {
  Tally allPoints;
  for (std::size_t si = 0; si < s.scenarios.size(); ++si) allPoints += tallyAt(r.tally, {si, 0});
  std::printf("\n%d sections, %.2f M points each on average", allPoints.sections,
              1e-6 * static_cast<double>(allPoints.points) / std::max(1, allPoints.sections));
  if (r.partial)
    std::printf(" (%d sections hold fewer than all 8 frames: the largest section is scored)", r.partial);
  return allPoints.sections;
}

void printOtherClasses(const Settings& s, const Results& r) {
  std::printf(
      "\n\nOther classes of pavecloud (F1 of the class against the rest, sections where the truth has it)\n");
  for (std::size_t si = 0; si < s.scenarios.size(); ++si)
    for (const int cls : {2, 3}) {
      const Tally t = tallyAt(r.classTally, {si, cls});
      std::printf("  %-8s %-8s P %.3f  R %.3f  F1 %.3f  (%d sections)\n",
                  std::string(synth::scenarioName(s.scenarios[si])).c_str(), cls == 2 ? "pothole" : "crack",
                  t.mean(t.precision), t.mean(t.recall), t.mean(t.f1), t.sections);
    }
}

void printDepthErrors(const DepthErrors& depth, double straightedge) {
  std::printf("\nRut depths of pavecloud against the truth (mm)\n");
  std::printf("  max depth, per true rut found as a rut (%zu of %d; %d not found as a rut): RMS %.3f, max "
              "|error| %.3f "
              "(truth: synth::measureDistresses over the lane rectangle)\n",
              depth.maxDepth.size(), depth.ruts, depth.missed, 1e3 * rms(depth.maxDepth),
              1e3 * maxAbs(depth.maxDepth));
  std::printf(
      "  max depth against the deepest noise-free depth at the section's own points: RMS %.3f, max |error| "
      "%.3f\n",
      1e3 * rms(depth.maxDepthLocal), 1e3 * maxAbs(depth.maxDepthLocal));
  std::size_t within = 0;
  for (double x : depth.straightedge) within += std::abs(x) <= 0.001;
  std::printf("  straightedge (%.1f m) per profile and wheel path whose true deepest point is on a rut "
              "(%zu): RMS %.3f, max |error| %.3f, within 1 mm: %zu "
              "(%.1f %%)\n",
              straightedge, depth.straightedge.size(), 1e3 * rms(depth.straightedge),
              1e3 * maxAbs(depth.straightedge), within,
              depth.straightedge.empty()
                  ? 0.0
                  : 100.0 * static_cast<double>(within) / static_cast<double>(depth.straightedge.size()));
  std::printf("    (and %zu wheel paths whose true deepest point is not on a rut — pothole, crack, a "
              "manhole's ring gap: RMS "
              "%.3f, max |error| %.3f; left out)\n",
              depth.straightedgeElsewhere.size(), 1e3 * rms(depth.straightedgeElsewhere),
              1e3 * maxAbs(depth.straightedgeElsewhere));
}

// DBSCAN over every section: total seconds of each implementation.
struct DbscanTotals {
  double pave = 0, open3d = 0; // s
  std::size_t timed = 0;       // sections Open3D ran on
};

DbscanTotals printDbscans(const std::vector<DbscanTiming>& dbscans) {
  std::printf("\nDBSCAN on the same candidates (s per section)\n");
  DbscanTotals out;
  std::size_t cand = 0, same = 0, agree = 0;
  for (const DbscanTiming& t : dbscans) {
    cand += t.candidates;
    same += t.sameCandidates;
    out.pave += t.pave;
    if (std::isfinite(t.open3d))
      out.open3d += t.open3d, ++out.timed, agree += t.open3dClusters == t.paveClusters;
  }
  const double k = static_cast<double>(std::max<std::size_t>(1, dbscans.size()));
  std::printf("  candidates %.0f on average (%zu of %zu sections rebuilt exactly); pavecloud %.4f s",
              static_cast<double>(cand) / k, same, dbscans.size(), out.pave / k);
  if (out.timed)
    std::printf(", Open3D ClusterDBSCAN %.4f s (%.1f× slower; same cluster count in %zu of %zu)",
                out.open3d / static_cast<double>(out.timed), out.open3d / std::max(out.pave, 1e-12), agree,
                out.timed);
  else
    std::printf(" (built without Open3D: install libopen3d-dev and reconfigure for ClusterDBSCAN)");
  std::printf("\n");
  return out;
}

// Issue 5's acceptance, reported, not assumed.
void printAcceptance(const std::vector<double>& meanF1, const DepthErrors& depth, const Speed& speed,
                     const DbscanTotals& dbscan) {
  const double margin = meanF1[0] - std::max({meanF1[1], meanF1[2], meanF1[3]});
  std::printf(
      "\nacceptance (issue 5): mean rut F1 ≥ 0.93: %s (%.3f); ≥ 0.10 above every baseline row: %s (%+.3f); "
      "max depth RMS ≤ 1 mm: %s (%.3f mm); straightedge within 1 mm: %s (max %.3f mm); a %.2f M point "
      "section segmented in %.3f s < 0.5 s: %s; DBSCAN ≥ 10× faster than Open3D: %s\n",
      meanF1[0] >= 0.93 ? "yes" : "NO", meanF1[0], margin >= 0.10 ? "yes" : "NO", margin,
      rms(depth.maxDepth) <= 0.001 && depth.missed == 0 ? "yes" : "NO", 1e3 * rms(depth.maxDepth),
      maxAbs(depth.straightedge) <= 0.001 ? "yes" : "NO", 1e3 * maxAbs(depth.straightedge),
      1e-6 * static_cast<double>(speed.points), speed.timings.total,
      speed.points >= 2000000 && speed.timings.total < 0.5 ? "yes" : "NO",
      dbscan.timed && dbscan.open3d >= 10 * dbscan.pave ? "yes"
      : dbscan.timed                                    ? "NO"
                                                        : "not measured");
}

int run() {
  const Settings s = settingsFromEnvironment();
  Results r;
  const pave::Stopwatch started;
  for (std::size_t si = 0; si < s.scenarios.size(); ++si)
    for (int seed = 1; seed <= s.seeds; ++seed) scoreCase(s, si, seed, r);
  const Speed speed = measureSpeed(s.detect.ruts);
  if (s.seeds == 0) { // PAVE_BENCH_SEEDS=0: the speed section alone
    printSpeed(speed);
    return 0;
  }
  const std::vector<double> meanF1 = printTable3(s, r);
  const int sections = printSections(s, r);
  printOtherClasses(s, r);
  printDepthErrors(r.depth, s.detect.rutDepth.straightedge);
  const DbscanTotals dbscan = printDbscans(r.dbscans);
  printSpeed(speed);
  printAcceptance(meanF1, r.depth, speed, dbscan);
  std::printf("(total %.0f s, %.0f s per section including the sweep and stitching)\n", started.seconds(),
              started.seconds() / std::max(1, sections));
  return 0;
}

} // namespace

int main() { return bench::mainOf("pavecloud-bench-segment", run); }
