// Transverse profiles and rut depth.
//
// Straightedge. Resting on the profile, a straightedge of length L lies along a chord between two
// samples i < j, u_j − u_i ≤ L, with no sample above it between them; at a sample k between them it
// stands chord(u_k) − z_k above the profile. So the depth at k is H(k) − z_k, H(k) the highest such
// chord over k, and leaving out "no sample above" does not change H: a sample above a chord makes a
// shorter, higher one over k. The highest chord over k can be taken from some i to right(i), the
// sample within reach of greatest slope from i: had a highest chord (i, j) a right(i) short of k,
// the chord (right(i), j) would pass higher over k. So H is the upper envelope of one segment per
// sample. right(i) comes from blocks of samples spanning less than L: within i's block it is the
// tangent from i to the hull of the samples after it (Andrew's monotone chain run right to left,
// amortised O(1)); beyond, the tangent to the hull of a growing prefix of what follows (binary
// search, O(log n)). The envelope is a Li Chao tree on sample indices, O(log² n) a segment: in all
// O(n log² n), exact up to rounding.
//
// Wire. The upper hull of all samples by the monotone chain, O(n).
#include "pave/measure.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <map>
#include <string>
#include <utility>

namespace pave {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Error rutError(const std::string& message) { return Error("rut depth", {}, {}, message); }

// The samples of a profile, missing ones dropped.
struct Samples {
  std::vector<double> u, z;
  std::size_t size() const { return u.size(); }
  // > 0 when sample c lies above the line through samples a and b (a before b), 0 on it.
  double above(std::size_t a, std::size_t b, std::size_t c) const {
    return (u[b] - u[a]) * (z[c] - z[a]) - (z[b] - z[a]) * (u[c] - u[a]);
  }
  // Height at sample k of the chord through samples a and b.
  double chord(std::size_t a, std::size_t b, std::size_t k) const {
    return z[a] + (z[b] - z[a]) * (u[k] - u[a]) / (u[b] - u[a]);
  }
};

Samples samplesOf(const TransverseProfile& p) {
  if (p.u.size() != p.z.size())
    throw rutError("profile has " + std::to_string(p.u.size()) + " stations and " +
                   std::to_string(p.z.size()) + " heights");
  Samples s;
  for (std::size_t i = 0; i < p.u.size(); ++i) {
    if (!std::isfinite(p.u[i])) throw rutError("station " + std::to_string(i) + " is not finite");
    if (i > 0 && !(p.u[i] > p.u[i - 1]))
      throw rutError("stations are not strictly increasing at station " + std::to_string(i));
    if (std::isinf(p.z[i])) throw rutError("height at station " + std::to_string(i) + " is infinite");
    if (std::isnan(p.z[i])) continue;
    s.u.push_back(p.u[i]);
    s.z.push_back(p.z[i]);
  }
  return s;
}

struct WheelPaths {
  StationRange left, right;
};

WheelPaths wheelPathsOf(const Samples& s, const RutDepthParams& params) {
  for (const auto& r : {params.left, params.right})
    if (r && !(std::isfinite(r->begin) && std::isfinite(r->end) && r->begin <= r->end))
      throw rutError("a wheel path must have finite stations with begin ≤ end");
  WheelPaths w;
  if (s.size() > 0) {
    const double mid = 0.5 * (s.u.front() + s.u.back());
    w = {{s.u.front(), mid}, {mid, s.u.back()}};
  }
  return {params.left.value_or(w.left), params.right.value_or(w.right)};
}

// Depth below the straightedge or wire at every sample, with the samples it rests on there.
struct DepthProfile {
  std::vector<double> depth;                                 // m
  std::vector<std::pair<std::size_t, std::size_t>> supports; // sample indices
};

RutDepth deepest(const Samples& s, const DepthProfile& d, const StationRange& path) {
  RutDepth best;
  for (std::size_t k = 0; k < s.size(); ++k) {
    if (s.u[k] < path.begin || s.u[k] > path.end || d.depth[k] <= best.depth) continue;
    best = {d.depth[k], s.u[k], s.u[d.supports[k].first], s.u[d.supports[k].second]};
  }
  return best;
}

WheelPathRuts rutsOf(const Samples& s, const DepthProfile& d, const WheelPaths& w) {
  return {deepest(s, d, w.left), deepest(s, d, w.right)};
}

// For each sample i, the sample j after it within reach (u_j − u_i ≤ L, no gap wider than maxGap
// between) of greatest slope from i, the farthest of equal slopes: a straightedge with its left end
// on i laid down onto the profile. i itself when nothing is within reach.
std::vector<std::size_t> rightSupports(const Samples& s, double L, double maxGap) {
  const std::size_t n = s.size();
  std::vector<std::size_t> right(n), hull;
  for (std::size_t i = 0; i < n; ++i) right[i] = i;
  for (std::size_t pieceBegin = 0, pieceEnd = 0; pieceBegin < n; pieceBegin = pieceEnd) {
    pieceEnd = pieceBegin + 1;
    while (pieceEnd < n && s.u[pieceEnd] - s.u[pieceEnd - 1] <= maxGap) ++pieceEnd;
    for (std::size_t block = pieceBegin, next = pieceBegin; block < pieceEnd; block = next) {
      // A block spans less than L, so all of it after i is within reach of i.
      next = block + 1;
      while (next < pieceEnd && s.u[next] - s.u[block] < L) ++next;
      hull.clear();
      for (std::size_t i = next; i-- > block;) {
        while (hull.size() >= 2 && s.above(i, hull.back(), hull[hull.size() - 2]) >= 0) hull.pop_back();
        if (!hull.empty()) right[i] = hull.back();
        hull.push_back(i);
      }
      // Beyond the block, reach grows with i over a prefix of what follows.
      hull.clear();
      std::size_t added = next;
      for (std::size_t i = block; i < next; ++i) {
        for (; added < pieceEnd && s.u[added] - s.u[i] <= L; ++added) {
          while (hull.size() >= 2 && s.above(hull[hull.size() - 2], hull.back(), added) >= 0) hull.pop_back();
          hull.push_back(added);
        }
        if (hull.empty()) continue;
        // The tangent from i: the first vertex after which the hull falls below the line from i.
        std::size_t lo = 0, hi = hull.size() - 1;
        while (lo < hi) {
          const std::size_t mid = (lo + hi) / 2;
          if (s.above(i, hull[mid], hull[mid + 1]) >= 0)
            lo = mid + 1;
          else
            hi = mid;
        }
        if (right[i] == i || s.above(i, right[i], hull[lo]) >= 0) right[i] = hull[lo];
      }
    }
  }
  return right;
}

// The upper envelope of the straightedge segments (i, right(i)) over the samples between their
// ends: a Li Chao tree on sample indices. Two segments cross at most once, as u grows with the index.
class Envelope {
public:
  Envelope(const Samples& s, const std::vector<std::size_t>& right)
      : s_(s), right_(right), node_(4 * std::max<std::size_t>(s.size(), 1), kNone) {}

