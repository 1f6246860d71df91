// Choosing Eps and MinPts: by the silhouette over a grid of candidates (structured-light paper
// §2.3.2 step 1), or from the point density (UAV paper §3.3 and its proposal in §5).
#include "pave/cluster.hpp"

#include "cluster/cell_grid.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>

namespace pave {

namespace {

// Points per m² of occupied xy area, on cells of about three mean spacings (as pave::cloudStats):
// holes and a diagonal strip of candidates do not count as covered ground the way a bounding box
// would. Refined once with the spacing the first pass gives.
double arealDensity(const PointsView& points) {
  const std::size_t n = points.size();
  if (n == 0) return 0;
  const auto [xlo, xhi] = std::minmax_element(points.x.begin(), points.x.end());
  const auto [ylo, yhi] = std::minmax_element(points.y.begin(), points.y.end());
  const double boxArea = std::max((*xhi - *xlo) * (*yhi - *ylo), 1e-12);
  double spacing = std::sqrt(boxArea / double(n)), density = 0;
  for (int pass = 0; pass < 2; ++pass) {
    const double cell = std::max(3.0 * spacing, 1e-6);
    const detail::CellGrid grid(points.planar(), cell);
    density = double(n) / (double(grid.columns()) * grid.cell() * grid.cell());
    spacing = 1.0 / std::sqrt(density);
  }
  return density;
}

double densityEps(double density, int minPts, double coreFraction) {
  return std::sqrt(double(minPts) / (coreFraction * std::numbers::pi * density));
}

// Distance from each of a seeded sample of points to its minPts-th nearest point, itself counted
// (so a point is core at eps exactly when this is ≤ eps), searched on a grid of cells of side
// `cell`. Distances beyond 8 cells are capped there: such points are noise at any eps near `cell`.
std::vector<double> kDistances(const PointsView& points, const EpsParams& params, double cell) {
  const detail::CellGrid grid(points, cell);
  std::vector<std::uint32_t> sample(grid.size());
  for (std::size_t s = 0; s < sample.size(); ++s) sample[s] = static_cast<std::uint32_t>(s);
  std::mt19937_64 rng(params.seed);
  const std::size_t m = std::min(params.sampleSize, sample.size());
  for (std::size_t j = 0; j < m; ++j) std::swap(sample[j], sample[j + rng() % (sample.size() - j)]);
  sample.resize(m);

  const auto k = static_cast<std::size_t>(params.minPts);
  constexpr std::int64_t kMaxReach = 8;
  std::vector<double> kdist(m);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, m, 16), [&](const auto& range) {
    std::vector<double> d2;
    for (std::size_t j = range.begin(); j != range.end(); ++j) {
      const std::uint32_t s = sample[j];
      kdist[j] = double(kMaxReach) * grid.cell();
      for (std::int64_t reach = 1; reach <= kMaxReach; reach *= 2) {
        d2.clear();
        grid.forEachPointNear(s, reach, [&](std::uint32_t t) {
          const double dx = grid.xs()[s] - grid.xs()[t], dy = grid.ys()[s] - grid.ys()[t];
          const double dz = grid.dimensions() == 3 ? grid.zs()[s] - grid.zs()[t] : 0.0;
          d2.push_back(dx * dx + dy * dy + dz * dz);
        });
        if (d2.size() < k) continue;
        std::nth_element(d2.begin(), d2.begin() + std::ptrdiff_t(k - 1), d2.end());
        const double d = std::sqrt(d2[k - 1]);
        // Every point within reach · cell was seen, so a k-th distance within it is the true one.
        if (d <= double(reach) * grid.cell() || reach >= grid.maxReach()) {
          kdist[j] = std::min(d, kdist[j]);
          break;
        }
      }
    }
  });
  std::sort(kdist.begin(), kdist.end());
  return kdist;
}

// The knee of an ascending curve: the point farthest below the chord from its first to its last
// point, both axes scaled to [0, 1] (Satopää et al. 2011, "Kneedle").
double knee(const std::vector<double>& ascending) {
  const std::size_t m = ascending.size();
  if (m == 0) return std::numeric_limits<double>::quiet_NaN();
  const double lo = ascending.front(), span = ascending.back() - ascending.front();
  if (m < 3 || !(span > 0)) return lo;
  std::size_t best = 0;
  double bestGap = -1;
  for (std::size_t i = 0; i < m; ++i) {
    const double gap = double(i) / double(m - 1) - (ascending[i] - lo) / span;
    if (gap > bestGap) bestGap = gap, best = i;
  }
  return ascending[best];
}

} // namespace

int suggestMinPts(double density, double eps, double coreFraction) {
  const double expected = coreFraction * density * std::numbers::pi * eps * eps;
  return std::isfinite(expected) ? std::max(1, static_cast<int>(std::lround(expected))) : 1;
}

EpsSuggestion suggestEps(const PointsView& points, const EpsParams& params) {
  if (params.minPts < 1)
    throw Error("dbscan", {}, {}, "minPts must be at least 1, not " + std::to_string(params.minPts));
  if (!(params.coreFraction > 0))
    throw Error("dbscan", {}, {},
                "coreFraction must be positive, not " + std::to_string(params.coreFraction));
  EpsSuggestion out;
  out.density = arealDensity(points);
  if (out.density > 0) out.spacing = 1.0 / std::sqrt(out.density);
  if (points.size() < static_cast<std::size_t>(params.minPts)) return out;
  out.densityEps = densityEps(out.density, params.minPts, params.coreFraction);
  out.kneeEps = knee(kDistances(points, params, out.densityEps));
  out.eps = params.rule == EpsRule::Density ? out.densityEps : out.kneeEps;
  return out;
}

DbscanChoice chooseDbscanParams(const PointsView& points, const DbscanSearchParams& params) {
  std::vector<DbscanParams> candidates;
  const double density = params.eps.empty() ? arealDensity(points) : 0.0;
  for (const int minPts : params.minPts) {
    if (params.eps.empty()) {
      if (!(density > 0)) break;
      for (const double f : params.epsFactors)
        candidates.push_back({f * densityEps(density, minPts, EpsParams{}.coreFraction), minPts});
    } else {
      for (const double eps : params.eps) candidates.push_back({eps, minPts});
    }
  }

  DbscanChoice out;
  if (!candidates.empty()) out.best = candidates.front();
  for (const auto& candidate : candidates) {
    DbscanCandidate row;
    row.params = candidate;
    const Clusters clusters = dbscan(points, candidate);
    row.clusters = clusters.count;
    row.noiseFraction = clusters.noiseFraction();
    if (row.clusters >= 2 && row.noiseFraction <= params.maxNoiseFraction) {
      row.silhouette = silhouette(points, clusters.labels, params.silhouette).score;
      row.skipped = std::isnan(row.silhouette);
    }
    if (!row.skipped && !(row.silhouette <= out.silhouette)) {
      out.best = row.params;
      out.silhouette = row.silhouette;
      out.clusters = row.clusters;
      out.noiseFraction = row.noiseFraction;
    }
    out.table.push_back(row);
  }
  return out;
}

} // namespace pave
