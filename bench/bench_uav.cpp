// The UAV method (issue 6) against the truth of synthetic SfM road clouds (pave::synth::makeRoad: a
// 30 m two-lane road at 7–9 % grade and 3 % superelevation, kerbs, a sidewalk and wall, a verge with
// shrubs, trees and poles, σ 3 mm noise, 30 % density variation, potholes, ruts and cracks).
//
// Rows: seeds 1..N (N = 10, or PAVE_BENCH_SEEDS) at 10 mm spacing; one 60 m road at 5 mm (≥ 20 M
// points; PAVE_BENCH_LARGE=0 leaves it out) resampled to 10, 15 and 20 mm by the voxel grid (the
// paper's density study, §3.1, Tables 5–6); a cloud of 1.67 M points (the paper's 20 mm cloud) timed.
// PAVE_BENCH_RULE=cdf runs the paper's verticality-CDF candidates instead of the depth rule.
//
// Scores against the truth (per-point classes and distress ids of makeRoad, DistressTruth):
//   road F1      per point, road (class ≥ 0) against not road (−1)
//   found        true distresses deeper than 10 mm and wider than 0.1 m with a detected distress
//                whose points are mostly theirs
//   class        of every true distress found, the share found with its own class
//   RMSE (eq. 4) max depth; length of ruts, diameter of potholes; perimeter of potholes
// Time: wall time of detectByVerticality (TBB on every core), excluding making the cloud. Peak
// memory: getrusage's ru_maxrss of the whole run. DBSCAN on the same candidates by pavecloud and by
// Open3D 0.16's ClusterDBSCAN (same Eps and MinPts on (x, y, 0)), where Open3D is installed.
//
// Built as its own executable with a plain main(): the table is the result, not a counter.
#include "bench_common.hpp"
#include "pave/cluster.hpp"
#include "pave/eval.hpp"
#include "pave/pipeline.hpp"
#include "pave/synth.hpp"

#ifdef PAVE_HAVE_OPEN3D
#include <open3d/geometry/PointCloud.h>
#endif

#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

namespace {

namespace synth = pave::synth;

bool envFlag(const char* name, bool fallback) {
  const char* s = std::getenv(name);
  return s && *s ? std::string(s) != "0" : fallback;
}

pave::PointCloud subset(const pave::PointCloud& c, const std::vector<std::uint32_t>& idx) {
  pave::PointCloud out;
  out.origin = c.origin;
  out.crs = c.crs;
  out.coordinateType = c.coordinateType;
  out.x.resize(idx.size());
  out.y.resize(idx.size());
  out.z.resize(idx.size());
  for (std::size_t k = 0; k < idx.size(); ++k)
    out.x[k] = c.x[idx[k]], out.y[k] = c.y[idx[k]], out.z[k] = c.z[idx[k]];
  for (const auto& a : c.attributes) {
    pave::Attribute b{a.name, a.type, std::vector<double>(idx.size())};
    for (std::size_t k = 0; k < idx.size(); ++k) b.values[k] = a.values[idx[k]];
    out.attributes.push_back(std::move(b));
  }
  return out;
}

struct Scores {
  std::size_t points = 0;
  double seconds = 0;
  double roadF1 = NAN;
  int required = 0, requiredFound = 0; // deeper than 10 mm and wider than 0.1 m
  int matched = 0, classRight = 0;     // every true distress found, and with its class
  int detected = 0, falsePositives = 0;
  std::vector<double> depthErr, lengthErr, perimeterErr; // found − truth, m
  std::vector<std::string> missed;
  double dbscanPave = NAN, dbscanOpen3d = NAN;
  std::size_t candidates = 0;
};

double rms(const std::vector<double>& v) {
  if (v.empty()) return NAN;
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}

// Road extraction per point: road (class >= 0) against not road.
double roadF1(const pave::PointCloud& cloud, const pave::RutSegmentation& seg) {
  const auto* cls = cloud.attribute("class");
  std::size_t tp = 0, fp = 0, fn = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const bool t = cls->values[i] >= 0, p = seg.pointClass[i] != pave::DistressClass::NotRoad;
    tp += t && p, fp += !t && p, fn += t && !p;
  }
  return 2.0 * double(tp) / double(2 * tp + fp + fn);
}

