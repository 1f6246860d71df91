// The reference surface of the intact pavement (structured-light paper §2.3.1, Algorithm 1): RANSAC
// hypotheses scored on a seeded sample, the consensus refit by least squares on its inliers
// (fit–reject–refit, as the levelling of §2.1), then the depth of every point below it.
#include "pave/segment.hpp"

#include "pave/geometry.hpp"

#include <Eigen/Dense>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <string>

namespace pave {

std::string_view surfaceModelName(SurfaceModel m) {
  switch (m) {
  case SurfaceModel::Plane: return "plane";
  case SurfaceModel::Crowned: return "crowned";
  case SurfaceModel::CrownLine: return "crown-line";
  case SurfaceModel::Quadratic: return "quadratic";
  case SurfaceModel::Auto: return "auto";
  }
  return "unknown";
}

int surfaceModelTerms(SurfaceModel m) {
  switch (m) {
  case SurfaceModel::Plane: return 3;
  case SurfaceModel::Crowned: return 4;
  case SurfaceModel::CrownLine: return 4;
  case SurfaceModel::Quadratic: return 6;
  case SurfaceModel::Auto: return 3;
  }
  return 3;
}

namespace {

constexpr int kMaxTerms = 6;
// A levelled road is within a few per cent of level: a hypothesis steeper than 45° at the centre
// comes from a nearly collinear sample, not from the pavement.
constexpr double kMaxSlope = 1.0;
// Hypotheses scored between two checks of Stop_Threshold (fixed, so that the result does not
// depend on the thread count).
constexpr int kBatch = 64;

[[noreturn]] void fail(const std::string& message) { throw Error("reference", {}, {}, message); }

// SplitMix64 (Steele, Lea & Flood 2014): a seeded stream of 64-bit values.
class Stream {
public:
  explicit Stream(std::uint64_t key) : state_(mix(key)) {}
  static std::uint64_t mix(std::uint64_t z) {
    z += 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  std::uint64_t next() { return mix(state_++); }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; } // [0, 1)
  std::size_t below(std::size_t n) {
    return std::min(n - 1, static_cast<std::size_t>(uniform() * static_cast<double>(n)));
  }

private:
  std::uint64_t state_;
};

std::uint64_t key(std::uint64_t seed, std::uint64_t stream) {
  return Stream::mix(seed ^ Stream::mix(stream));
}

// Points in centred coordinates (X, Y, U, z).
struct Centred {
  std::vector<double> X, Y, U, z;
  std::size_t size() const { return X.size(); }
};

// The model's terms at one point; u0 is the crown line's U.
inline void terms(SurfaceModel m, double X, double Y, double U, double u0, double* phi) {
  phi[0] = 1;
  phi[1] = X;
  phi[2] = Y;
  switch (m) {
  case SurfaceModel::Plane:
  case SurfaceModel::Auto: break;
  case SurfaceModel::Crowned: phi[3] = U * U; break;
  case SurfaceModel::CrownLine: phi[3] = std::abs(U - u0); break;
  case SurfaceModel::Quadratic:
    phi[3] = X * X;
    phi[4] = X * Y;
    phi[5] = Y * Y;
    break;
  }
}

template <SurfaceModel M> inline double evaluate(const double* c, double X, double Y, double U, double u0) {
  if constexpr (M == SurfaceModel::Plane)
    return c[0] + c[1] * X + c[2] * Y;
  else if constexpr (M == SurfaceModel::Crowned)
    return c[0] + c[1] * X + c[2] * Y + c[3] * U * U;
  else if constexpr (M == SurfaceModel::CrownLine)
    return c[0] + c[1] * X + c[2] * Y + c[3] * std::abs(U - u0);
  else
    return c[0] + c[1] * X + c[2] * Y + c[3] * X * X + c[4] * X * Y + c[5] * Y * Y;
}

// Calls f.template operator()<M>() for the runtime model m.
template <class F> decltype(auto) dispatch(SurfaceModel m, F&& f) {
  switch (m) {
  case SurfaceModel::Plane:
  case SurfaceModel::Auto: return f.template operator()<SurfaceModel::Plane>();
  case SurfaceModel::Crowned: return f.template operator()<SurfaceModel::Crowned>();
  case SurfaceModel::CrownLine: return f.template operator()<SurfaceModel::CrownLine>();
  case SurfaceModel::Quadratic: break;
  }
  return f.template operator()<SurfaceModel::Quadratic>();
}

struct Model {
  std::array<double, kMaxTerms> c{};
  double u0 = 0; // crown line, U
};

// Points of `pts` within `limit` of the model, and above it by more.
std::pair<std::size_t, std::size_t> countInliers(SurfaceModel m, const Centred& pts, const Model& model,
                                                 double limit) {
  return dispatch(m, [&]<SurfaceModel M>() {
    std::size_t count = 0, above = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const double e = pts.z[i] - evaluate<M>(model.c.data(), pts.X[i], pts.Y[i], pts.U[i], model.u0);
      count += std::abs(e) <= limit;
      above += e > limit;
    }
    return std::pair{count, above};
  });
}

// Least squares over the points with use[i] (all when use is empty); false when degenerate.
bool leastSquares(SurfaceModel m, const Centred& pts, const std::vector<std::uint8_t>& use, Model& model) {
  const int k = surfaceModelTerms(m);
  Eigen::Matrix<double, kMaxTerms, kMaxTerms> A = Eigen::Matrix<double, kMaxTerms, kMaxTerms>::Zero();
  Eigen::Matrix<double, kMaxTerms, 1> r = Eigen::Matrix<double, kMaxTerms, 1>::Zero();
  std::size_t n = 0;
  double phi[kMaxTerms];
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!use.empty() && !use[i]) continue;
    terms(m, pts.X[i], pts.Y[i], pts.U[i], model.u0, phi);
    for (int a = 0; a < k; ++a) {
      r[a] += phi[a] * pts.z[i];
      for (int b = a; b < k; ++b) A(a, b) += phi[a] * phi[b];
    }
    ++n;
  }
  if (n < static_cast<std::size_t>(k)) return false;
  const Eigen::MatrixXd N = A.topLeftCorner(k, k).selfadjointView<Eigen::Upper>();
  // A rank-revealing solve: the normal equations of collinear points are singular.
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(N);
  qr.setThreshold(1e-12);
  if (qr.rank() < k) return false;
  const Eigen::VectorXd c = qr.solve(r.head(k));
  if (!c.allFinite()) return false;
  for (int a = 0; a < k; ++a) model.c[a] = c[a];
  for (int a = k; a < kMaxTerms; ++a) model.c[a] = 0;
  return true;
}

