// 2D wavelet texture features (structured_light_rutting.txt §2.2.1, Figure 4).
//
// With R_i the MRA bands of the rows (along x) and C_j those of the columns (along y), level k is
// the sum of the components C_j R_i G with max(i, j) = k. Both MRAs are linear and act on
// different axes, so with P_k = Σ_{i ≤ k} (band i) = I − A_k (A_k: the level-k approximation
// reconstructed alone)
//     S_k = Σ_{i, j ≤ k} C_j R_i G = P^y_k P^x_k G,   level k = S_k − S_{k−1},   S_0 = 0, S_{L+1} = G,
// and, expanding, with a^x_k, a^y_k the approximation coefficients and Y^x_k, Y^y_k their
// reconstruction alone (A_k = Y_k a_k), and since operators on different axes commute,
//     S_k = G − T_k,   T_k = X_k + Y_k,   X_k = Y^x_k (a^x_k G − A^y_k a^x_k G),   Y_k = Y^y_k a^y_k G,
// so level k = T_{k−1} − T_k (T_0 = G) and the residual level L+1 = T_L.
// The forward cascades of G run once; per level k there remain one full-size reconstruction along
// each axis and a projection of the small a^x_k G (cols / 2^k wide), instead of (L+1)² images.
#include "wavelet/kernel.hpp"

#include <tbb/blocked_range.h>
#include <tbb/blocked_range2d.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace pave {
namespace {

using wavelet_detail::Block;
using wavelet_detail::ConstBlock;
using Scratches = tbb::enumerable_thread_specific<wavelet_detail::Scratch>;

// Columns of an image one task transforms at a time: a chunk's filter taps stay in L1 and the
// inner loops vectorise. Fixed, so results do not depend on the thread count.
constexpr std::size_t kChunk = 64;

// An n × w row-major image; the transforms run along its leading axis (n), over chunks of w.
struct Image {
  std::size_t n = 0, w = 0;
  // The standard allocator: glibc, tuned by pave::retainFreedMemory, keeps freed blocks for the
  // next frame, where TBB's scalable allocator gave them back to the kernel. On the project's
  // virtual machine fresh pages cost more than the transform (a fresh 32 MB ≈ 90 ms of page
  // faults, the whole 800 × 650 transform ≈ 18 ms): the stitch's features stage took 0.42 s a
  // section with TBB's allocator, 0.18 s with this one.
  std::vector<double> v;
  // Keeps the allocation when shrinking, so that one buffer serves every level.
  void reshape(std::size_t rows, std::size_t width) {
    n = rows, w = width;
    v.resize(n * w);
  }
  ConstBlock chunk(std::size_t c0, std::size_t cw) const { return {v.data() + c0, n, cw, w}; }
  Block chunk(std::size_t c0, std::size_t cw) { return {v.data() + c0, n, cw, w}; }
};

// Calls op(c0, cw, scratch) for the column chunks [c0, c0 + cw) of a width-w image, in parallel.
template <class Op> void byChunks(std::size_t w, Scratches& scratches, const Op& op) {
  const std::size_t chunks = (w + kChunk - 1) / kChunk;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, chunks),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      auto& scratch = scratches.local();
                      for (std::size_t chunk = range.begin(); chunk != range.end(); ++chunk)
                        op(chunk * kChunk, std::min(kChunk, w - chunk * kChunk), scratch);
                    });
}

struct Cascade {
  std::vector<Image> approx;        // approx[j − 1] = a_j along the leading axis, j = 1..L
  std::vector<std::size_t> lengths; // lengths[j] = samples of a_j, lengths[0] = the input's
};

Cascade forwardCascade(const Image& in, const Wavelet& wavelet, Mode mode, int levels, Scratches& scratches) {
  Cascade c;
  c.approx.resize(static_cast<std::size_t>(levels));
  c.lengths = wavelet_detail::bandLengths(in.n, wavelet.length(), mode, levels);
  for (std::size_t j = 1; j <= c.approx.size(); ++j) {
    const Image& prev = j == 1 ? in : c.approx[j - 2];
    Image& a = c.approx[j - 1];
    a.reshape(c.lengths[j], in.w);
    byChunks(a.w, scratches, [&](std::size_t c0, std::size_t cw, wavelet_detail::Scratch&) {
      wavelet_detail::analyse(prev.chunk(c0, cw), wavelet.decLo, mode, a.chunk(c0, cw));
    });
  }
  return c;
}

