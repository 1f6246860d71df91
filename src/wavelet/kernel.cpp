// The single-level DWT kernels. The formulas are those PyWavelets' convolutions compute
// (checked against its committed output in tests/data), with signals of any length ≥ 1:
//   analysis      y[o] = Σ_j h[j] · x̃[2o + 1 − j]           symmetric, x̃ mirrored with period 2n
//                 y[o] = Σ_j h[j] · x̃[(F/2 + 2o − j) mod n']  periodization, n' = n rounded up to
//                                                             even by repeating the last sample
//   synthesis     x[k] = Σ_j g[j] · c[(k + F − 2 − j) / 2]    symmetric (even indices, no wrap)
//                 x[k] = Σ_j g[j] · c[((k + F/2 − 1 − j) mod 2nc) / 2]   periodization
// with h a decomposition and g a reconstruction filter of length F.
#include "wavelet/kernel.hpp"

#include <Eigen/Core>

#include <algorithm>

namespace pave::wavelet_detail {
namespace {

// One output sample is a weighted sum of up to kMaxTaps input samples (F taps in analysis; F/2 of
// each band in synthesis). Every filter here has F ≤ 20.
constexpr std::size_t kMaxTaps = 48;

struct Taps {
  std::size_t count = 0;
  double weight[kMaxTaps];
  const double* sample[kMaxTaps];
  void add(double w, const double* s) { weight[count] = w, sample[count] = s, ++count; }
};

// y[c] = Σ_t weight[t] · sample[t][c] for c < n, in register tiles of 8 values: each output is
// written once and a tile's sums stay in vector registers (Eigen emits the packet code; plain
// loops here get vectorised across the taps instead, which is slower).
void weightedSum(const Taps& taps, double* y, std::size_t n) {
  using Tile = Eigen::Array<double, 8, 1>;
  constexpr std::size_t T = 8;
  std::size_t c = 0;
  for (; c + T <= n; c += T) {
    Tile acc = Tile::Zero();
    for (std::size_t t = 0; t < taps.count; ++t)
      acc += taps.weight[t] * Eigen::Map<const Tile>(taps.sample[t] + c);
    Eigen::Map<Tile>(y + c) = acc;
  }
  for (; c < n; ++c) {
    double acc = 0;
    for (std::size_t t = 0; t < taps.count; ++t) acc += taps.weight[t] * taps.sample[t][c];
    y[c] = acc;
  }
}

// Index of x̃[m] in x for the half-sample symmetric extension, any m (signals shorter than the
// filter reflect more than once, as PyWavelets' do).
inline std::size_t mirrored(std::ptrdiff_t m, std::ptrdiff_t n) {
  const std::ptrdiff_t period = 2 * n;
  m %= period;
  if (m < 0) m += period;
  return static_cast<std::size_t>(m < n ? m : period - 1 - m);
}

inline std::size_t wrapped(std::ptrdiff_t m, std::ptrdiff_t period) {
  m %= period;
  return static_cast<std::size_t>(m < 0 ? m + period : m);
}

// The taps of one band at output sample k of a synthesis step: only filter taps meeting an even
// (non-inserted) sample of the upsampled band contribute.
void addSynthesisTaps(ConstBlock c, std::span<const double> g, Mode mode, std::size_t k, Taps& taps) {
  const auto F = static_cast<std::ptrdiff_t>(g.size());
  const auto nc = static_cast<std::ptrdiff_t>(c.n);
  const auto kk = static_cast<std::ptrdiff_t>(k);
  const std::ptrdiff_t t0 = mode == Mode::Symmetric ? kk + F - 2 : kk + F / 2 - 1;
  for (std::ptrdiff_t j = t0 % 2; j < F; j += 2) {
    std::ptrdiff_t t = t0 - j;
    if (mode == Mode::Symmetric) {
      if (t < 0 || t / 2 >= nc) continue;
    } else {
      t = static_cast<std::ptrdiff_t>(wrapped(t, 2 * nc));
    }
    taps.add(g[static_cast<std::size_t>(j)], c.sample(static_cast<std::size_t>(t / 2)));
  }
}

} // namespace

std::size_t synthesisLength(std::size_t nc, int filterLength, Mode mode) {
  if (mode == Mode::Periodization) return 2 * nc;
  return 2 * nc + 2 - static_cast<std::size_t>(filterLength);
}

void analyse(ConstBlock in, std::span<const double> h, Mode mode, Block out) {
  const auto F = static_cast<std::ptrdiff_t>(h.size());
  const auto n = static_cast<std::ptrdiff_t>(in.n);
  const std::ptrdiff_t padded = n + (n % 2); // periodization only
  for (std::size_t o = 0; o < out.n; ++o) {
    Taps taps;
    const auto o2 = static_cast<std::ptrdiff_t>(2 * o);
    for (std::ptrdiff_t j = 0; j < F; ++j) {
      std::size_t m;
      if (mode == Mode::Symmetric) {
        m = mirrored(o2 + 1 - j, n);
      } else {
        m = wrapped(F / 2 + o2 - j, padded);
        if (m == static_cast<std::size_t>(n)) m = static_cast<std::size_t>(n - 1);
      }
      taps.add(h[static_cast<std::size_t>(j)], in.sample(m));
    }
    weightedSum(taps, out.sample(o), in.width);
  }
}

void synthesise(const ConstBlock* approx, const ConstBlock* detail, const Wavelet& wavelet, Mode mode,
                Block out) {
  for (std::size_t k = 0; k < out.n; ++k) {
    Taps taps;
    if (approx) addSynthesisTaps(*approx, wavelet.recLo, mode, k, taps);
    if (detail) addSynthesisTaps(*detail, wavelet.recHi, mode, k, taps);
    weightedSum(taps, out.sample(k), out.width);
  }
}

std::vector<std::size_t> bandLengths(std::size_t n, int filterLength, Mode mode, int levels) {
  std::vector<std::size_t> lengths{n};
  for (int j = 1; j <= levels; ++j) lengths.push_back(dwtCoeffLength(lengths.back(), filterLength, mode));
  return lengths;
}

void approximationFromCoefficients(ConstBlock a, std::span<const std::size_t> lengths, const Wavelet& wavelet,
                                   Mode mode, Block out, Scratch& scratch) {
  const std::size_t w = a.width;
  const std::size_t levels = lengths.size() - 1;
  if (levels == 0) {
    if (out.data != a.data)
      for (std::size_t i = 0; i < a.n; ++i) std::copy_n(a.sample(i), w, out.sample(i));
    return;
  }
  ConstBlock prev = a;
  for (std::size_t j = levels; j >= 1; --j) {
    auto& buf = scratch.buf[1 + j % 2];
    if (buf.size() < lengths[j - 1] * w) buf.resize(lengths[j - 1] * w);
    const Block dst = j == 1 ? out : Block{buf.data(), lengths[j - 1], w, w};
    synthesise(&prev, nullptr, wavelet, mode, dst);
    prev = dst;
  }
}

void approximationAlone(ConstBlock in, const Wavelet& wavelet, Mode mode, int levels, Block out,
                        Scratch& scratch) {
  const std::size_t w = in.width;
  const auto lengths = bandLengths(in.n, wavelet.length(), mode, levels);
  ConstBlock prev = in;
  for (int j = 1; j <= levels; ++j) {
    // a_j goes to buf[0] or buf[1], whichever does not hold a_{j−1}.
    auto& buf = scratch.buf[prev.data == scratch.buf[0].data() ? 1 : 0];
    const std::size_t len = lengths[static_cast<std::size_t>(j)];
    if (buf.size() < len * w) buf.resize(len * w);
    const Block a{buf.data(), len, w, w};
    analyse(prev, wavelet.decLo, mode, a);
    prev = a;
  }
  if (levels > 0 && prev.data != scratch.buf[0].data()) std::swap(scratch.buf[0], scratch.buf[1]);
  approximationFromCoefficients(prev, lengths, wavelet, mode, out, scratch);
}

} // namespace pave::wavelet_detail
