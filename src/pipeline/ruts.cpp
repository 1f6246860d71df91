// Rut segmentation (structured-light paper §2.3), what `pavecloud detect --method ransac-dbscan`
// runs: the reference surface (RANSAC, then the intact surface), the depth raster and its noise, the
// candidates deeper than the noise allows, DBSCAN with Eps and MinPts by the silhouette (§2.3.2),
// every cluster measured and classed (measure.hpp), the points labelled.
#include "clusters.hpp"
#include "pave/pipeline.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <string>

namespace pave {

namespace {

[[noreturn]] void fail(const std::string& message) { throw Error("ruts", {}, {}, message); }

void check(const PointCloud& cloud, const RutParams& p) {
  if (!(p.cell > 0) || !std::isfinite(p.cell)) fail("cell must be positive");
  if (p.smoothing < 0 || p.smoothing > 16) fail("smoothing must be between 0 and 16 cells");
  if (!(p.strongDepth >= 0)) fail("strongDepth must be non-negative");
  if (!(p.candidateSigmas >= 0) || !(p.strongSigmas >= 0)) fail("the noise multiples must be non-negative");
  if (p.dbscanSample < 2) fail("dbscanSample must be at least 2");
  if (p.fallbackMinPts < 1) fail("fallbackMinPts must be at least 1");
  const MeasureParams& m = p.measure;
  if (m.laneAxis && (!(m.laneAxis->norm() > 0) || !m.laneAxis->allFinite()))
    fail("laneAxis must be a non-zero direction");
  if (!(m.rut.continuityBin > 0)) fail("rut.continuityBin must be positive");
  if (!(m.outlineTolerance >= 0)) fail("outlineTolerance must be non-negative");
  if (!(m.buffer > 0) || m.maxBufferPoints < 3)
    fail("the rim buffer must be positive, with 3 points or more");
  if (cloud.y.size() != cloud.size() || cloud.z.size() != cloud.size())
    fail("x, y and z have different lengths");
  if (cloud.size() >= std::numeric_limits<std::uint32_t>::max()) fail("more points than 32-bit indices hold");
}

// The candidates (§2.3.1) in input order, with their x, y: what DBSCAN clusters.
struct Candidates {
  std::vector<std::uint8_t> is;     // per point
  std::vector<std::uint32_t> index; // point indices, ascending
  std::vector<double> x, y;         // m
};

// Counted per block, then written from each block's offset (in input order, whatever the threads).
Candidates gatherCandidates(const PointsView& points, std::vector<std::uint8_t> isCandidate) {
  const std::size_t n = points.size();
  constexpr std::size_t kBlock = 65536;
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<std::size_t> offset(blocks + 1, 0);
  tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
    for (std::size_t i = b * kBlock; i < std::min(n, (b + 1) * kBlock); ++i) offset[b + 1] += isCandidate[i];
  });
  for (std::size_t b = 0; b < blocks; ++b) offset[b + 1] += offset[b];
  const std::size_t nc = offset[blocks];
  Candidates c{.is = std::move(isCandidate), .index = std::vector<std::uint32_t>(nc), .x = {}, .y = {}};
  c.x.resize(nc), c.y.resize(nc);
  tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
    std::size_t j = offset[b];
    for (std::size_t i = b * kBlock; i < std::min(n, (b + 1) * kBlock); ++i)
      if (c.is[i]) {
        c.index[j] = static_cast<std::uint32_t>(i);
        c.x[j] = points.x[i];
        c.y[j] = points.y[i];
        ++j;
      }
  });
  return c;
}

// Eps and MinPts (§2.3.2): given, or the best silhouette on a seeded sample of the candidates, else
// the density-based Eps of the sample with the fallback MinPts; a sample's Eps scaled to all of them.
void chooseDbscan(const Candidates& c, const RutParams& params, RutSegmentation& out) {
  if (params.dbscan) {
    out.dbscan = *params.dbscan;
    return;
  }
  const std::size_t nc = c.index.size();
  // A seeded sample without replacement, in input order.
  std::vector<std::uint32_t> pick(nc);
  std::iota(pick.begin(), pick.end(), 0u);
  const std::size_t m = std::min(params.dbscanSample, nc);
  if (m < nc) {
    std::mt19937_64 rng(params.seed);
    for (std::size_t j = 0; j < m; ++j) std::swap(pick[j], pick[j + rng() % (nc - j)]);
    pick.resize(m);
    std::sort(pick.begin(), pick.end());
  }
  std::vector<double> sx(m), sy(m);
  for (std::size_t j = 0; j < m; ++j) sx[j] = c.x[pick[j]], sy[j] = c.y[pick[j]];
  const PointsView sample{sx, sy, {}};
  // The sample is the candidates at m / nc of their density: the same expected neighbour count
  // at Eps·√(m / nc) on all of them.
  const double scale = std::sqrt(static_cast<double>(m) / static_cast<double>(nc));
  out.dbscanChoice = chooseDbscanParams(sample, params.dbscanSearch);
  if (out.dbscanChoice.found()) {
    out.dbscan = {out.dbscanChoice.best.eps * scale, out.dbscanChoice.best.minPts};
    out.silhouette = out.dbscanChoice.silhouette;
  } else {
    const EpsSuggestion e = suggestEps(sample, EpsParams{.minPts = params.fallbackMinPts});
    out.dbscan = {e.densityEps * scale, params.fallbackMinPts};
  }
}

} // namespace

