// The distress points by verticality (UAV paper §3.3, Fig. 8): the threshold read from the CDF of
// the road's verticality, and the road points above it.
#include "pave/surface.hpp"

#include <algorithm>
#include <cstddef>

namespace pave {

std::optional<float> verticalityCdfThreshold(std::span<const float> verticality,
                                             std::span<const std::uint8_t> road, double probability) {
  std::vector<float> v;
  for (std::size_t i = 0; i < verticality.size(); ++i)
    if (road[i]) v.push_back(verticality[i]);
  if (v.empty()) return std::nullopt;
  // The CDF reaches `probability` at the k-th smallest value: a selection, not a sort.
  const auto at =
      static_cast<std::size_t>(std::clamp(probability, 0.0, 1.0) * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(at), v.end());
  return v[at];
}

std::vector<std::uint8_t> verticalityCandidates(std::span<const float> verticality,
                                                std::span<const std::uint8_t> road, double threshold) {
  std::vector<std::uint8_t> out(verticality.size(), 0);
  for (std::size_t i = 0; i < verticality.size(); ++i)
    if (road[i] && verticality[i] > threshold) out[i] = 1;
  return out;
}

} // namespace pave
