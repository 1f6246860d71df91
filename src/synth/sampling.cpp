// Correlated noise and clustered holes on sample grids (patches and sections).
#include "sampling.hpp"

#include "detail.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace pave::synth::detail {

namespace {

// Gaussian weights of σ `sigma` over ±3σ, scaled to Σw = 1 (a mean) or Σw² = 1 (white noise keeps its
// variance); {1} below σ 0.35.
std::vector<double> gaussian(double sigma, bool unitEnergy) {
  const int reach = sigma < 0.35 ? 0 : static_cast<int>(std::ceil(3 * sigma));
  std::vector<double> w(static_cast<std::size_t>(2 * reach + 1), 1.0);
  double sum = 0;
  for (int k = -reach; k <= reach; ++k) {
    const double v = reach > 0 ? std::exp(-0.5 * k * k / (sigma * sigma)) : 1.0;
    w[static_cast<std::size_t>(k + reach)] = v;
    sum += unitEnergy ? v * v : v;
  }
  for (double& v : w) v /= unitEnergy ? std::sqrt(sum) : sum;
  return w;
}

// Separable convolution of an nx × ny grid by w (odd length), indices clamped at the borders.
template <class T>
std::vector<T> convolve(const std::vector<T>& in, int nx, int ny, const std::vector<double>& w) {
  const int reach = static_cast<int>(w.size() / 2);
  if (reach == 0) return in;
  std::vector<T> rows(in.size()), out(in.size());
  tbb::parallel_for(0, ny, [&](int j) {
    const T* r = &in[static_cast<std::size_t>(j) * nx];
    for (int i = 0; i < nx; ++i) {
      double s = 0;
      for (int k = -reach; k <= reach; ++k)
        s += w[static_cast<std::size_t>(k + reach)] * r[std::clamp(i + k, 0, nx - 1)];
      rows[static_cast<std::size_t>(j) * nx + i] = static_cast<T>(s);
    }
  });
  tbb::parallel_for(0, ny, [&](int j) {
    for (int i = 0; i < nx; ++i) {
      double s = 0;
      for (int k = -reach; k <= reach; ++k)
        s += w[static_cast<std::size_t>(k + reach)] *
             rows[static_cast<std::size_t>(std::clamp(j + k, 0, ny - 1)) * nx + i];
      out[static_cast<std::size_t>(j) * nx + i] = static_cast<T>(s);
    }
  });
  return out;
}

} // namespace

std::vector<float> correlatedNoise(int nx, int ny, double correlation, std::uint64_t seed) {
  // An autocorrelation of σ c comes from a kernel of σ c/√2; white noise on a grid padded by the
  // kernel's reach, so that no output sample sees a clamped border.
  const std::vector<double> w = gaussian(correlation / std::sqrt(2.0), true);
  const int reach = static_cast<int>(w.size() / 2), px = nx + 2 * reach, py = ny + 2 * reach;
  std::vector<float> white(static_cast<std::size_t>(px) * static_cast<std::size_t>(py));
  tbb::parallel_for(0, py, [&](int j) {
    for (int i = 0; i < px; ++i)
      white[static_cast<std::size_t>(j) * px + i] = static_cast<float>(
          Rng(key(seed, static_cast<std::uint64_t>(j), static_cast<std::uint64_t>(i))).normal());
  });
  const std::vector<float> blurred = convolve(white, px, py, w);
  std::vector<float> out(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny));
  for (int j = 0; j < ny; ++j)
    std::copy_n(&blurred[static_cast<std::size_t>(j + reach) * px + reach], nx,
                &out[static_cast<std::size_t>(j) * nx]);
  return out;
}

void smoothGrid(std::vector<double>& values, const std::vector<std::uint8_t>& ok, int nx, int ny,
                double sigma) {
  const std::vector<double> w = gaussian(sigma, false);
  if (w.size() == 1) return;
  std::vector<double> weighted(values.size()), weight(values.size());
  for (std::size_t k = 0; k < values.size(); ++k) {
    weight[k] = ok[k] ? 1.0 : 0.0;
    weighted[k] = ok[k] ? values[k] : 0.0;
  }
  const std::vector<double> num = convolve(weighted, nx, ny, w), den = convolve(weight, nx, ny, w);
  for (std::size_t k = 0; k < values.size(); ++k)
    if (ok[k] && den[k] > 0) values[k] = num[k] / den[k];
}

std::vector<std::uint8_t> holeMask(int nx, int ny, const std::vector<float>& rate, double meanRadius,
                                   std::uint64_t seed) {
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny), 0);
  const float highest = rate.empty() ? 0.0f : *std::max_element(rate.begin(), rate.end());
  const double maxRate = std::min(0.95, static_cast<double>(highest));
  if (!(maxRate > 0) || !(meanRadius > 0)) return mask;
  // Boolean model: discs at density λ cover a point with probability 1 − exp(−λ π E[r²]).
  const double a = 0.5 * meanRadius, b = 1.5 * meanRadius, meanR2 = (a * a + a * b + b * b) / 3;
  auto density = [&](double f) { return -std::log(1 - std::min(f, maxRate)) / (std::numbers::pi * meanR2); };
  const double top = density(maxRate);
  const int pad = static_cast<int>(std::ceil(b));
  const auto discs = static_cast<std::size_t>(
      std::llround(top * static_cast<double>(nx + 2 * pad) * static_cast<double>(ny + 2 * pad)));
  Rng rng(seed);
  for (std::size_t q = 0; q < discs; ++q) {
    const double cx = rng.uniform(-pad, nx + pad), cy = rng.uniform(-pad, ny + pad), r = rng.uniform(a, b);
    const double u = rng.uniform();
    const int ci = std::clamp(static_cast<int>(std::lround(cx)), 0, nx - 1);
    const int cj = std::clamp(static_cast<int>(std::lround(cy)), 0, ny - 1);
    if (u * top >= density(rate[static_cast<std::size_t>(cj) * nx + ci])) continue;
    const int i0 = std::max(0, static_cast<int>(std::ceil(cx - r)));
    const int i1 = std::min(nx - 1, static_cast<int>(std::floor(cx + r)));
    const int j0 = std::max(0, static_cast<int>(std::ceil(cy - r)));
    const int j1 = std::min(ny - 1, static_cast<int>(std::floor(cy + r)));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i)
        if ((i - cx) * (i - cx) + (j - cy) * (j - cy) <= r * r)
          mask[static_cast<std::size_t>(j) * nx + i] = 1;
    if (cx >= -0.5 && cy >= -0.5 && cx < nx - 0.5 && cy < ny - 0.5)
      mask[static_cast<std::size_t>(cj) * nx + ci] = 1;
  }
  return mask;
}

} // namespace pave::synth::detail
