// Two operations on a w × h grid of cells (row-major, index y·w + x) that the depth raster and the
// distress measures share.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

namespace pave::detail {

// The cells not `blocked` that reach the grid's edge through cells not blocked (a 4-connected flood
// fill): the outside of whatever the blocked cells enclose. 1 outside, 0 else.
template <class Blocked>
std::vector<std::uint8_t> floodFromEdge(std::int64_t w, std::int64_t h, Blocked blocked) {
  std::vector<std::uint8_t> outside(static_cast<std::size_t>(w * h), 0);
  std::vector<std::int64_t> todo;
  const auto reach = [&](std::int64_t x, std::int64_t y) {
    const auto q = static_cast<std::size_t>(y * w + x);
    if (!blocked(q) && !outside[q]) outside[q] = 1, todo.push_back(static_cast<std::int64_t>(q));
  };
  for (std::int64_t x = 0; x < w; ++x) reach(x, 0), reach(x, h - 1);
  for (std::int64_t y = 0; y < h; ++y) reach(0, y), reach(w - 1, y);
  while (!todo.empty()) {
    const std::int64_t q = todo.back();
    todo.pop_back();
    const std::int64_t x = q % w, y = q / w;
    if (x > 0) reach(x - 1, y);
    if (x + 1 < w) reach(x + 1, y);
    if (y > 0) reach(x, y - 1);
    if (y + 1 < h) reach(x, y + 1);
  }
  return outside;
}

// Chamfer 3-4 distances (in cells, within 8 % of Euclidean) in place: `dist` holds 0 at the sources
// and infinity elsewhere.
inline void chamferDistances(std::int64_t w, std::int64_t h, std::vector<float>& dist) {
  const auto relax = [&](std::int64_t x, std::int64_t y, std::int64_t dx, std::int64_t dy, float c) {
    const std::int64_t a = x + dx, b = y + dy;
    if (a < 0 || b < 0 || a >= w || b >= h) return;
    float& here = dist[static_cast<std::size_t>(y * w + x)];
    here = std::min(here, dist[static_cast<std::size_t>(b * w + a)] + c);
  };
  for (std::int64_t y = 0; y < h; ++y)
    for (std::int64_t x = 0; x < w; ++x)
      relax(x, y, -1, 0, 1.0f), relax(x, y, 0, -1, 1.0f), relax(x, y, -1, -1, 4.0f / 3),
          relax(x, y, 1, -1, 4.0f / 3);
  for (std::int64_t y = h; y-- > 0;)
    for (std::int64_t x = w; x-- > 0;)
      relax(x, y, 1, 0, 1.0f), relax(x, y, 0, 1, 1.0f), relax(x, y, 1, 1, 4.0f / 3),
          relax(x, y, -1, 1, 4.0f / 3);
}

} // namespace pave::detail