double sumSquares(SurfaceModel m, const Centred& pts, const std::vector<std::uint8_t>& use,
                  const Model& model) {
  return dispatch(m, [&]<SurfaceModel M>() {
    double ss = 0;
    for (std::size_t i = 0; i < pts.size(); ++i)
      if (use.empty() || use[i]) {
        const double e = pts.z[i] - evaluate<M>(model.c.data(), pts.X[i], pts.Y[i], pts.U[i], model.u0);
        ss += e * e;
      }
    return ss;
  });
}

// The crown line's U that minimises the least-squares residual on the flagged points, searched on a
// grid of `step` over [u0 − reach, u0 + reach], then by golden section around the best node.
void searchCrown(const Centred& pts, const std::vector<std::uint8_t>& use, Model& model, double reach,
                 double step, double lo, double hi) {
  const auto cost = [&](double u0) {
    Model trial = model;
    trial.u0 = u0;
    if (!leastSquares(SurfaceModel::CrownLine, pts, use, trial))
      return std::numeric_limits<double>::infinity();
    return sumSquares(SurfaceModel::CrownLine, pts, use, trial);
  };
  double best = model.u0, bestCost = cost(best);
  for (double u = std::max(lo, model.u0 - reach); u <= std::min(hi, model.u0 + reach); u += step) {
    const double c = cost(u);
    if (c < bestCost) bestCost = c, best = u;
  }
  double a = best - step, b = best + step;
  constexpr double kGolden = 0.6180339887498949;
  double x1 = b - kGolden * (b - a), x2 = a + kGolden * (b - a), f1 = cost(x1), f2 = cost(x2);
  for (int it = 0; it < 30; ++it) {
    if (f1 < f2) {
      b = x2, x2 = x1, f2 = f1;
      x1 = b - kGolden * (b - a), f1 = cost(x1);
    } else {
      a = x1, x1 = x2, f1 = f2;
      x2 = a + kGolden * (b - a), f2 = cost(x2);
    }
  }
  const double u = (a + b) / 2;
  if (cost(u) <= bestCost) best = u;
  model.u0 = best;
  leastSquares(SurfaceModel::CrownLine, pts, use, model);
}