// out = Y_k a: coefficients a (a.n = lengths[k]) reconstructed alone to lengths[0] samples.
void reconstructAlone(const Image& a, std::span<const std::size_t> lengths, const Wavelet& wavelet, Mode mode,
                      Image& out, Scratches& scratches) {
  out.reshape(lengths[0], a.w);
  byChunks(a.w, scratches, [&](std::size_t c0, std::size_t cw, wavelet_detail::Scratch& scratch) {
    wavelet_detail::approximationFromCoefficients(a.chunk(c0, cw), lengths, wavelet, mode, out.chunk(c0, cw),
                                                  scratch);
  });
}

// img −= A_k img along the leading axis.
void subtractApproximation(Image& img, int k, const Wavelet& wavelet, Mode mode, Scratches& scratches) {
  byChunks(img.w, scratches, [&](std::size_t c0, std::size_t cw, wavelet_detail::Scratch& scratch) {
    auto& approx = scratch.result;
    approx.resize(img.n * cw);
    wavelet_detail::approximationAlone(img.chunk(c0, cw), wavelet, mode, k,
                                       Block{approx.data(), img.n, cw, cw}, scratch);
    for (std::size_t i = 0; i < img.n; ++i) {
      double* dst = img.v.data() + i * img.w + c0;
      for (std::size_t c = 0; c < cw; ++c) dst[c] -= approx[i * cw + c];
    }
  });
}

// out = inᵀ, in blocks that stay in cache.
void transpose(const Image& in, Image& out) {
  constexpr std::size_t B = 32;
  out.reshape(in.w, in.n);
  for (std::size_t r0 = 0; r0 < in.n; r0 += B)
    for (std::size_t c0 = 0; c0 < in.w; c0 += B)
      for (std::size_t r = r0; r < std::min(in.n, r0 + B); ++r)
        for (std::size_t c = c0; c < std::min(in.w, c0 + B); ++c) out.v[c * in.n + r] = in.v[r * in.w + c];
}

void checkGrid(const HeightGrid& grid) {
  if (grid.rows < 0 || grid.cols < 0 ||
      grid.z.size() != static_cast<std::size_t>(grid.rows) * static_cast<std::size_t>(grid.cols))
    throw Error("wavelet", "", "",
                "grid of " + std::to_string(grid.rows) + " x " + std::to_string(grid.cols) + " cells holds " +
                    std::to_string(grid.z.size()) + " heights");
  const auto bad = std::find_if(grid.z.begin(), grid.z.end(), [](float v) { return !std::isfinite(v); });
  if (bad == grid.z.end()) return;
  const auto i = static_cast<std::size_t>(bad - grid.z.begin());
  const auto empty = std::count_if(grid.z.begin(), grid.z.end(), [](float v) { return std::isnan(v); });
  const std::string place =
      "cell (" + std::to_string(i / grid.cols) + ", " + std::to_string(i % grid.cols) + ")";
  if (std::isnan(*bad))
    throw Error("wavelet", "", place,
                std::to_string(empty) + " of " + std::to_string(grid.z.size()) +
                    " cells are empty (NaN); fill holes before the transform");
  throw Error("wavelet", "", place, "height is infinite");
}

std::string levelNote(const TextureFeatures& f) {
  const std::string size = std::to_string(f.rows) + " x " + std::to_string(f.cols);
  const std::string limits = "dwtMaxLevel " + std::to_string(f.maxLevelRows) + " along y, " +
                             std::to_string(f.maxLevelCols) + " along x";
  const int allowed = std::min(f.maxLevelRows, f.maxLevelCols);
  if (f.levels < f.requestedLevels)
    return f.wavelet + " allows " + std::to_string(f.levels) + " levels on this " + size + " grid (" +
           limits + "), " + std::to_string(f.requestedLevels) +
           " requested: " + std::to_string(f.features()) + " features per cell instead of " +
           std::to_string(f.requestedLevels + 1);
  if (f.levels > allowed)
    return "levels " + std::to_string(allowed + 1) + ".." + std::to_string(f.levels) + " of " + f.wavelet +
           " exceed " + limits + " on this " + size +
           " grid: those bands are dominated by the border extension";
  return {};
}

} // namespace