  void add(std::size_t line) {
    if (right_[line] > line + 1) insert(1, 0, s_.size() - 1, line + 1, right_[line] - 1, line);
  }

  // The segment highest over sample k, or kNone.
  std::size_t highest(std::size_t k) const {
    std::size_t best = kNone;
    for (std::size_t at = 1, lo = 0, hi = s_.size() - 1;;) {
      const std::size_t line = node_[at];
      if (line != kNone && (best == kNone || value(line, k) > value(best, k))) best = line;
      if (lo == hi) return best;
      const std::size_t mid = (lo + hi) / 2;
      if (k <= mid)
        at = 2 * at, hi = mid;
      else
        at = 2 * at + 1, lo = mid + 1;
    }
  }

  double value(std::size_t line, std::size_t k) const { return s_.chord(line, right_[line], k); }

  static constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();

private:
  void insert(std::size_t at, std::size_t lo, std::size_t hi, std::size_t from, std::size_t to,
              std::size_t line) {
    if (to < lo || hi < from) return;
    if (from <= lo && hi <= to) return place(at, lo, hi, line);
    const std::size_t mid = (lo + hi) / 2;
    insert(2 * at, lo, mid, from, to, line);
    insert(2 * at + 1, mid + 1, hi, from, to, line);
  }

  // Keeps the line higher at the middle of the node, and sends the other down the side where it may
  // still be higher.
  void place(std::size_t at, std::size_t lo, std::size_t hi, std::size_t line) {
    for (;;) {
      std::size_t& kept = node_[at];
      if (kept == kNone) {
        kept = line;
        return;
      }
      const std::size_t mid = (lo + hi) / 2;
      if (value(line, mid) > value(kept, mid)) std::swap(kept, line);
      if (lo == hi) return;
      if (value(line, lo) > value(kept, lo))
        at = 2 * at, hi = mid;
      else if (value(line, hi) > value(kept, hi))
        at = 2 * at + 1, lo = mid + 1;
      else
        return;
    }
  }