Scores score(const pave::PointCloud& cloud, const std::vector<synth::DistressTruth>& truth,
             const pave::UavDetection& r) {
  Scores s;
  s.points = cloud.size();
  const auto* dis = cloud.attribute("distress");
  const pave::RutSegmentation& seg = r.detection.segmentation;
  s.roadF1 = roadF1(cloud, seg);
  // Each detected distress is the true one most of its points belong to; a detected crack, the true
  // one a fifth of its points belong to (a crack 10–20 mm wide fills a fraction of the raster cells
  // its candidates come from, whose other points are the road beside it).
  std::map<int, std::map<int, std::size_t>> votes; // detected id → truth id → points
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (seg.pointDistress[i] > 0) ++votes[seg.pointDistress[i]][static_cast<int>(dis->values[i])];
  std::map<int, const pave::Distress*> foundFor; // truth id → the largest detected distress of it
  s.detected = static_cast<int>(seg.distresses.size());
  for (const pave::Distress& d : seg.distresses) {
    int best = 0;
    std::size_t most = 0;
    for (auto [id, n] : votes[d.id])
      if (id > 0 && n > most) best = id, most = n;
    const std::size_t share = d.cls == pave::DistressClass::Crack ? 5 : 2;
    if (best == 0 || most * share < d.points) {
      ++s.falsePositives;
      if (std::getenv("PAVE_BENCH_VERBOSE"))
        std::printf("    false positive %-7s depth %5.1f mm  area %6.4f m2  at %.2f, %.2f (local)\n",
                    std::string(pave::distressClassName(d.cls)).c_str(), 1e3 * d.maxDepth, d.area,
                    d.centroid.x(), d.centroid.y());
      continue;
    }
    if (!foundFor.count(best) || foundFor[best]->points < d.points) foundFor[best] = &d;
  }
  for (const synth::DistressTruth& t : truth) {
    const bool required = t.maxDepth > 0.01 && t.width > 0.1;
    s.required += required;
    const auto it = foundFor.find(t.id);
    if (it == foundFor.end()) {
      if (required) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "%s %d (%.0f mm deep, %.2f m wide)",
                      std::string(synth::className(t.cls)).c_str(), t.id, 1e3 * t.maxDepth, t.width);
        s.missed.push_back(buf);
      }
      continue;
    }
    const pave::Distress& d = *it->second;
    s.requiredFound += required;
    ++s.matched;
    s.classRight += static_cast<int>(d.cls) == static_cast<int>(t.cls);
    if (std::getenv("PAVE_BENCH_VERBOSE"))
      std::printf(
          "    %-7s %3d -> %-7s depth %5.1f/%5.1f mm  len %5.3f/%5.3f  diam %5.3f/%5.3f  perim %5.3f/%5.3f  "
          "width %5.3f/%5.3f  area %6.4f/%6.4f m2\n",
          std::string(synth::className(t.cls)).c_str(), t.id,
          std::string(pave::distressClassName(d.cls)).c_str(), 1e3 * d.maxDepth, 1e3 * t.maxDepth, d.length,
          t.length, d.diameter, t.diameter, d.perimeter, t.perimeter, d.width, t.width, d.area, t.area);
    if (!required) continue;
    s.depthErr.push_back(d.maxDepth - t.maxDepth);
    if (t.cls == synth::PointClass::Rut) s.lengthErr.push_back(d.length - t.length);
    if (t.cls == synth::PointClass::Pothole) {
      s.lengthErr.push_back(d.diameter - t.diameter);
      s.perimeterErr.push_back(d.perimeter - t.perimeter);
    }
  }
  return s;
}

void timeDbscan(const pave::PointCloud& cloud, const pave::UavDetection& r, Scores& s) {
  std::vector<double> x(r.candidates.size()), y(r.candidates.size());
  for (std::size_t k = 0; k < r.candidates.size(); ++k)
    x[k] = cloud.x[r.candidates[k]], y[k] = cloud.y[r.candidates[k]];
  s.candidates = x.size();
  pave::Stopwatch t;
  (void)pave::dbscan(pave::PointsView{x, y, {}}, r.dbscan);
  s.dbscanPave = t.seconds();
#ifdef PAVE_HAVE_OPEN3D
  open3d::geometry::PointCloud o;
  o.points_.resize(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) o.points_[k] = Eigen::Vector3d(x[k], y[k], 0.0);
  t.restart();
  (void)o.ClusterDBSCAN(r.dbscan.eps, static_cast<std::size_t>(r.dbscan.minPts), false);
  s.dbscanOpen3d = t.seconds();
#endif
}

Scores run(const pave::PointCloud& cloud, const std::vector<synth::DistressTruth>& truth,
           const pave::VerticalityParams& vp, bool verbose) {
  const pave::Stopwatch t;
  const pave::UavDetection r = pave::detectByVerticality(cloud, vp);
  const double seconds = t.seconds();
  Scores s = score(cloud, truth, r);
  s.seconds = seconds;
  s.candidates = r.candidates.size();
  if (verbose) {
    std::printf(
        "    %s; candidates %zu, DBSCAN eps %.3f minPts %d; stages: normals %.2f road %.2f candidates %.2f "
        "dbscan %.2f measure %.2f s\n",
        r.detection.orientationNote.c_str(), r.candidates.size(), r.dbscan.eps, r.dbscan.minPts,
        r.timings.normals, r.timings.road, r.timings.candidates, r.timings.dbscan, r.timings.measure);
    for (const auto& m : s.missed) std::printf("    missed %s\n", m.c_str());
  }
  return s;
}