// The hypothesis fitted to a random sample; false when the sample is degenerate.
bool hypothesis(SurfaceModel m, const Centred& pts, int sampleSize, bool freeCrown, double uLo, double uHi,
                Stream& rng, Model& model) {
  const int k = surfaceModelTerms(m);
  std::array<std::size_t, 64> pick{};
  const int s = std::min<int>(sampleSize, static_cast<int>(pick.size()));
  for (int j = 0; j < s; ++j) {
    // Distinct points (a few redraws; the sample is far larger than the hypothesis).
    for (int attempt = 0; attempt < 8; ++attempt) {
      pick[j] = rng.below(pts.size());
      if (std::find(pick.begin(), pick.begin() + j, pick[j]) == pick.begin() + j) break;
    }
  }
  if (freeCrown) model.u0 = uLo + rng.uniform() * (uHi - uLo);
  Eigen::MatrixXd A(s, k);
  Eigen::VectorXd z(s);
  double phi[kMaxTerms];
  for (int j = 0; j < s; ++j) {
    const std::size_t i = pick[j];
    terms(m, pts.X[i], pts.Y[i], pts.U[i], model.u0, phi);
    for (int a = 0; a < k; ++a) A(j, a) = phi[a];
    z[j] = pts.z[i];
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  qr.setThreshold(1e-9);
  if (qr.rank() < k) return false;
  const Eigen::VectorXd c = qr.solve(z);
  if (!c.allFinite() || std::hypot(c[1], c[2]) > kMaxSlope) return false;
  for (int a = 0; a < kMaxTerms; ++a) model.c[a] = a < k ? c[a] : 0.0;
  return true;
}

// Per point of `pts`: within `limit` of the model.
std::vector<std::uint8_t> inliersOf(SurfaceModel m, const Centred& pts, const Model& model, double limit) {
  std::vector<std::uint8_t> use(pts.size());
  dispatch(m, [&]<SurfaceModel M>() {
    for (std::size_t i = 0; i < pts.size(); ++i)
      use[i] =
          std::abs(pts.z[i] - evaluate<M>(model.c.data(), pts.X[i], pts.Y[i], pts.U[i], model.u0)) <= limit;
  });
  return use;
}

// m points drawn uniformly (with replacement) from n, or all of them when m is 0 or at least n.
std::vector<std::size_t> sampleOf(std::size_t n, std::size_t m, std::uint64_t seed, std::uint64_t stream) {
  std::vector<std::size_t> out;
  if (m == 0 || m >= n) {
    out.resize(n);
    std::iota(out.begin(), out.end(), std::size_t{0});
    return out;
  }
  Stream rng(key(seed, stream));
  out.resize(m);
  for (auto& i : out) i = rng.below(n);
  return out;
}

Centred centred(const PointsView& p, const std::vector<std::size_t>& idx, const Eigen::Vector2d& centre,
                const Eigen::Vector2d& across) {
  Centred out;
  out.X.resize(idx.size()), out.Y.resize(idx.size()), out.U.resize(idx.size()), out.z.resize(idx.size());
  for (std::size_t j = 0; j < idx.size(); ++j) {
    const std::size_t i = idx[j];
    out.X[j] = p.x[i] - centre.x();
    out.Y[j] = p.y[i] - centre.y();
    out.U[j] = across.x() * out.X[j] + across.y() * out.Y[j];
    out.z[j] = p.z[i];
  }
  return out;
}

// The median residual (z − model = −depth) of the points in square cells of `cell` (0: two mean
// point spacings over the bounding box, at least 1 mm) over their bounding box in the frame turned
// to the road (a = across·(x, y), b = along·(x, y), along = (−across.y, across.x)): a cell's median,
// unlike its mean, ignores the spikes and drop-outs among its points. The frame keeps the box, and
// the lattice on it, no larger than the road (a road at 45° fills half of its xy box).
HeightGrid medianResiduals(const PointsView& p, const std::vector<float>& depth, double cell,
                           const Eigen::Vector2d& across) {
  const std::size_t n = p.size();
  const auto A = [&](std::size_t i) { return across.x() * p.x[i] + across.y() * p.y[i]; };
  const auto B = [&](std::size_t i) { return -across.y() * p.x[i] + across.x() * p.y[i]; };
  double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = A(i), b = B(i);
    x0 = std::min(x0, a), x1 = std::max(x1, a);
    y0 = std::min(y0, b), y1 = std::max(y1, b);
  }
  if (!(cell > 0)) cell = std::max(0.001, 2 * std::sqrt((x1 - x0) * (y1 - y0) / static_cast<double>(n)));
  const double cols = std::floor((x1 - x0) / cell) + 1, rows = std::floor((y1 - y0) / cell) + 1;
  if (cols * rows > 2e8) fail("the intact surface's raster would exceed 200 M cells: choose a larger cell");
  HeightGrid g(x0, y0, cell, static_cast<int>(rows), static_cast<int>(cols));
  // The residuals grouped by cell (a counting sort), then each cell's median.
  const std::size_t cells = g.z.size();
  std::vector<std::uint32_t> cellOf(n), start(cells + 1, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 65536), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const auto c = std::min(g.cols - 1, static_cast<int>((A(i) - x0) / cell));
      const auto r = std::min(g.rows - 1, static_cast<int>((B(i) - y0) / cell));
      cellOf[i] = static_cast<std::uint32_t>(static_cast<std::size_t>(r) * g.cols + c);
    }
  });
  for (std::size_t i = 0; i < n; ++i) ++start[cellOf[i] + 1];
  for (std::size_t k = 0; k < cells; ++k) start[k + 1] += start[k];
  std::vector<float> grouped(n);
  {
    std::vector<std::uint32_t> at(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) grouped[at[cellOf[i]]++] = -depth[i];
  }
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cells, 4096), [&](const auto& range) {
    for (std::size_t k = range.begin(); k != range.end(); ++k) {
      const auto b = grouped.begin() + start[k], e = grouped.begin() + start[k + 1];
      if (b == e) {
        g.z[k] = std::numeric_limits<float>::quiet_NaN();
        continue;
      }
      const auto mid = b + (e - b) / 2;
      std::nth_element(b, mid, e);
      g.z[k] = *mid;
    }
  });
  return g;
}

