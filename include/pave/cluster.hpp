// Density clustering of distress candidates: DBSCAN (Ester et al. 1996; structured-light paper
// §2.3.2 steps 2–8, UAV paper §3.3), the silhouette coefficient, and the choice of Eps and MinPts,
// either by the best silhouette over a grid of candidates (structured-light paper §2.3.2 step 1) or
// from the point density (the automatic choice the UAV paper proposes in §5).
//
// Units: metres. Frame: any; distances are Euclidean in the coordinates given, so cluster a z-up
// (levelled) cloud in 3D, or on x, y only with `PointsView::planar()` (the footprint of a rut on a
// height map). Road data are 2.5D: the density-based rules count points per m² of occupied xy area.
// Thread-safety: pure functions of their arguments, safe to call concurrently. They run in parallel
// on TBB's default arena (limit it with tbb::global_control); results do not depend on the thread
// count, and every random choice takes a seed.
#pragma once

#include "pave/core.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

namespace pave {

// The label of a point that belongs to no cluster (sklearn's -1).
inline constexpr int kNoise = -1;

// The points to cluster: views of x, y and optionally z coordinates (m), not copies. An empty z
// makes the points 2D. The viewed arrays must outlive the view.
struct PointsView {
  std::span<const double> x, y, z; // m; z empty for 2D points

  std::size_t size() const { return x.size(); }
  bool empty() const { return x.empty(); }
  int dimensions() const { return z.empty() ? 2 : 3; }
  PointsView planar() const { return {x, y, {}}; } // the same points on x, y only
};

// The local coordinates of `cloud` (x, y, z), and the columns of a column-major n×3 or n×2 matrix.
// Views of temporaries are not allowed: they would dangle.
PointsView pointsView(const PointCloud& cloud);
PointsView pointsView(const Eigen::Matrix<double, Eigen::Dynamic, 3>& points);
PointsView pointsView(const Eigen::Matrix<double, Eigen::Dynamic, 2>& points);
PointsView pointsView(PointCloud&&) = delete;
PointsView pointsView(Eigen::Matrix<double, Eigen::Dynamic, 3>&&) = delete;
PointsView pointsView(Eigen::Matrix<double, Eigen::Dynamic, 2>&&) = delete;

// How a point took part in DBSCAN.
enum class PointRole : std::uint8_t {
  Noise,  // fewer than minPts points within eps, and no core point within eps
  Border, // fewer than minPts points within eps, but within eps of a core point
  Core,   // at least minPts points (itself included) within eps
};

struct DbscanParams {
  double eps = 0.1; // m, neighbourhood radius, a point at exactly eps is a neighbour (UAV paper: 10 cm)
  // points within eps, the point itself included, that make a core point (sklearn's min_samples;
  // UAV paper: 50). The structured-light paper says "exceeds MinPts"; that is minPts + 1 here.
  int minPts = 50;
};

struct Clusters {
  // Per point: 0..count−1, or kNoise. Numbered like scikit-learn: in the input order of each
  // cluster's first core point. A border point within eps of cores of several clusters goes to the
  // lowest-numbered one, which is where sklearn's cluster-by-cluster expansion puts it (other DBSCAN
  // implementations may legitimately choose another; the core points' partition is unique).
  std::vector<int> labels;
  std::vector<PointRole> roles; // per point
  int count = 0;                // clusters
  std::size_t noise = 0;        // points labelled kNoise
  std::size_t cores = 0;        // core points

  double noiseFraction() const { return labels.empty() ? 0.0 : double(noise) / double(labels.size()); }
};

// DBSCAN on a uniform grid of cells of side eps/√d: O(n) expected for road data (bounded density),
// parallel, exact (the same core points and clusters as an O(n²) DBSCAN; distances compared as
// d² ≤ eps² in double). Throws pave::Error for eps ≤ 0 or not finite, minPts < 1,
// coordinate spans of different lengths, a coordinate that is not finite, or points spanning more
// than 2³¹ cells on an axis (12 000 km at eps = 1 cm).
Clusters dbscan(const PointsView& points, const DbscanParams& params = {});

struct SilhouetteParams {
  // Points whose coefficient is averaged: all when at most this many are clustered (then the value
  // is sklearn's silhouette_score exactly), else a seeded uniform sample of this many.
  std::size_t sampleSize = 2000;
  // Beyond sampleSize, a sampled point's mean distance to a cluster is estimated from a seeded
  // uniform sample of at most this many of that cluster's points (an unbiased estimate of the mean),
  // so the cost is O(sampleSize · clusters · clusterSample), not O(sampleSize · n).
  std::size_t clusterSample = 1000;
  std::uint64_t seed = 1;
};

struct Silhouette {
  // Mean silhouette coefficient s = (b − a) / max(a, b) over the evaluated points, in [−1, 1]
  // (a: mean distance to the own cluster's other points, b: least mean distance to another
  // cluster; s = 0 in a cluster of one). NaN when undefined: fewer than 2 clusters, or as many
  // clusters as clustered points (sklearn raises there).
  double score = std::numeric_limits<double>::quiet_NaN();
  int clusters = 0;          // distinct labels ≥ 0
  std::size_t clustered = 0; // points with a label ≥ 0
  std::size_t evaluated = 0; // points whose coefficient was averaged
  bool exact = false;        // every clustered point evaluated against every other one