void printRow(const char* name, const Scores& s) {
  std::printf("%-22s %10zu %7.2f %7.4f %5d/%-4d %5d/%-4d %4d %4d %8.2f %8.1f %9.1f\n", name, s.points,
              s.seconds, s.roadF1, s.requiredFound, s.required, s.classRight, s.matched, s.detected,
              s.falsePositives, 1e3 * rms(s.depthErr), 1e2 * rms(s.lengthErr), 1e2 * rms(s.perimeterErr));
}

void header() {
  std::printf("%-22s %10s %7s %7s %10s %10s %4s %4s %8s %8s %9s\n", "cloud", "points", "time s", "road F1",
              "found", "class ok", "det", "FP", "depth mm", "len cm", "perim cm");
}

void pool(Scores& all, const Scores& s) {
  all.points += s.points;
  all.seconds += s.seconds;
  all.required += s.required, all.requiredFound += s.requiredFound;
  all.matched += s.matched, all.classRight += s.classRight;
  all.detected += s.detected, all.falsePositives += s.falsePositives;
  for (double v : s.depthErr) all.depthErr.push_back(v);
  for (double v : s.lengthErr) all.lengthErr.push_back(v);
  for (double v : s.perimeterErr) all.perimeterErr.push_back(v);
}

long peakMemoryMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024; // kB on Linux
}

struct Settings {
  int seeds = 10;    // the 10 mm rows: seeds 1..seeds
  bool large = true; // the 60 m road at 5 mm and its resamplings
  bool verbose = false;
  pave::VerticalityParams vp;
};

Settings settingsFromEnvironment() {
  Settings s;
  s.seeds = bench::seedsFromEnvironment();
  s.large = envFlag("PAVE_BENCH_LARGE", true);
  s.verbose = envFlag("PAVE_BENCH_VERBOSE", false);
  if (const char* r = std::getenv("PAVE_BENCH_RULE"); r && std::string(r) == "cdf")
    s.vp.rule = pave::CandidateRule::VerticalityCdf;
  return s;
}

// One row of the table: detectByVerticality on a cloud, scored against its truth.
Scores scoreRow(const char* name, const pave::PointCloud& cloud,
                const std::vector<synth::DistressTruth>& truth, const Settings& s) {
  const Scores out = run(cloud, truth, s.vp, s.verbose);
  printRow(name, out);
  return out;
}

// The road of seed 1 (the one every row after the seeds' is made from), `length` m long at `spacing`.
synth::RoadSurvey seedOneRoad(double length, double spacing = synth::RoadParams{}.spacing) {
  synth::RoadParams rp;
  rp.seed = 1;
  rp.length = length;
  rp.spacing = spacing;
  return synth::makeRoad(rp);
}

// The 10 mm rows, seeds 1..N, and their pool.
struct SeedRows {
  Scores pooled; // road F1: the least of the seeds'
  Scores dbscan; // DBSCAN on the candidates of seed 1
};

SeedRows seedRows(const Settings& s) {
  SeedRows out;
  double f1min = 1;
  for (int seed = 1; seed <= s.seeds; ++seed) {
    synth::RoadParams rp;
    rp.seed = static_cast<std::uint64_t>(seed);
    const synth::RoadSurvey road = synth::makeRoad(rp);
    char name[32];
    std::snprintf(name, sizeof name, "10 mm seed %d", seed);
    const Scores row = scoreRow(name, road.cloud, road.distresses, s);
    pool(out.pooled, row);
    f1min = std::min(f1min, row.roadF1);
    if (seed == 1) timeDbscan(road.cloud, pave::detectByVerticality(road.cloud, s.vp), out.dbscan);
  }
  out.pooled.roadF1 = f1min;
  printRow("10 mm, all (F1: min)", out.pooled);
  return out;
}

// The 60 m road at 5 mm (≥ 20 M points), DBSCAN on its candidates, and the road resampled to 10, 15
// and 20 mm (the paper's density study, §3.1, Tables 5–6); returns the 5 mm row.
Scores largeRows(const Settings& s) {
  const synth::RoadSurvey road = seedOneRoad(60.0, 0.005);
  const Scores big = scoreRow("5 mm, 60 m", road.cloud, road.distresses, s);
  Scores dbscan;
  timeDbscan(road.cloud, pave::detectByVerticality(road.cloud, s.vp), dbscan);
  std::printf("  DBSCAN on its %zu candidates: pavecloud %.3f s", dbscan.candidates, dbscan.dbscanPave);
  if (std::isfinite(dbscan.dbscanOpen3d)) std::printf(", Open3D ClusterDBSCAN %.3f s", dbscan.dbscanOpen3d);
  std::printf("\n");
  for (double spacing : {0.01, 0.015, 0.02}) {
    const pave::PointCloud c = subset(road.cloud, pave::resampleIndices(road.cloud, spacing));
    char name[40];
    std::snprintf(name, sizeof name, "  resampled %.0f mm", 1e3 * spacing);
    scoreRow(name, c, road.distresses, s);
  }
  return big;
}