void check(const PointsView& points, const ReferenceParams& p) {
  const int k = surfaceModelTerms(p.model);
  if (points.z.empty()) fail("the points need heights (z)");
  if (points.y.size() != points.size() || points.z.size() != points.size())
    fail("x, y and z have different lengths");
  if (points.size() < static_cast<std::size_t>(k))
    fail("need at least " + std::to_string(k) + " points for a " + std::string(surfaceModelName(p.model)) +
         " reference, not " + std::to_string(points.size()));
  if (!(p.distanceThreshold > 0) || !std::isfinite(p.distanceThreshold))
    fail("distanceThreshold must be positive");
  if (p.maxIterations < 1) fail("maxIterations must be at least 1");
  if (!(p.stopInlierFraction > 0 && p.stopInlierFraction <= 1)) fail("stopInlierFraction must be in (0, 1]");
  if (p.sampleSize != 0 && (p.sampleSize < k || p.sampleSize > 64))
    fail("sampleSize must be 0 or between " + std::to_string(k) + " and 64");
  if (!(p.confidence >= 0 && p.confidence <= 1)) fail("confidence must be in [0, 1]");
  if (p.refitIterations < 1) fail("refitIterations must be at least 1");
  if (!(p.rejectSigma > 0) || !(p.minRejectDistance >= 0)) fail("rejectSigma must be positive");
  if (!(p.candidateDepth >= 0) || !std::isfinite(p.candidateDepth))
    fail("candidateDepth must be non-negative");
  if (!(p.across.norm() > 0) || !p.across.allFinite()) fail("across must be a non-zero direction");
  if (p.crownAt && !std::isfinite(*p.crownAt)) fail("crownAt must be finite");
  if (!(p.maxAboveFraction >= 0 && p.maxAboveFraction <= 1)) fail("maxAboveFraction must be in [0, 1]");
  const bool finite = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, points.size(), 65536), true,
      [&](const tbb::blocked_range<std::size_t>& r, bool ok) {
        for (std::size_t i = r.begin(); ok && i != r.end(); ++i)
          ok = std::isfinite(points.x[i]) && std::isfinite(points.y[i]) && std::isfinite(points.z[i]);
        return ok;
      },
      [](bool a, bool b) { return a && b; });
  if (!finite) fail("a coordinate is not finite");
}

} // namespace