  const Samples& s_;
  const std::vector<std::size_t>& right_;
  std::vector<std::size_t> node_;
};

DepthProfile straightedgeDepths(const Samples& s, double L, double maxGap) {
  const std::vector<std::size_t> right = rightSupports(s, L, maxGap);
  Envelope envelope(s, right);
  for (std::size_t i = 0; i < s.size(); ++i) envelope.add(i);
  DepthProfile d{std::vector<double>(s.size(), 0.0), {}};
  d.supports.resize(s.size());
  for (std::size_t k = 0; k < s.size(); ++k) {
    d.supports[k] = {k, k};
    const std::size_t line = envelope.highest(k);
    if (line == Envelope::kNone) continue;
    const double depth = envelope.value(line, k) - s.z[k];
    if (depth > 0) d.depth[k] = depth, d.supports[k] = {line, right[line]};
  }
  return d;
}

void checkParams(const RutDepthParams& params) {
  if (!(params.straightedge > 0) || !std::isfinite(params.straightedge))
    throw rutError("straightedge length must be positive, not " + std::to_string(params.straightedge));
  if (!(params.maxGap >= 0))
    throw rutError("maxGap must be at least 0, not " + std::to_string(params.maxGap));
}

} // namespace

std::vector<TransverseProfile> transverseProfiles(const HeightGrid& grid, const ProfileParams& params) {
  const double norm = params.along.norm();
  if (!(norm > 0) || !std::isfinite(norm)) throw Error("profile", {}, {}, "lane direction must be non-zero");
  if (!(params.spacing > 0) || !std::isfinite(params.spacing))
    throw Error("profile", {}, {}, "spacing must be positive, not " + std::to_string(params.spacing));
  if (!(params.step >= 0) || !std::isfinite(params.step) || !(params.band >= 0) ||
      !std::isfinite(params.band))
    throw Error("profile", {}, {}, "step and band must be at least 0");
  if (grid.rows < 2 || grid.cols < 2) return {}; // bilinear needs a square of cell centres
  const Eigen::Vector2d along = params.along / norm, across(along.y(), -along.x());
  const Eigen::Vector2d origin = params.origin.value_or(Eigen::Vector2d(grid.x0, grid.y0));
  const double step = params.step > 0 ? params.step : grid.cell;
  if (!(step > 0)) throw Error("profile", {}, {}, "grid cell must be positive");

  // The square of cell centres, where interpolation is defined, in the lane frame.
  constexpr double inf = std::numeric_limits<double>::infinity();
  double pMin = inf, pMax = -inf, qMin = inf, qMax = -inf;
  for (int r : {0, grid.rows - 1})
    for (int c : {0, grid.cols - 1}) {
      const Eigen::Vector2d d = grid.cellCentre(r, c) - origin;
      pMin = std::min(pMin, d.dot(along)), pMax = std::max(pMax, d.dot(along));
      qMin = std::min(qMin, d.dot(across)), qMax = std::max(qMax, d.dot(across));
    }
  const double firstProfile = std::ceil(pMin / params.spacing), firstStation = std::ceil(qMin / step);
  const double profiles = std::floor(pMax / params.spacing) - firstProfile + 1;
  const double stations = std::floor(qMax / step) - firstStation + 1;
  const double bandLines = params.band > 0 ? std::floor(params.band / step) + 1 : 1;
  if (profiles < 1 || stations < 1) return {};
  if (profiles * stations * bandLines > 1e9)
    throw Error("profile", {}, {}, "more than 10⁹ samples: widen the spacing or the step");
  const int lines = static_cast<int>(bandLines);

  std::vector<TransverseProfile> out(static_cast<std::size_t>(profiles));
  tbb::parallel_for(std::size_t{0}, out.size(), [&](std::size_t k) {
    const double position = (firstProfile + static_cast<double>(k)) * params.spacing;
    std::vector<double> z(static_cast<std::size_t>(stations), kNaN);
    for (std::size_t j = 0; j < z.size(); ++j) {
      const double u = (firstStation + static_cast<double>(j)) * step;
      // The whole band or nothing: a part of it would be off the centre line, and on a grade so
      // off the profile's height.
      double sum = 0, h = 0;
      int b = 0;
      for (; b < lines; ++b) {
        const Eigen::Vector2d xy = origin + (position + (b - 0.5 * (lines - 1)) * step) * along + u * across;
        if (!grid.bilinear(xy.x(), xy.y(), h)) break;
        sum += h;
      }
      if (b == lines) z[j] = sum / lines;
    }
    const auto first = std::find_if(z.begin(), z.end(), [](double v) { return !std::isnan(v); });
    if (first == z.end()) return;
    const auto last = std::find_if(z.rbegin(), z.rend(), [](double v) { return !std::isnan(v); }).base();
    TransverseProfile& p = out[k];
    p.position = position;
    p.z.assign(first, last);
    p.u.resize(p.z.size());
    const auto offset = static_cast<std::size_t>(first - z.begin());
    for (std::size_t j = 0; j < p.u.size(); ++j)
      p.u[j] = (firstStation + static_cast<double>(offset + j)) * step;
  });
  std::erase_if(out, [](const TransverseProfile& p) { return p.u.empty(); });
  return out;
}