void printDbscan(const Scores& dbscan) {
  std::printf("\nDBSCAN on the %zu candidates of 10 mm seed 1: pavecloud %.4f s", dbscan.candidates,
              dbscan.dbscanPave);
  if (std::isfinite(dbscan.dbscanOpen3d))
    std::printf(", Open3D 0.16 ClusterDBSCAN %.4f s (%.0f×)", dbscan.dbscanOpen3d,
                dbscan.dbscanOpen3d / dbscan.dbscanPave);
  else
    std::printf(" (built without Open3D)");
}

// Issue 6's acceptance on the 10 mm rows and the large road (null where PAVE_BENCH_LARGE=0 left it out).
void printAcceptance(const Scores& seeds, const Scores& speed, const Scores* big, long mb) {
  Scores acc = seeds;
  if (big) pool(acc, *big);
  const auto item = [](const char* what, bool ok, const std::string& figure) {
    std::printf("  %-44s %-28s %s\n", what, figure.c_str(), ok ? "met" : "NOT MET");
  };
  char f[96];
  std::snprintf(f, sizeof f, "min %.4f", std::min(seeds.roadF1, big ? big->roadF1 : 1.0));
  item("road extraction F1 >= 0.98", std::min(seeds.roadF1, big ? big->roadF1 : 1.0) >= 0.98, f);
  std::snprintf(f, sizeof f, "%d of %d", acc.requiredFound, acc.required);
  item("every distress > 10 mm deep, > 0.1 m wide found", acc.requiredFound == acc.required, f);
  const double classShare = acc.matched ? double(acc.classRight) / acc.matched : NAN;
  std::snprintf(f, sizeof f, "%.1f %% (%d of %d)", 100 * classShare, acc.classRight, acc.matched);
  item("class right >= 90 %", classShare >= 0.9, f);
  std::snprintf(f, sizeof f, "%.2f mm (%zu)", 1e3 * rms(acc.depthErr), acc.depthErr.size());
  item("RMSE depth <= 3 mm", rms(acc.depthErr) <= 0.003, f);
  std::snprintf(f, sizeof f, "%.2f cm (%zu)", 1e2 * rms(acc.lengthErr), acc.lengthErr.size());
  item("RMSE length/diameter <= 3 cm", rms(acc.lengthErr) <= 0.03, f);
  std::snprintf(f, sizeof f, "%.2f cm (%zu)", 1e2 * rms(acc.perimeterErr), acc.perimeterErr.size());
  item("RMSE perimeter <= 5 cm", rms(acc.perimeterErr) <= 0.05, f);
  std::snprintf(f, sizeof f, "%.2f s (%zu points)", speed.seconds, speed.points);
  item("1.67 M points < 3 s", speed.seconds < 3, f);
  if (big) {
    std::snprintf(f, sizeof f, "%.2f s (%zu points)", big->seconds, big->points);
    item("24 M points < 40 s", big->seconds < 40 && big->points >= 20'000'000, f);
  }
  std::snprintf(f, sizeof f, "%ld MB", mb);
  item("peak memory < 4 GB", mb < 4096, f);
}

} // namespace

int main() {
  pave::retainFreedMemory();
  const Settings s = settingsFromEnvironment();
  std::printf(
      "pavecloud UAV method (detect --method verticality, candidates: %s) on synth::makeRoad clouds\n\n",
      std::string(pave::candidateRuleName(s.vp.rule)).c_str());
  header();
  const SeedRows seeds = seedRows(s);
  Scores speed;
  {
    // 1.67 M points (the paper's 20 mm cloud after road extraction, 26 s on its laptop).
    const synth::RoadSurvey road = seedOneRoad(13.0);
    speed = scoreRow("1.67 M class", road.cloud, road.distresses, s);
  }
  const Scores big = s.large ? largeRows(s) : Scores{};
  printDbscan(seeds.dbscan);
  const long mb = peakMemoryMb();
  std::printf("\npeak memory (ru_maxrss) %ld MB\n\nAcceptance (issue 6):\n", mb);
  printAcceptance(seeds.pooled, speed, s.large ? &big : nullptr, mb);
  return 0;
}
