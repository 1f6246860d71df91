// The intact surface: a thin-plate smoothing correction to the RANSAC model on a lattice, fitted to
// the cells' mean residuals by iteratively reweighted least squares (bisquare), stiff rounds first
// (see segment.hpp).
#include "pave/segment.hpp"

#include "pave/geometry.hpp"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

namespace pave {

namespace {

[[noreturn]] void fail(const std::string& message) { throw Error("reference", {}, {}, message); }

// One data cell: its four nodes and their bilinear weights, its height.
struct Sample {
  std::array<int, 4> node;
  std::array<double, 4> a;
  double z;
};

} // namespace

double IntactSurface::height(double x, double y) const {
  const double a = across.x() * x + across.y() * y, b = -across.y() * x + across.x() * y; // lattice frame
  const double fx = std::clamp((a - x0) / node, 0.0, static_cast<double>(cols - 1));
  const double fy = std::clamp((b - y0) / node, 0.0, static_cast<double>(rows - 1));
  const int i = std::min(static_cast<int>(fx), cols - 2), j = std::min(static_cast<int>(fy), rows - 2);
  const double u = fx - i, v = fy - j;
  const std::size_t k = static_cast<std::size_t>(j) * cols + i;
  return (1 - v) * ((1 - u) * z[k] + u * z[k + 1]) + v * ((1 - u) * z[k + cols] + u * z[k + cols + 1]);
}

namespace {

void check(const IntactSurfaceParams& p) {
  if (p.smoothing.empty()) fail("intact surface: give at least one smoothing length");
  for (const double h : p.smoothing)
    if (!(h > 0) || !std::isfinite(h)) fail("intact surface: smoothing lengths must be positive");
  if (!(p.tuning > 0) || !(p.minSigma > 0)) fail("intact surface: tuning and minSigma must be positive");
  if (!(p.node >= 0)) fail("intact surface: node spacing must be non-negative");
}

// The lattice over the raster: spacing L, at least 2 × 2 nodes (bilinear).
void placeLattice(IntactSurface& out, const HeightGrid& cells, double L) {
  out.node = L;
  out.cell = cells.cell;
  out.x0 = cells.x0;
  out.y0 = cells.y0;
  out.cols = std::max(2, static_cast<int>(std::ceil(cells.cols * cells.cell / L)) + 1);
  out.rows = std::max(2, static_cast<int>(std::ceil(cells.rows * cells.cell / L)) + 1);
  if (static_cast<std::size_t>(out.cols) * out.rows > 20'000'000)
    fail("intact surface: the lattice would exceed 20 M nodes: tile the cloud");
}

// The cells with a height, each on its four nodes.
std::vector<Sample> samplesOf(const HeightGrid& cells, const IntactSurface& lattice) {
  const double L = lattice.node;
  std::vector<Sample> data;
  data.reserve(cells.z.size());
  for (int r = 0; r < cells.rows; ++r)
    for (int c = 0; c < cells.cols; ++c) {
      const float z = cells.at(r, c);
      if (std::isnan(z)) continue;
      const Eigen::Vector2d q = cells.cellCentre(r, c);
      const double fx = (q.x() - lattice.x0) / L, fy = (q.y() - lattice.y0) / L;
      const int i = std::min(static_cast<int>(fx), lattice.cols - 2),
                j = std::min(static_cast<int>(fy), lattice.rows - 2);
      const double u = fx - i, v = fy - j;
      const int k = j * lattice.cols + i;
      data.push_back({{k, k + 1, k + lattice.cols, k + lattice.cols + 1},
                      {(1 - u) * (1 - v), u * (1 - v), (1 - u) * v, u * v},
                      static_cast<double>(z)});
    }
  return data;
}

// The scale of the bisquare: the noise and texture of the surface itself, from the differences of
// cells `lag` apart along rows and columns (Δ = √2 σ for noise that decorrelates within the lag; a
// distress's edges, a swell's slope and a model that fits badly are a minority of the pairs, which
// the MAD ignores).
double cellNoise(const HeightGrid& cells, const IntactSurfaceParams& p) {
  const int lag = std::max(1, static_cast<int>(std::lround(p.noiseLag / cells.cell)));
  std::vector<double> diff;
  const std::size_t step = std::max<std::size_t>(1, cells.z.size() / 500000);
  for (std::size_t k = 0; k < cells.z.size(); k += step) {
    const int r = static_cast<int>(k / cells.cols), c = static_cast<int>(k % cells.cols);
    const float z = cells.z[k];
    if (std::isnan(z)) continue;
    if (c + lag < cells.cols && !std::isnan(cells.at(r, c + lag))) diff.push_back(cells.at(r, c + lag) - z);
    if (r + lag < cells.rows && !std::isnan(cells.at(r + lag, c))) diff.push_back(cells.at(r + lag, c) - z);
  }
  if (diff.empty()) return p.minSigma;
  const double median = upperMedian(diff);
  for (double& v : diff) v = std::abs(v - median);
  return std::max(p.minSigma, 1.4826 * upperMedian(diff) / std::sqrt(2.0));
}

// The thin-plate penalty's pattern on a W × H lattice: second differences along x and y, and the
// twist (counted twice).
Eigen::SparseMatrix<double> thinPlatePenalty(int W, int H) {
  const auto nodes = static_cast<std::size_t>(W) * H;
  std::vector<Eigen::Triplet<double>> penalty;
  penalty.reserve(nodes * 25);
  const auto addOuter = [&](std::initializer_list<std::pair<int, double>> row, double scale) {
    for (const auto& [a, ca] : row)
      for (const auto& [b, cb] : row) penalty.emplace_back(a, b, scale * ca * cb);
  };
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i) {
      const int k = j * W + i;
      if (i >= 1 && i + 1 < W) addOuter({{k - 1, 1.0}, {k, -2.0}, {k + 1, 1.0}}, 1.0);
      if (j >= 1 && j + 1 < H) addOuter({{k - W, 1.0}, {k, -2.0}, {k + W, 1.0}}, 1.0);
      if (i + 1 < W && j + 1 < H) addOuter({{k, 1.0}, {k + 1, -1.0}, {k + W, -1.0}, {k + W + 1, 1.0}}, 2.0);
    }
  Eigen::SparseMatrix<double> P(static_cast<Eigen::Index>(nodes), static_cast<Eigen::Index>(nodes));
  P.setFromTriplets(penalty.begin(), penalty.end());
  return P;
}

// The data's normal equations, bisquare-weighted by the residuals against the surface so far, per
// node and each of its 3 × 3 neighbours: the same pattern every round (zero where no cell weighs),
// as the solver's analysis of the first round assumes. Returns the cells that weigh.
std::size_t weightedNormalEquations(const std::vector<Sample>& data, const std::vector<double>& residual,
                                    double limit, int W, int H, Eigen::SparseMatrix<double>& A,
                                    Eigen::VectorXd& b) {
  const auto nodes = static_cast<std::size_t>(W) * H;
  std::vector<double> D(nodes * 9, 0.0);
  b = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(nodes));
  std::size_t used = 0;
  static constexpr int kDx[4] = {0, 1, 0, 1}, kDy[4] = {0, 0, 1, 1};
  for (std::size_t s = 0; s < data.size(); ++s) {
    const double u = residual[s] / limit;
    const double w = std::abs(u) < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
    if (w == 0) continue;
    ++used;
    const Sample& d = data[s];
    for (int a = 0; a < 4; ++a) {
      b[d.node[a]] += w * d.a[a] * d.z;
      for (int q = 0; q < 4; ++q)
        D[static_cast<std::size_t>(d.node[a]) * 9 + (kDy[q] - kDy[a] + 1) * 3 + (kDx[q] - kDx[a] + 1)] +=
            w * d.a[a] * d.a[q];
    }
  }
  if (used < 3) return used;
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(nodes * 9);
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i)
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          if (i + di < 0 || j + dj < 0 || i + di >= W || j + dj >= H) continue;
          const int k = j * W + i;
          t.emplace_back(k, k + dj * W + di, D[static_cast<std::size_t>(k) * 9 + (dj + 1) * 3 + (di + 1)]);
        }
  A = Eigen::SparseMatrix<double>(static_cast<Eigen::Index>(nodes), static_cast<Eigen::Index>(nodes));
  A.setFromTriplets(t.begin(), t.end());
  return used;
}

