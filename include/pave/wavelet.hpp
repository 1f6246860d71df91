// Daubechies wavelets, the 1D discrete wavelet transform (Mallat's algorithm) and the 2D wavelet
// texture features of the structured-light rutting paper (structured_light_rutting.txt §2.2.1,
// Figure 4), which the frame registration of issue 4 matches.
//
// 1D transforms reproduce PyWavelets (pywt.wavedec / waverec / dwt_max_level / mra with
// transform='dwt') to round-off for the two boundary modes below; tests/data holds the committed
// PyWavelets output they are checked against. Filters follow PyWavelets' conventions (dec_lo,
// dec_hi, rec_lo, rec_hi).
//
// Units: a transform is linear, so coefficients and bands carry the unit of the signal; texture
// features of a HeightGrid are heights in metres. Frame: the grid's own, rows along y, columns
// along x (see HeightGrid in core.hpp).
// Thread-safety: every function is pure (no global or cached state) and may be called
// concurrently. textureFeatures runs TBB loops inside; its result does not depend on the number
// of threads.
#pragma once

#include "pave/core.hpp"

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace pave {

// How a signal is extended past its ends (PyWavelets' names).
enum class Mode : std::uint8_t {
  // "symmetric": mirrored with the edge sample repeated (… x1 x0 | x0 x1 …). A band has
  // floor((n + F − 1) / 2) coefficients. The default of MATLAB's dwtmode, which the paper used.
  Symmetric,
  // "periodization": the signal wraps around (odd lengths first repeat the last sample), so a band
  // has ceil(n / 2) coefficients and the transform is orthogonal. Cheaper, but a frame's opposite
  // borders meet, and their height difference becomes a false step at the border.
  Periodization,
};

std::string_view modeName(Mode mode); // "symmetric", "periodization"

// An orthogonal wavelet's four filters, in PyWavelets' order and sign conventions
// (pywt.Wavelet(name).dec_lo etc.): decLo is recLo reversed; decHi[j] = (−1)^(j+1) recLo[j].
struct Wavelet {
  std::string name;                 // "db4"
  std::vector<double> decLo, decHi; // analysis (decomposition) low-pass and high-pass
  std::vector<double> recLo, recHi; // synthesis (reconstruction)
  int length() const { return static_cast<int>(decLo.size()); } // F, 2 × order for Daubechies
};

// Daubechies wavelet dbN with N vanishing moments, N = 1..10 (db1 is the Haar wavelet); the
// paper uses db4. Throws pave::Error for any other order.
Wavelet daubechies(int order);
// "db1".."db10" or "haar"; throws pave::Error naming the accepted names otherwise.
Wavelet waveletByName(std::string_view name);

// pywt.dwt_max_level: the deepest level at which a band still has at least F − 1 coefficients
// from the signal itself, floor(log2(n / (F − 1))), or 0 when n < F − 1.
int dwtMaxLevel(std::size_t signalLength, int filterLength);
// pywt.dwt_coeff_len: coefficients of one band after one level.
std::size_t dwtCoeffLength(std::size_t signalLength, int filterLength, Mode mode);

// Passing kMaxLevel as `levels` decomposes to dwtMaxLevel (PyWavelets' level=None).
inline constexpr int kMaxLevel = -1;

// A multilevel decomposition. PyWavelets' list [cA_L, cD_L, …, cD_1] is {approx, details[L−1],
// …, details[0]}: details are stored finest first, so details[k − 1] is level k.
struct Decomposition {
  std::vector<double> approx;               // a_L, the approximation (residual) coefficients
  std::vector<std::vector<double>> details; // details[k − 1] = d_k, k = 1 (finest) .. L
  Mode mode = Mode::Symmetric;
  std::size_t signalLength = 0; // samples of the signal; 0 = unknown (waverec keeps pywt's length)
  int levels() const { return static_cast<int>(details.size()); }
};

// pywt.wavedec(signal, wavelet, mode, level). Levels past dwtMaxLevel are computed, as PyWavelets
// does (it warns): their coefficients are then dominated by the boundary extension.
// Throws pave::Error for an empty signal or levels < −1.
Decomposition wavedec(std::span<const double> signal, const Wavelet& wavelet, int levels = kMaxLevel,
                      Mode mode = Mode::Symmetric);

// pywt.waverec: the inverse of wavedec, trimmed to coeffs.signalLength when that is set (PyWavelets
// returns one extra sample for odd lengths). Throws pave::Error when band lengths do not fit.
std::vector<double> waverec(const Decomposition& coeffs, const Wavelet& wavelet);

// Multiresolution analysis (pywt.mra(signal, wavelet, level, transform='dwt', mode)): each band
// reconstructed alone, all of the signal's length, summing to the signal. bands[k − 1] = detail
// level k (k = 1..L, finest first) and bands[L] = the approximation: the reverse of pywt's order,
// so that the index is the paper's level number less one.
std::vector<std::vector<double>> mra(std::span<const double> signal, const Wavelet& wavelet,
                                     int levels = kMaxLevel, Mode mode = Mode::Symmetric);

// 2D texture features (§2.2.1, Figure 4): every row of the grid is split by a 1D MRA along x into
// bands i = 1..L+1 (L details, then the residual approximation), each of those by an MRA along y
// into bands j = 1..L+1, and the (L+1)² components, which sum to the grid, are grouped into levels:
// component (i, j) belongs to level max(i, j) ("level 9 is the ninth row and ninth column, level 8
// the eighth row and column less level 9, …"). Each cell's feature vector is the value of the L+1
// level images at that cell.
// A consequence of the grouping: a texture coarse along either axis counts as coarse, e.g. a
// corrugation across x that is constant along y lands wholly in the residual level.
struct TextureParams {
  std::string wavelet = "db4"; // §2.2.1: Daubechies 4
  int levels = 8;              // L detail levels on each axis, L + 1 features (Figure 4: 8 + residual)
  // Symmetric by default, because it leaves the features of cells near a frame's border closest to
  // those the same cells get inside a larger surface: mirroring keeps the surface continuous at
  // the border, while periodization joins opposite borders, whose heights differ (residual tilt,
  // a rut at one side), into a step. Measured on 192 × 224 frames cut from pavement-like surfaces
  // (multi-scale texture, rut, tilt, bump; db4; 5 seeds), relative rms error of levels 2 / 3 / 4
  // at 4..8 cells from the border: 0.11 / 0.20 / 0.28 symmetric, 0.21 / 0.39 / 0.55
  // periodization; level 4 at 8..16 cells 0.30 against 0.38; level 1 alike (0.6 within 4 cells,
  // ≈ 0 beyond 8). In either mode level k feels the border within about 2^(k+1) cells, which a
  // matcher should keep in mind. Symmetric is also MATLAB's default extension, the paper's tool.
  Mode mode = Mode::Symmetric;
  // false: use at most dwtMaxLevel levels along each axis (see TextureFeatures::note). true:
  // decompose `levels` deep regardless, as MATLAB's wavedec does for the paper's nine levels on a
  // 640 × 512 frame; the levels past dwtMaxLevel are then dominated by the border extension.
  bool pastMaxLevel = false;
};

// Feature images, channel-major: one row-major plane per level, because the producing transform
// writes whole level images and per-level neighbourhood statistics (box sums, local energy) then
// run over contiguous memory; a cell's vector is a strided read of levels + 1 values.
struct TextureFeatures {
  int rows = 0, cols = 0;      // as the grid: cells along y and along x
  int levels = 0;              // L detail levels used on both axes; a cell has L + 1 features
  int requestedLevels = 0;     // TextureParams::levels
  int maxLevelRows = 0;        // dwtMaxLevel of a column (along y, `rows` samples)
  int maxLevelCols = 0;        // dwtMaxLevel of a row (along x, `cols` samples)
  std::string wavelet;         // e.g. "db4"
  Mode mode = Mode::Symmetric; // boundary mode used
  std::string note;            // why fewer levels than asked, or which levels are past dwtMaxLevel;
                               // empty when all is as asked
  std::vector<float> values;   // m, values[(k·rows + r)·cols + c]: level k + 1 at cell (r, c);
                               // k = levels is the residual approximation

  int features() const { return levels + 1; }
  float at(int r, int c, int k) const { return values[(static_cast<std::size_t>(k) * rows + r) * cols + c]; }
  // Level k + 1 (k = 0..levels) as a row-major rows × cols image.
  std::span<const float> plane(int k) const {
    const std::size_t n = static_cast<std::size_t>(rows) * cols;
    return {values.data() + k * n, n};
  }
  std::vector<float> cell(int r, int c) const; // the cell's levels + 1 features, finest first
};

// Throws pave::Error when the grid holds a NaN (an empty cell; fill holes first, as the raster
// step does by linear interpolation) or an infinite height, when rows · cols != z.size(), for an
// unknown wavelet or levels < 0. An empty grid gives empty features.
// Cost O(L · rows · cols · F): an 800 × 650 grid with db4 at its 6 levels takes about 20–30 ms on
// one core of the project's machine, after a first call has warmed the allocator.
TextureFeatures textureFeatures(const HeightGrid& grid, const TextureParams& params = {});

} // namespace pave
