// Private to src/synth/: what the sensors of patches and sections share on their sample grids.
#pragma once

#include <cstdint>
#include <vector>

namespace pave::synth::detail {

// Unit-variance Gaussian noise on an nx × ny grid (row-major), correlated over `correlation` samples (the
// σ of its Gaussian autocorrelation; below 0.5 it is white): white noise drawn per node from the seed,
// blurred by a separable Gaussian on a grid padded by the kernel's reach (no border effects).
std::vector<float> correlatedNoise(int nx, int ny, double correlation, std::uint64_t seed);

// Normalised convolution by a separable Gaussian of σ `sigma` samples over the samples where ok ≠ 0
// (a sensor's matching or fusion window): values elsewhere are left as they are. σ below 0.35: no change.
void smoothGrid(std::vector<double>& values, const std::vector<std::uint8_t>& ok, int nx, int ny,
                double sigma);

// Missing samples in clusters, like a sensor's holes: discs of radius 0.5–1.5 × meanRadius samples,
// dropped at a density (thinned by each disc centre's rate) that leaves a sample missing with
// probability rate[k] where the rate is locally constant. rate is per sample, nx × ny; 1 = missing.
std::vector<std::uint8_t> holeMask(int nx, int ny, const std::vector<float>& rate, double meanRadius,
                                   std::uint64_t seed);

} // namespace pave::synth::detail
