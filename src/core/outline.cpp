#include "core/outline.hpp"

#include <cassert>

namespace pave::detail {

std::vector<CellRing> traceCellBoundary(std::span<const std::uint8_t> occupied, std::int64_t w,
                                        std::int64_t h) {
  assert(static_cast<std::int64_t>(occupied.size()) == w * h);
  const auto at = [&](std::int64_t x, std::int64_t y) {
    return x >= 0 && y >= 0 && x < w && y < h && occupied[static_cast<std::size_t>(y * w + x)] != 0;
  };
  // Per cell corner (vertex), the boundary edges leaving it: bit d for direction d (+x, +y, −x, −y).
  const std::int64_t W = w + 1, H = h + 1;
  std::vector<std::uint8_t> exists(static_cast<std::size_t>(W * H), 0), used(exists.size(), 0);
  const auto vid = [W](std::int64_t x, std::int64_t y) { return static_cast<std::size_t>(y * W + x); };
  for (std::int64_t y = 0; y < h; ++y)
    for (std::int64_t x = 0; x < w; ++x) {
      if (!occupied[static_cast<std::size_t>(y * w + x)]) continue;
      if (!at(x, y - 1)) exists[vid(x, y)] |= 1;         // bottom edge, +x
      if (!at(x + 1, y)) exists[vid(x + 1, y)] |= 2;     // right edge, +y
      if (!at(x, y + 1)) exists[vid(x + 1, y + 1)] |= 4; // top edge, −x
      if (!at(x - 1, y)) exists[vid(x, y + 1)] |= 8;     // left edge, −y
    }
  constexpr int dx[4] = {1, 0, -1, 0}, dy[4] = {0, 1, 0, -1};
  std::vector<CellRing> rings;
  for (std::int64_t vy = 0; vy < H; ++vy)
    for (std::int64_t vx = 0; vx < W; ++vx)
      for (int d = 0; d < 4 && exists[vid(vx, vy)]; ++d) {
        if (!(exists[vid(vx, vy)] & (1 << d)) || (used[vid(vx, vy)] & (1 << d))) continue;
        CellRing ring;
        std::int64_t cx = vx, cy = vy;
        int cd = d;
        do {
          used[vid(cx, cy)] |= static_cast<std::uint8_t>(1 << cd);
          ring.points.emplace_back(static_cast<double>(cx) + 0.5 * dx[cd],
                                   static_cast<double>(cy) + 0.5 * dy[cd]);
          cx += dx[cd], cy += dy[cd];
          const std::uint8_t out = exists[vid(cx, cy)];
          const int right = (cd + 3) % 4;
          if (out & (1 << right)) {
            cd = right; // a saddle (two ways out) or a right turn
          } else {
            int next = 0;
            while (!(out & (1 << next))) ++next;
            cd = next;
          }
        } while (!(cx == vx && cy == vy && cd == d));
        const std::size_t m = ring.points.size();
        for (std::size_t i = 0; i < m; ++i) {
          const Eigen::Vector2d &a = ring.points[i], &b = ring.points[(i + 1) % m];
          ring.area += (a.x() * b.y() - b.x() * a.y()) / 2;
        }
        rings.push_back(std::move(ring));
      }
  return rings;
}

} // namespace pave::detail
