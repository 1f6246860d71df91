// Multilevel 1D DWT (Mallat's pyramid, §2.2.1): wavedec, waverec and the additive
// multiresolution analysis, as PyWavelets defines them.
#include "wavelet/kernel.hpp"

#include <string>

namespace pave {
namespace {

using wavelet_detail::Block;
using wavelet_detail::ConstBlock;

ConstBlock signalBlock(std::span<const double> x) { return {x.data(), x.size(), 1, 1}; }
Block signalBlock(std::vector<double>& x) { return {x.data(), x.size(), 1, 1}; }

int checkedLevels(std::size_t n, const Wavelet& wavelet, int levels) {
  if (n == 0) throw Error("wavelet", "", "", "cannot decompose an empty signal");
  if (levels < kMaxLevel)
    throw Error("wavelet", "", "", "levels must be >= 0 (or kMaxLevel), got " + std::to_string(levels));
  return levels == kMaxLevel ? dwtMaxLevel(n, wavelet.length()) : levels;
}

// The band `level` (a detail, or with approx the approximation) reconstructed alone through
// `level` synthesis steps, trimmed at each step as waverec trims (lengths from bandLengths).
std::vector<double> reconstructAlone(const std::vector<double>& band, bool approx, int level,
                                     const std::vector<std::size_t>& lengths, const Wavelet& wavelet,
                                     Mode mode) {
  std::vector<double> cur = band, next;
  for (int j = level; j >= 1; --j) {
    next.resize(lengths[static_cast<std::size_t>(j - 1)]);
    const ConstBlock band = signalBlock(cur);
    const bool high = j == level && !approx;
    wavelet_detail::synthesise(high ? nullptr : &band, high ? &band : nullptr, wavelet, mode,
                               signalBlock(next));
    cur.swap(next);
  }
  return cur;
}

} // namespace

Decomposition wavedec(std::span<const double> signal, const Wavelet& wavelet, int levels, Mode mode) {
  levels = checkedLevels(signal.size(), wavelet, levels);
  Decomposition d;
  d.mode = mode;
  d.signalLength = signal.size();
  d.approx.assign(signal.begin(), signal.end());
  for (int k = 1; k <= levels; ++k) {
    const std::size_t nc = dwtCoeffLength(d.approx.size(), wavelet.length(), mode);
    std::vector<double> a(nc), detail(nc);
    wavelet_detail::analyse(signalBlock(d.approx), wavelet.decLo, mode, signalBlock(a));
    wavelet_detail::analyse(signalBlock(d.approx), wavelet.decHi, mode, signalBlock(detail));
    d.approx.swap(a);
    d.details.push_back(std::move(detail));
  }
  return d;
}

std::vector<double> waverec(const Decomposition& coeffs, const Wavelet& wavelet) {
  std::vector<double> a = coeffs.approx;
  for (int k = coeffs.levels(); k >= 1; --k) {
    const auto& d = coeffs.details[static_cast<std::size_t>(k - 1)];
    if (a.size() == d.size() + 1) a.pop_back(); // pywt.waverec: a finer band may be one shorter
    if (a.size() != d.size())
      throw Error("wavelet", "", "level " + std::to_string(k),
                  "approximation has " + std::to_string(a.size()) + " coefficients, detail " +
                      std::to_string(d.size()) + "; not one decomposition");
    if (coeffs.mode == Mode::Symmetric && 2 * a.size() + 2 < static_cast<std::size_t>(wavelet.length()))
      throw Error("wavelet", "", "level " + std::to_string(k),
                  "too few coefficients (" + std::to_string(a.size()) + ") for " + wavelet.name);
    std::vector<double> out(wavelet_detail::synthesisLength(a.size(), wavelet.length(), coeffs.mode));
    const ConstBlock approx = signalBlock(a), detail = signalBlock(d);
    wavelet_detail::synthesise(&approx, &detail, wavelet, coeffs.mode, signalBlock(out));
    a.swap(out);
  }
  if (coeffs.signalLength != 0 && coeffs.signalLength < a.size()) a.resize(coeffs.signalLength);
  return a;
}

std::vector<std::vector<double>> mra(std::span<const double> signal, const Wavelet& wavelet, int levels,
                                     Mode mode) {
  const Decomposition d = wavedec(signal, wavelet, levels, mode);
  const auto lengths = wavelet_detail::bandLengths(signal.size(), wavelet.length(), mode, d.levels());
  std::vector<std::vector<double>> bands;
  for (int k = 1; k <= d.levels(); ++k)
    bands.push_back(
        reconstructAlone(d.details[static_cast<std::size_t>(k - 1)], false, k, lengths, wavelet, mode));
  bands.push_back(reconstructAlone(d.approx, true, d.levels(), lengths, wavelet, mode));
  return bands;
}

} // namespace pave