WheelPathRuts straightedgeRuts(const TransverseProfile& profile, const RutDepthParams& params) {
  checkParams(params);
  const Samples s = samplesOf(profile);
  const WheelPaths paths = wheelPathsOf(s, params);
  return rutsOf(s, straightedgeDepths(s, params.straightedge, params.maxGap), paths);
}

Wire wireRuts(const TransverseProfile& profile, const RutDepthParams& params) {
  const Samples s = samplesOf(profile);
  const WheelPaths paths = wheelPathsOf(s, params);
  std::vector<std::size_t> hull; // Andrew's monotone chain, upper half
  for (std::size_t k = 0; k < s.size(); ++k) {
    while (hull.size() >= 2 && s.above(hull[hull.size() - 2], hull.back(), k) >= 0) hull.pop_back();
    hull.push_back(k);
  }
  DepthProfile d{std::vector<double>(s.size(), 0.0), {}};
  d.supports.resize(s.size());
  for (std::size_t k = 0, e = 0; k < s.size(); ++k) {
    d.supports[k] = {k, k};
    while (e + 1 < hull.size() && hull[e + 1] <= k) ++e;
    if (hull[e] == k) continue;
    d.depth[k] = std::max(0.0, s.chord(hull[e], hull[e + 1], k) - s.z[k]);
    if (d.depth[k] > 0) d.supports[k] = {hull[e], hull[e + 1]};
  }
  Wire w;
  for (std::size_t v : hull) w.u.push_back(s.u[v]), w.z.push_back(s.z[v]);
  w.ruts = rutsOf(s, d, paths);
  return w;
}

std::vector<ProfileRuts> profileRuts(std::span<const TransverseProfile> profiles,
                                     const RutDepthParams& params) {
  checkParams(params);
  std::vector<ProfileRuts> out(profiles.size());
  tbb::parallel_for(std::size_t{0}, profiles.size(), [&](std::size_t k) {
    out[k] = {profiles[k].position, straightedgeRuts(profiles[k], params),
              wireRuts(profiles[k], params).ruts};
  });
  return out;
}

std::vector<RutInterval> rutSummaries(std::span<const ProfileRuts> ruts, const RutSummaryParams& params) {
  if (!(params.interval > 0) || !std::isfinite(params.interval))
    throw rutError("summary interval must be positive, not " + std::to_string(params.interval));
  struct Sums {
    std::size_t count = 0;
    double straightedge = 0, wire = 0, maxStraightedge = 0, maxWire = 0;
    void add(const RutDepth& s, const RutDepth& w) {
      if (!s.measured() || !w.measured()) return;
      ++count, straightedge += s.depth, wire += w.depth;
      maxStraightedge = std::max(maxStraightedge, s.depth), maxWire = std::max(maxWire, w.depth);
    }
    WheelPathSummary summary(const RutSummaryParams& p) const {
      if (count == 0) return {};
      const double n = static_cast<double>(count);
      const double mean = (p.severityFrom == RutMethod::Straightedge ? straightedge : wire) / n;
      return {count, straightedge / n, maxStraightedge, wire / n, maxWire, rutSeverity(mean, p.bands)};
    }
  };
  struct IntervalSums {
    std::size_t profiles = 0;
    Sums left, right;
  };
  std::map<double, IntervalSums> intervals; // by interval number, a whole number
  for (const ProfileRuts& r : ruts) {
    if (!std::isfinite(r.position)) throw rutError("a profile position is not finite");
    IntervalSums& sums = intervals[std::floor(r.position / params.interval)];
    ++sums.profiles;
    sums.left.add(r.straightedge.left, r.wire.left);
    sums.right.add(r.straightedge.right, r.wire.right);
  }
  std::vector<RutInterval> out;
  for (const auto& [k, sums] : intervals)
    out.push_back({k * params.interval, (k + 1) * params.interval, sums.profiles, sums.left.summary(params),
                   sums.right.summary(params)});
  return out;
}

} // namespace pave