// The cells' residuals against the surface of node heights c.
void residualsOf(const std::vector<Sample>& data, const Eigen::VectorXd& c, std::vector<double>& residual) {
  for (std::size_t s = 0; s < data.size(); ++s) {
    const Sample& d = data[s];
    double S = 0;
    for (int a = 0; a < 4; ++a) S += d.a[a] * c[d.node[a]];
    residual[s] = d.z - S;
  }
}

} // namespace

IntactSurface fitIntactSurface(const HeightGrid& cells, const IntactSurfaceParams& p) {
  check(p);
  IntactSurface out;
  if (cells.empty()) return out;
  const double L = p.node > 0 ? p.node : p.smoothing.back() / 3;
  placeLattice(out, cells, L);
  const std::vector<Sample> data = samplesOf(cells, out);
  if (data.size() < 3) return {};

  // The cells' residuals against the start (the correction 0).
  std::vector<double> residual(data.size());
  for (std::size_t s = 0; s < data.size(); ++s) residual[s] = data[s].z;
  const double sigma = cellNoise(cells, p);
  out.noise = sigma;

  const int W = out.cols, H = out.rows;
  const Eigen::SparseMatrix<double> P = thinPlatePenalty(W, H);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  bool analysed = false;
  Eigen::VectorXd c(static_cast<Eigen::Index>(W) * H);
  const double cellArea = cells.cell * cells.cell;
  for (const double h : p.smoothing) {
    Eigen::SparseMatrix<double> A;
    Eigen::VectorXd b;
    if (weightedNormalEquations(data, residual, p.tuning * sigma, W, H, A, b) < 3) return {};
    // Σ w (z − S)² cell² + h⁴ Σ (Δ² c)² / L², divided by cell².
    A += (std::pow(h, 4) / (cellArea * L * L)) * P;
    if (!analysed) solver.analyzePattern(A), analysed = true;
    solver.factorize(A);
    if (solver.info() != Eigen::Success) return {};
    c = solver.solve(b);
    if (!c.allFinite()) return {};
    ++out.rounds;
    residualsOf(data, c, residual);
  }
  out.z.assign(c.data(), c.data() + c.size());
  std::size_t inliers = 0;
  std::vector<double> band;
  for (const double r : residual)
    if (std::abs(r) < p.tuning * sigma) ++inliers, band.push_back(std::abs(r));
  out.sigma = band.empty() ? sigma : std::max(p.minSigma, 1.4826 * upperMedian(band));
  out.inlierFraction = static_cast<double>(inliers) / static_cast<double>(data.size());
  return out;
}

} // namespace pave