std::vector<std::uint8_t> depthCandidates(const DepthRaster& raster, double candidateDepth,
                                          double strongDepth) {
  const std::size_t n = raster.cellOf.size();
  std::vector<std::uint8_t> out(n, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 8192), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const std::uint32_t k = raster.cellOf[i];
      if (k != DepthRaster::kNoCell && (raster.filtered[k] > candidateDepth || raster.mean[k] > strongDepth))
        out[i] = 1;
    }
  });
  return out;
}

RutSegmentation segmentRuts(const PointCloud& cloud, const RutParams& params) {
  const Stopwatch started;
  check(cloud, params);
  const PointsView points = pointsView(cloud);
  const std::size_t n = points.size();
  RutSegmentation out;
  out.pointClass.assign(n, DistressClass::Intact);
  out.pointDistress.assign(n, 0);

  // 1. Reference surface and depths (§2.3.1).
  Stopwatch t;
  // A cell of 2 point spacings at least: a sparser scan (a phone's LiDAR at 5–10 mm) on a finer
  // raster leaves most cells empty, and a footprint of a few occupied cells has a fraction of its area.
  out.spacing = cloudStats(cloud).spacing;
  const double cell = std::max(params.cell, 2 * out.spacing);
  ReferenceParams reference = params.reference;
  if (reference.intact && !(reference.intact->cell > 0)) reference.intact->cell = cell;
  out.reference = fitReferenceSurface(points, reference);
  out.timings.reference = t.seconds();

  // Candidates: deeper than the candidate depth on the filtered raster (or deep in their own cell),
  // both set from the intact surface's own noise.
  t.restart();
  const DepthRaster grid =
      depthRaster(points, out.reference.depth, {},
                  {.cell = cell, .filterRadius = params.smoothing, .along = params.measure.laneAxis});
  out.noise = estimateNoise(points, out.reference.depth, grid, out.reference.cellBand);
  out.candidateDepth =
      std::max(params.reference.candidateDepth, params.candidateSigmas * out.noise.cellSigma);
  out.strongDepth = std::max(params.strongDepth, params.strongSigmas * out.noise.meanSigma);
  // The thresholds in float, the raster's depths' own precision (what this path has always compared).
  const Candidates candidates =
      gatherCandidates(points, depthCandidates(grid, static_cast<float>(out.candidateDepth),
                                               static_cast<float>(out.strongDepth)));
  out.candidates = candidates.index.size();
  out.timings.candidates = t.seconds();

  // 2. DBSCAN on the candidates' footprint (§2.3.2).
  t.restart();
  Clusters clusters;
  if (out.candidates > 0) {
    chooseDbscan(candidates, params, out);
    out.timings.choice = t.seconds();
    t.restart();
    if (std::isfinite(out.dbscan.eps) && out.dbscan.eps > 0)
      clusters = dbscan(PointsView{candidates.x, candidates.y, {}}, out.dbscan);
    else
      clusters.labels.assign(out.candidates, kNoise);
  }
  out.clusters = clusters.count;
  out.timings.dbscan = t.seconds();

  // 3–4. Measure, class and label (measure.hpp).
  t.restart();
  const DistressScene scene{
      .points = points,
      .depth = out.reference.depth,
      .raster = &grid,
      .candidate = candidates.is,
      .candidateDepth = out.candidateDepth,
      .strongDepth = out.strongDepth,
      .slopeNoise = intactSlopeNoise(grid, out.reference.cellBand),
      .extentDepth = std::max(params.reference.candidateDepth, params.extentSigmas * out.noise.cellSigma)};
  detail::measureClusters(scene, candidates.index, clusters.labels, clusters.count, params.measure, out);
  out.timings.measure = t.seconds();
  out.timings.total = started.seconds();
  return out;
}

} // namespace pave