  bool defined() const { return !std::isnan(score); }
};

// The silhouette of a labelling of `points` (labels.size() == points.size()). Points with a negative
// label (kNoise) are left out, as sklearn.metrics.silhouette_score(X[mask], labels[mask]) with
// mask = labels >= 0: noise is not a cluster, and counting it as one would reward or punish a
// parameter choice for its noise. Labels need not be consecutive. Throws pave::Error on a size
// mismatch.
Silhouette silhouette(const PointsView& points, std::span<const int> labels,
                      const SilhouetteParams& params = {});

struct DbscanSearchParams {
  // The grid of candidates (structured-light paper §2.3.2 step 1: "a series of reasonable Eps and
  // MinPts"). An empty eps list takes, for each minPts, suggestEps(points, minPts).densityEps times
  // each of epsFactors.
  std::vector<double> eps;                                     // m
  std::vector<int> minPts = {5, 10, 20, 50};                   // points, itself included
  std::vector<double> epsFactors = {0.5, 0.75, 1.0, 1.5, 2.0}; // of the density-based eps
  // Candidates with more noise than this are skipped: a silhouette computed on the few points that
  // survive says nothing about the data (and a tiny eps always "wins" on two tight specks).
  double maxNoiseFraction = 0.5;
  SilhouetteParams silhouette;
};

struct DbscanCandidate {
  DbscanParams params;
  double silhouette = std::numeric_limits<double>::quiet_NaN(); // NaN when skipped
  int clusters = 0;
  double noiseFraction = 0;
  bool skipped = true; // fewer than 2 clusters, or more noise than maxNoiseFraction
};

struct DbscanChoice {
  DbscanParams best; // the candidate with the highest silhouette (first on ties)
  double silhouette = std::numeric_limits<double>::quiet_NaN(); // NaN when no candidate qualified
  int clusters = 0;
  double noiseFraction = 0;
  std::vector<DbscanCandidate> table; // every candidate in the order tried: minPts major, then eps

  bool found() const { return !std::isnan(silhouette); }
};

// Runs DBSCAN for every (eps, minPts) candidate and keeps the one with the highest silhouette.
// "Nothing found" (no candidate with 2 clusters and acceptable noise) is a valid result: found() is
// false and `best` holds the first candidate.
DbscanChoice chooseDbscanParams(const PointsView& points, const DbscanSearchParams& params = {});

enum class EpsRule : std::uint8_t {
  Density,       // eps at which a core point needs coreFraction of its expected neighbours
  KDistanceKnee, // knee of the sorted minPts-th-neighbour distances (Ester et al. 1996, §4.2)
};

struct EpsParams {
  int minPts = 50; // points, itself included (UAV paper: 50)
  // UAV paper §3.3: at 2028.7 points/m², a 10 cm circle holds ≈ 64 points, and MinPts = 50 was
  // chosen, ≈ 78 % of them, to allow for uneven density and small distress.
  double coreFraction = 50.0 / 64.0;
  EpsRule rule = EpsRule::Density;
  std::size_t sampleSize = 2000; // points whose minPts-th-neighbour distance is measured (knee)
  std::uint64_t seed = 1;
};

struct EpsSuggestion {
  double eps = std::numeric_limits<double>::quiet_NaN();        // m, by the rule asked for
  double densityEps = std::numeric_limits<double>::quiet_NaN(); // m, √(minPts / (coreFraction·π·density))
  double kneeEps = std::numeric_limits<double>::quiet_NaN();    // m, knee of the k-distance curve
  double density = 0; // points per m² of occupied xy area (cells of ≈ 3 spacings)
  double spacing = 0; // m, 1/√density
};

// eps for a given minPts from the points themselves (the UAV paper's proposed automatic choice).
// NaN fields when there are fewer than minPts points. Throws pave::Error for minPts < 1.
EpsSuggestion suggestEps(const PointsView& points, const EpsParams& params = {});

// The reverse rule: MinPts for a given eps (m) at `density` points per m², at least 1.
int suggestMinPts(double density, double eps, double coreFraction = 50.0 / 64.0);

} // namespace pave