double ReferenceSurface::height(double x, double y) const {
  const double X = x - centre.x(), Y = y - centre.y(), U = across.x() * X + across.y() * Y;
  double phi[kMaxTerms];
  terms(model, X, Y, U, crownAt - across.dot(centre), phi);
  double z = intact.empty() ? 0.0 : intact.height(x, y);
  for (int a = 0; a < std::min<int>(static_cast<int>(coefficients.size()), kMaxTerms); ++a)
    z += coefficients[a] * phi[a];
  return z;
}

namespace {

// Algorithm 1 and the fit–reject–refit of one model on the score and fit samples.
struct Consensus {
  SurfaceModel model = SurfaceModel::Plane;
  Model best;
  double limit = 0;              // m, the final inlier band
  int tried = 0;                 // hypotheses
  bool under = false;            // the best hypothesis left too much above it (the floor of a depression)
  std::vector<std::uint8_t> use; // per fit point: within `limit`
  double rms = 0;                // m, of the residuals of those points
};

// What Algorithm 1 draws its hypotheses from, for one model on the score sample.
struct Draws {
  SurfaceModel model = SurfaceModel::Plane;
  int sampleSize = 0;      // Sample_Size: points a hypothesis is fitted to
  bool freeCrown = false;  // the crown line's U drawn with each hypothesis
  double uLo = 0, uHi = 0; // the score sample's range of U
  double fixedU0 = 0;      // the crown line's U when it is given (centred)
};

Draws drawsOf(SurfaceModel m, const ReferenceParams& params, const Centred& score,
              const Eigen::Vector2d& centre, const Eigen::Vector2d& across) {
  const int k = surfaceModelTerms(m);
  const auto [uLoIt, uHiIt] = std::minmax_element(score.U.begin(), score.U.end());
  return {.model = m,
          .sampleSize = params.sampleSize == 0 ? k : std::max(k, params.sampleSize),
          .freeCrown = m == SurfaceModel::CrownLine && !params.crownAt,
          .uLo = *uLoIt,
          .uHi = *uHiIt,
          .fixedU0 = params.crownAt ? *params.crownAt - across.dot(centre) : 0.0};
}

// Algorithm 1's best hypothesis so far (Best_Model and its inlier count).
struct Best {
  Model model;
  std::size_t count = 0;
  int tried = 0;
  bool found = false;
  // Hypotheses with too much above them compete only among themselves, and lose to any other.
  bool under = true;
};

// One batch's hypotheses, each drawn from its own stream (so that none depends on the thread count).
struct Batch {
  std::vector<Model> models = std::vector<Model>(kBatch);
  std::vector<std::size_t> counts = std::vector<std::size_t>(kBatch),
                           above = std::vector<std::size_t>(kBatch);
  std::vector<std::uint8_t> valid = std::vector<std::uint8_t>(kBatch);
};

// The next `size` hypotheses scored in parallel, then compared with the best in order.
void scoreBatch(const Draws& d, const ReferenceParams& params, const Centred& score, int size,
                std::size_t maxAbove, Batch& batch, Best& best) {
  tbb::parallel_for(0, size, [&](int j) {
    Stream rng(key(params.seed, 0x100000000ULL + static_cast<std::uint64_t>(best.tried + j)));
    Model h;
    h.u0 = d.fixedU0;
    batch.valid[j] = hypothesis(d.model, score, d.sampleSize, d.freeCrown, d.uLo, d.uHi, rng, h);
    const auto [count, above] = batch.valid[j] ? countInliers(d.model, score, h, params.distanceThreshold)
                                               : std::pair<std::size_t, std::size_t>{};
    batch.counts[j] = count, batch.above[j] = above;
    batch.models[j] = h;
  });
  for (int j = 0; j < size; ++j) {
    if (!batch.valid[j]) continue;
    const bool under = batch.above[j] > maxAbove;
    if (!best.found || (best.under && !under) || (under == best.under && batch.counts[j] > best.count)) {
      best.found = true;
      best.under = under;
      best.count = batch.counts[j];
      best.model = batch.models[j];
    }
  }
  best.tried += size;
}

// Algorithm 1's stop: the best inlier ratio reaches Stop_Threshold, or Fischler & Bolles' count:
// enough hypotheses that one of them, with the given confidence, was drawn from inliers only (and,
// for a fitted crown line, with its crown within 10 cm).
bool enoughHypotheses(const Draws& d, const ReferenceParams& params, const Best& best, std::size_t scored) {
  const double w = best.under ? 0.0 : static_cast<double>(best.count) / static_cast<double>(scored);
  if (w >= params.stopInlierFraction) return true;
  if (!(params.confidence > 0 && params.confidence < 1)) return false;
  const double crown = d.freeCrown ? std::min(1.0, 0.2 / std::max(d.uHi - d.uLo, 1e-9)) : 1.0;
  const double good = std::pow(w, d.sampleSize) * crown;
  return good >= 1 ||
         (good > 0 && static_cast<double>(best.tried) >= std::log(1 - params.confidence) / std::log1p(-good));
}

// Algorithm 1: hypotheses in batches of kBatch until Max_Iterations or the stop.
Best algorithm1(const Draws& d, const ReferenceParams& params, const Centred& score) {
  Best best;
  best.model.u0 = d.fixedU0;
  const auto maxAbove = static_cast<std::size_t>(params.maxAboveFraction * static_cast<double>(score.size()));
  Batch batch;
  while (best.tried < params.maxIterations) {
    scoreBatch(d, params, score, std::min(kBatch, params.maxIterations - best.tried), maxAbove, batch, best);
    if (best.found && enoughHypotheses(d, params, best, score.size())) break;
  }
  if (!best.found)
    fail("no " + std::string(surfaceModelName(d.model)) +
         " hypothesis is a height function of x and y (are the points collinear, or not levelled?)");
  return best;
}

// Fit–reject–refit on the fit sample, as the levelling of §2.1 (the band capped at
// distanceThreshold): `model` refit, `limit` its band and `use` the points within it.
void fitRejectRefit(SurfaceModel m, const ReferenceParams& params, const Centred& fit, Model& model,
                    double& limit, std::vector<std::uint8_t>& use) {
  limit = params.distanceThreshold;
  use = inliersOf(m, fit, model, limit);
  std::vector<double> absResidual;
  for (int it = 0; it < params.refitIterations; ++it) {
    Model refit = model;
    if (!leastSquares(m, fit, use, refit)) break; // keep the last good model
    model = refit;
    if (it + 1 == params.refitIterations) break;
    absResidual.clear();
    dispatch(m, [&]<SurfaceModel M>() {
      for (std::size_t i = 0; i < fit.size(); ++i)
        if (use[i])
          absResidual.push_back(
              std::abs(fit.z[i] - evaluate<M>(model.c.data(), fit.X[i], fit.Y[i], fit.U[i], model.u0)));
    });
    if (absResidual.empty()) break;
    limit = std::min(params.distanceThreshold,
                     rejectionBand(absResidual, params.rejectSigma, params.minRejectDistance));
    use = inliersOf(m, fit, model, limit);
  }
}

Consensus consensus(SurfaceModel m, const ReferenceParams& params, const Centred& score, const Centred& fit,
                    const Eigen::Vector2d& centre, const Eigen::Vector2d& across) {
  const Draws d = drawsOf(m, params, score, centre, across);
  Best found = algorithm1(d, params, score);
  Model& best = found.model;
  // The crown line of the consensus, on the score sample: where it is wrong, a strip beside the true
  // line is lost from the inliers, so the position is refined on them, twice.
  if (d.freeCrown)
    for (const double reach : {0.25, 0.02})
      searchCrown(score, inliersOf(m, score, best, params.distanceThreshold), best, reach, reach / 25, d.uLo,
                  d.uHi);
  Consensus out;
  out.model = m;
  out.tried = found.tried;
  out.under = found.under;
  fitRejectRefit(m, params, fit, best, out.limit, out.use);
  out.best = best;
  std::size_t used = 0;
  for (const auto u : out.use) used += u;
  out.rms = used ? std::sqrt(sumSquares(m, fit, out.use, best) / static_cast<double>(used)) : 0.0;
  return out;
}

// The largest curvature (1/m) of a quadratic model: of its Hessian [2d e; e 2f], the largest |eigenvalue|.
double quadraticCurvature(const Model& q) {
  const double a = 2 * q.c[3], b = q.c[4], d = 2 * q.c[5];
  return std::abs((a + d) / 2) + std::hypot((a - d) / 2, b);
}

// Auto: the quadratic where the road is curved enough to show it (a vertical curve, a crown, a
// swell): more of the fit sample within distanceThreshold of it than of the plane, by kAutoGain of
// the sample, closer to its inliers (RMS) than the plane is to its own (a quadratic that gains
// inliers by bending into a lane's two ruts fits them worse), and no tighter than a road bends
// (kMaxRoadCurvature: radius 20 m; a 10 mm swell over 2 m is 50 m, a crown's 30 m and more, a vertical
// curve's hundreds; a pothole's or a rut's cross-section 0.5–3 m, which the quadratic must not follow). Else
// the plane.
constexpr double kMaxRoadCurvature = 0.05; // 1/m
constexpr double kAutoGain = 0.02;

// The score sample (Algorithm 1) and the fit sample (the refit), centred on the score sample's mean.
struct Samples {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  Centred score, fit;
};

Samples samplesOf(const PointsView& points, const ReferenceParams& params, const Eigen::Vector2d& across) {
  const std::size_t n = points.size();
  const std::vector<std::size_t> scoreIdx = sampleOf(n, params.scoreSample, params.seed, 1);
  Samples out;
  for (const std::size_t i : scoreIdx) out.centre += Eigen::Vector2d(points.x[i], points.y[i]);
  out.centre /= static_cast<double>(scoreIdx.size());
  out.score = centred(points, scoreIdx, out.centre, across);
  const std::vector<std::size_t> fitIdx =
      params.fitSample == params.scoreSample ? scoreIdx : sampleOf(n, params.fitSample, params.seed, 2);
  out.fit = centred(points, fitIdx, out.centre, across);
  return out;
}

// The consensus of the model asked for, or of the one Auto chooses.
Consensus chosenConsensus(const ReferenceParams& params, const Samples& s, std::size_t n,
                          const Eigen::Vector2d& across) {
  if (params.model != SurfaceModel::Auto)
    return consensus(params.model, params, s.score, s.fit, s.centre, across);
  Consensus plane = consensus(SurfaceModel::Plane, params, s.score, s.fit, s.centre, across);
  if (n < 6) return plane;
  Consensus q = consensus(SurfaceModel::Quadratic, params, s.score, s.fit, s.centre, across);
  const auto inliers = [&](const Consensus& c) {
    return static_cast<double>(countInliers(c.model, s.fit, c.best, params.distanceThreshold).first);
  };
  if (!q.under && quadraticCurvature(q.best) <= kMaxRoadCurvature && q.rms < plane.rms &&
      inliers(q) > inliers(plane) + kAutoGain * static_cast<double>(s.fit.size()))
    return q;
  return plane;
}

// The depth of every point below `surfaceAt` (the model, or the intact surface), and the counts of
// the inliers, the candidates below and the points above.
template <class SurfaceAt>
void measureDepths(ReferenceSurface& out, const PointsView& points, double candidateDepth,
                   SurfaceAt&& surfaceAt) {
  const std::size_t n = points.size();
  out.depth.resize(n);
  struct Counts {
    std::size_t inliers = 0, below = 0, above = 0;
  };
  const double band = out.inlierThreshold;
  const Counts counted = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, n, 16384), Counts{},
      [&](const tbb::blocked_range<std::size_t>& r, Counts c) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          const double d = surfaceAt(points.x[i], points.y[i]) - points.z[i];
          out.depth[i] = static_cast<float>(d);
          c.inliers += std::abs(d) <= band;
          c.below += d > candidateDepth;
          c.above += d < -band;
        }
        return c;
      },
      [](Counts a, const Counts& b) {
        a.inliers += b.inliers, a.below += b.below, a.above += b.above;
        return a;
      });
  out.inliers = counted.inliers;
  out.below = counted.below;
  out.above = counted.above;
  out.inlierFraction = static_cast<double>(counted.inliers) / static_cast<double>(n);
}

} // namespace

