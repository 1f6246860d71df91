// One level of the DWT and its inverse along the leading axis of a block of signals, the kernels
// under the 1D functions (width 1) and the 2D texture features (width = a chunk of columns, so the
// inner loops run over contiguous memory). Private to the library.
#pragma once

#include "pave/wavelet.hpp"

#include <cstddef>
#include <span>
#include <vector>

namespace pave::wavelet_detail {

// n samples along the transformed axis; sample i is the `width` contiguous values at
// data + i·stride. A 1D signal is a block of width 1 and stride 1.
struct ConstBlock {
  const double* data;
  std::size_t n, width, stride;
  const double* sample(std::size_t i) const { return data + i * stride; }
};
struct Block {
  double* data;
  std::size_t n, width, stride;
  double* sample(std::size_t i) const { return data + i * stride; }
  operator ConstBlock() const { return {data, n, width, stride}; }
};

// Samples one synthesis step makes from nc coefficients (pywt.idwt): 2·nc − F + 2, or 2·nc for
// periodization; the next finer band has this many or one fewer (waverec trims the extra one).
std::size_t synthesisLength(std::size_t nc, int filterLength, Mode mode);

// One analysis step with one decomposition filter (decLo or decHi): out.n must be
// dwtCoeffLength(in.n, filter length, mode).
void analyse(ConstBlock in, std::span<const double> decFilter, Mode mode, Block out);

// One synthesis step from an approximation band, a detail band or both (null = a band of zeros,
// as pywt.mra reconstructs one band alone); both must have the same length. Writes the first
// out.n ≤ synthesisLength(band length) samples.
void synthesise(const ConstBlock* approx, const ConstBlock* detail, const Wavelet& wavelet, Mode mode,
                Block out);

// lengths[j] = samples of the approximation a_j for j = 0..levels (lengths[0] = n).
std::vector<std::size_t> bandLengths(std::size_t n, int filterLength, Mode mode, int levels);

// Working memory of the cascades below, reused from chunk to chunk by one thread so that a large
// transform does not allocate (and page-fault) per column chunk. Holds no results.
struct Scratch {
  using Buffer = std::vector<double>; // see texture.cpp, Image
  Buffer buf[3];                      // the kernels' own
  Buffer result;                      // free for the caller
};

// The approximation coefficients a_L (a.n = lengths[L], L = lengths.size() − 1) reconstructed
// alone through L synthesis steps to lengths[0] samples, trimmed at each step as waverec trims.
// Uses scratch.buf[1] and buf[2].
void approximationFromCoefficients(ConstBlock a, std::span<const std::size_t> lengths, const Wavelet& wavelet,
                                   Mode mode, Block out, Scratch& scratch);

// The approximation at `levels` reconstructed alone to the block's length: the sum of the MRA
// bands coarser than `levels` (pywt.mra's approximation band at that level). out.n = in.n; out
// may be `in` itself.
void approximationAlone(ConstBlock in, const Wavelet& wavelet, Mode mode, int levels, Block out,
                        Scratch& scratch);

} // namespace pave::wavelet_detail
