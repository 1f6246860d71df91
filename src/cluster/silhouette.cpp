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

// The clusters' compact ids 0..k−1 (labels ≥ 0 in ascending order): per point its id (0 when
// unlabelled), each cluster's members and all the clustered points, in input order.
struct Membership {
  std::vector<std::uint32_t> cluster;
  std::vector<std::vector<std::uint32_t>> members;
  std::vector<std::uint32_t> clustered;
};

Membership membershipOf(std::span<const int> labels, const std::vector<int>& distinct,
                        std::size_t clustered) {
  const std::size_t n = labels.size();
  Membership m;
  m.cluster.assign(n, 0);
  m.members.resize(distinct.size());
  m.clustered.reserve(clustered);
  for (std::size_t i = 0; i < n; ++i) {
    if (labels[i] < 0) continue;
    const auto c = static_cast<std::uint32_t>(std::lower_bound(distinct.begin(), distinct.end(), labels[i]) -
                                              distinct.begin());
    m.cluster[i] = c;
    m.members[c].push_back(static_cast<std::uint32_t>(i));
    m.clustered.push_back(static_cast<std::uint32_t>(i));
  }
  return m;
}

// The points each cluster's mean distances are taken over, gathered contiguously: cluster c's are
// [first[c], first[c + 1]); inReference marks them per input point.
struct References {
  std::vector<std::size_t> first;
  std::vector<double> x, y, z;
  std::vector<std::uint8_t> inReference;
};

References referencesOf(const PointsView& points, std::vector<std::vector<std::uint32_t>>& members,
                        bool exact, std::size_t clusterSample, std::mt19937_64& rng) {
  const std::size_t k = members.size();
  References ref;
  ref.first.assign(k + 1, 0);
  ref.inReference.assign(points.size(), 0);
  for (std::size_t c = 0; c < k; ++c) {
    const auto reference =
        exact ? std::move(members[c]) : sampleOf(std::move(members[c]), clusterSample, rng);
    for (const auto i : reference) {
      ref.x.push_back(points.x[i]);
      ref.y.push_back(points.y[i]);
      if (points.dimensions() == 3) ref.z.push_back(points.z[i]);
      ref.inReference[i] = 1;
    }
    ref.first[c + 1] = ref.x.size();
  }
  return ref;
}

// The coefficient s of each evaluated point (Rousseeuw's a and b from the mean distances to the
// reference points of every cluster).
std::vector<double> coefficients(const PointsView& points, const std::vector<std::uint32_t>& evaluated,
                                 const std::vector<std::uint32_t>& cluster, const References& ref) {
  const std::size_t k = ref.first.size() - 1;
  const int dims = points.dimensions();
  const auto& first = ref.first;
  std::vector<double> s(evaluated.size(), 0.0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, evaluated.size(), 16), [&](const auto& range) {
    std::vector<double> mean(k);
    for (std::size_t e = range.begin(); e != range.end(); ++e) {
      const std::uint32_t i = evaluated[e];
      const double px = points.x[i], py = points.y[i], pz = dims == 3 ? points.z[i] : 0.0;
      for (std::size_t c = 0; c < k; ++c) {
        double sum = 0;
        for (std::size_t j = first[c]; j != first[c + 1]; ++j) {
          const double dx = px - ref.x[j], dy = py - ref.y[j], dz = dims == 3 ? pz - ref.z[j] : 0.0;
          sum += std::sqrt(dx * dx + dy * dy + dz * dz);
        }
        // The point's own distance (0) is in the sum when it is a reference point; not in the count.
        const std::size_t count = first[c + 1] - first[c] - (c == cluster[i] && ref.inReference[i] ? 1 : 0);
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
  return s;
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
  out.clusters = static_cast<int>(distinct.size());
  if (distinct.size() < 2 || distinct.size() >= out.clustered) return out;

  Membership m = membershipOf(labels, distinct, out.clustered);
  out.exact = out.clustered <= params.sampleSize;
  std::mt19937_64 rng(params.seed);
  const std::vector<std::uint32_t> evaluated =
      out.exact ? std::move(m.clustered) : sampleOf(std::move(m.clustered), params.sampleSize, rng);
  out.evaluated = evaluated.size();
  const References ref = referencesOf(points, m.members, out.exact, params.clusterSample, rng);
  const std::vector<double> s = coefficients(points, evaluated, m.cluster, ref);
  double sum = 0;
  for (const double v : s) sum += v;
  out.score = sum / double(s.size());
  return out;
}

} // namespace pave
