// The silhouette coefficient (Rousseeuw 1987), as sklearn.metrics.silhouette_score computes it:
// s = (b − a) / max(a, b), a the mean distance to the other points of the own cluster, b the least
// mean distance to the points of another cluster, s = 0 in a cluster of one or where a = b = 0.
//
// Beyond SilhouetteParams::sampleSize clustered points, two seeded samples keep the cost bounded:
// the points whose s is averaged (uniform, so that each cluster weighs by its size as in the exact
// mean), and for each cluster the points its mean distances are taken over (uniform, so each mean is
// unbiased; b, a minimum of estimates, is biased low by their spread, which shrinks as
// 1/√clusterSample). sklearn's own sample_size option instead computes the exact silhouette of one
// joint sample, where a small cluster may keep no point at all.
#include "pave/cluster.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <random>
#include <string>

namespace pave {

namespace {

// The first k of a seeded shuffle of `items` (partial Fisher–Yates), in ascending order.
std::vector<std::uint32_t> sampleOf(std::vector<std::uint32_t> items, std::size_t k, std::mt19937_64& rng) {
  k = std::min(k, items.size());
  for (std::size_t j = 0; j < k; ++j) std::swap(items[j], items[j + rng() % (items.size() - j)]);
  items.resize(k);
  std::sort(items.begin(), items.end());
  return items;
}

} // namespace

Silhouette silhouette(const PointsView& points, std::span<const int> labels, const SilhouetteParams& params) {
  const std::size_t n = points.size();
  if (labels.size() != n || points.y.size() != n || (!points.z.empty() && points.z.size() != n))
    throw Error("silhouette", {}, {},
                std::to_string(labels.size()) + " labels for " + std::to_string(n) + " points");
  Silhouette out;

  std::vector<int> distinct;
  for (const int l : labels)
    if (l >= 0) distinct.push_back(l);
  out.clustered = distinct.size();
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  const std::size_t k = distinct.size();
  out.clusters = static_cast<int>(k);
  if (k < 2 || k >= out.clustered) return out;

  // Members of each cluster (compact ids 0..k−1), in input order.
  std::vector<std::uint32_t> cluster(n, 0);
  std::vector<std::vector<std::uint32_t>> members(k);
  std::vector<std::uint32_t> clustered;
  clustered.reserve(out.clustered);
  for (std::size_t i = 0; i < n; ++i) {
    if (labels[i] < 0) continue;
    const auto c = static_cast<std::uint32_t>(std::lower_bound(distinct.begin(), distinct.end(), labels[i]) -
                                              distinct.begin());
    cluster[i] = c;
    members[c].push_back(static_cast<std::uint32_t>(i));
    clustered.push_back(static_cast<std::uint32_t>(i));
  }

  out.exact = out.clustered <= params.sampleSize;
  std::mt19937_64 rng(params.seed);
  const std::vector<std::uint32_t> evaluated =
      out.exact ? std::move(clustered) : sampleOf(std::move(clustered), params.sampleSize, rng);
  out.evaluated = evaluated.size();

  // Reference points of every cluster, gathered contiguously; inReference marks them.
  const int dims = points.dimensions();
  std::vector<std::size_t> first(k + 1, 0);
  std::vector<double> rx, ry, rz;
  std::vector<std::uint8_t> inReference(n, 0);
  for (std::size_t c = 0; c < k; ++c) {
    const auto reference =
        out.exact ? std::move(members[c]) : sampleOf(std::move(members[c]), params.clusterSample, rng);
    for (const auto i : reference) {
      rx.push_back(points.x[i]);
      ry.push_back(points.y[i]);
      if (dims == 3) rz.push_back(points.z[i]);
      inReference[i] = 1;
    }
    first[c + 1] = rx.size();
  }

  std::vector<double> s(evaluated.size(), 0.0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, evaluated.size(), 16), [&](const auto& range) {
    std::vector<double> mean(k);
    for (std::size_t e = range.begin(); e != range.end(); ++e) {
      const std::uint32_t i = evaluated[e];
      const double px = points.x[i], py = points.y[i], pz = dims == 3 ? points.z[i] : 0.0;
      for (std::size_t c = 0; c < k; ++c) {
        double sum = 0;
        for (std::size_t j = first[c]; j != first[c + 1]; ++j) {
          const double dx = px - rx[j], dy = py - ry[j], dz = dims == 3 ? pz - rz[j] : 0.0;
          sum += std::sqrt(dx * dx + dy * dy + dz * dz);
        }
        // The point's own distance (0) is in the sum when it is a reference point; not in the count.
        const std::size_t count = first[c + 1] - first[c] - (c == cluster[i] && inReference[i] ? 1 : 0);
        mean[c] = count > 0 ? sum / double(count) : std::numeric_limits<double>::quiet_NaN();
      }
      const double a = mean[cluster[i]];
      double b = std::numeric_limits<double>::infinity();
      for (std::size_t c = 0; c < k; ++c)
        if (c != cluster[i]) b = std::min(b, mean[c]);
      const double m = std::max(a, b);
      s[e] = std::isnan(a) || !(m > 0) ? 0.0 : (b - a) / m;
    }
  });
  double sum = 0;
  for (const double v : s) sum += v;
  out.score = sum / double(s.size());
  return out;
}

} // namespace pave