ReferenceSurface fitReferenceSurface(const PointsView& points, const ReferenceParams& params) {
  check(points, params);
  const Eigen::Vector2d across = params.across.normalized();
  const Samples samples = samplesOf(points, params, across);
  const Eigen::Vector2d& centre = samples.centre;
  const Consensus chosen = chosenConsensus(params, samples, points.size(), across);
  const SurfaceModel m = chosen.model;
  const Model& best = chosen.best;

  ReferenceSurface out;
  out.model = m;
  out.coefficients = Eigen::Map<const Eigen::VectorXd>(best.c.data(), surfaceModelTerms(m));
  out.centre = centre;
  out.across = across;
  out.crownAt = m == SurfaceModel::CrownLine ? best.u0 + across.dot(centre) : 0.0;
  out.inlierThreshold = chosen.limit;
  out.iterations = chosen.tried;
  out.residualRms = chosen.rms;

  // The depth of every point below the model, then below the intact surface where it is refined.
  dispatch(m, [&]<SurfaceModel M>() {
    measureDepths(out, points, params.candidateDepth, [&](double x, double y) {
      const double X = x - centre.x(), Y = y - centre.y();
      return evaluate<M>(best.c.data(), X, Y, across.x() * X + across.y() * Y, best.u0);
    });
  });
  out.cellBand = out.inlierThreshold;
  if (params.intact) {
    const IntactSurfaceParams& ip = *params.intact;
    out.intact = fitIntactSurface(medianResiduals(points, out.depth, ip.cell, across), ip);
    out.intact.across = across;
    if (!out.intact.empty()) {
      out.cellBand = ip.tuning * out.intact.sigma;
      measureDepths(out, points, params.candidateDepth, [&](double x, double y) { return out.height(x, y); });
    }
  }
  return out;
}

} // namespace pave