std::vector<float> TextureFeatures::cell(int r, int c) const {
  std::vector<float> v(static_cast<std::size_t>(features()));
  for (int k = 0; k < features(); ++k) v[static_cast<std::size_t>(k)] = at(r, c, k);
  return v;
}

TextureFeatures textureFeatures(const HeightGrid& grid, const TextureParams& params) {
  checkGrid(grid);
  if (params.levels < 0)
    throw Error("wavelet", "", "", "levels must be >= 0, got " + std::to_string(params.levels));
  const Wavelet wavelet = waveletByName(params.wavelet);

  TextureFeatures f;
  f.rows = grid.rows;
  f.cols = grid.cols;
  f.wavelet = wavelet.name;
  f.mode = params.mode;
  f.requestedLevels = params.levels;
  if (grid.empty()) return f;
  const auto rows = static_cast<std::size_t>(grid.rows), cols = static_cast<std::size_t>(grid.cols);
  f.maxLevelRows = dwtMaxLevel(rows, wavelet.length());
  f.maxLevelCols = dwtMaxLevel(cols, wavelet.length());
  f.levels = params.pastMaxLevel ? params.levels : std::min({params.levels, f.maxLevelRows, f.maxLevelCols});
  f.note = levelNote(f);

  const std::size_t n = rows * cols;
  const int L = f.levels;
  const Mode mode = params.mode;
  f.values.resize(static_cast<std::size_t>(L + 1) * n);
  Scratches scratches;
  Image g, alongX, alongY, coarse;
  g.reshape(rows, cols);
  std::copy(grid.z.begin(), grid.z.end(), g.v.begin());
  transpose(g, alongX); // Gᵀ: x becomes the leading axis
  Cascade ax = forwardCascade(alongX, wavelet, mode, L, scratches);
  const Cascade ay = forwardCascade(g, wavelet, mode, L, scratches);
  auto& t = g.v; // T_{k−1}, from T_0 = G
  for (int k = 1; k <= L; ++k) {
    const auto K = static_cast<std::size_t>(k);
    // a^x_k G − A^y_k a^x_k G on the small coefficient image (in place of a^x_k G, not needed
    // again), reconstructed along x to X_k (transposed, in alongX); Y_k in alongY.
    Image& small = ax.approx[K - 1];
    transpose(small, coarse);
    subtractApproximation(coarse, k, wavelet, mode, scratches);
    transpose(coarse, small);
    reconstructAlone(small, std::span(ax.lengths).first(K + 1), wavelet, mode, alongX, scratches);
    reconstructAlone(ay.approx[K - 1], std::span(ay.lengths).first(K + 1), wavelet, mode, alongY, scratches);
    float* level = f.values.data() + (K - 1) * n;
    tbb::parallel_for(tbb::blocked_range2d<std::size_t>(0, rows, 32, 0, cols, 32),
                      [&](const tbb::blocked_range2d<std::size_t>& tile) {
                        // alongX is read transposed, which a tile keeps in cache.
                        for (std::size_t r = tile.rows().begin(); r != tile.rows().end(); ++r) {
                          const double* xT = alongX.v.data() + r;
                          for (std::size_t c = tile.cols().begin(); c != tile.cols().end(); ++c) {
                            const std::size_t i = r * cols + c;
                            const double tk = xT[c * rows] + alongY.v[i];
                            level[i] = static_cast<float>(t[i] - tk);
                            t[i] = tk;
                          }
                        }
                      });
  }
  float* residual = f.values.data() + static_cast<std::size_t>(L) * n; // level L+1: G − S_L = T_L
  std::transform(t.begin(), t.end(), residual, [](double v) { return static_cast<float>(v); });
  return f;
}

} // namespace pave
