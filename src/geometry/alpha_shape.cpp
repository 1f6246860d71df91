// The alpha-shape (concave) hull: a morphological closing of discs around the points, traced.
#include "pave/geometry.hpp"

#include "core/outline.hpp"
#include "pave/core.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace pave {

std::vector<std::vector<Eigen::Vector2d>> alphaShape(std::span<const Eigen::Vector2d> points,
                                                     const AlphaShapeParams& p) {
  std::vector<std::vector<Eigen::Vector2d>> rings;
  if (points.empty()) return rings;
  if (!(p.alpha > 0)) throw Error("hull", {}, {}, "alpha must be positive");
  const double cell = p.cell > 0 ? p.cell : p.alpha / 4;
  const int r = std::max(1, static_cast<int>(std::lround(p.alpha / cell)));
  Eigen::AlignedBox2d box;
  for (const auto& q : points) box.extend(q);
  const int pad = 2 * r + 2;
  const auto W = static_cast<std::int64_t>(std::floor(box.sizes().x() / cell)) + 1 + 2 * pad;
  const auto H = static_cast<std::int64_t>(std::floor(box.sizes().y() / cell)) + 1 + 2 * pad;
  if (W * H > 200'000'000) throw Error("hull", {}, {}, "alpha shape raster too large: use a larger cell");
  const double x0 = box.min().x() - pad * cell, y0 = box.min().y() - pad * cell;
  std::vector<std::uint8_t> seed(static_cast<std::size_t>(W * H), 0), grown(seed.size(), 0),
      closed(seed.size(), 0);
  const auto at = [W](std::int64_t i, std::int64_t j) { return static_cast<std::size_t>(j * W + i); };
  for (const auto& q : points)
    seed[at(static_cast<std::int64_t>((q.x() - x0) / cell), static_cast<std::int64_t>((q.y() - y0) / cell))] =
        1;
  // The erosion's disc is the open one: on a raster, the union of closed discs around points a few
  // cells apart is scalloped by a cell, which the closed disc would carve into the outline.
  std::vector<std::pair<int, int>> disc, erosion;
  for (int dj = -r; dj <= r; ++dj)
    for (int di = -r; di <= r; ++di) {
      if (di * di + dj * dj <= r * r) disc.emplace_back(di, dj);
      if (di * di + dj * dj < r * r) erosion.emplace_back(di, dj);
    }
  for (std::int64_t j = 0; j < H; ++j)
    for (std::int64_t i = 0; i < W; ++i)
      if (seed[at(i, j)])
        for (auto [di, dj] : disc) grown[at(i + di, j + dj)] = 1;
  for (std::int64_t j = r; j < H - r; ++j)
    for (std::int64_t i = r; i < W - r; ++i) {
      if (!grown[at(i, j)]) continue;
      bool all = true;
      for (auto [di, dj] : erosion)
        if (!grown[at(i + di, j + dj)]) {
          all = false;
          break;
        }
      closed[at(i, j)] = all ? 1 : 0;
    }
  // The outer rings of the closed region (holes left out), largest first, in metres.
  std::vector<detail::CellRing> traced = detail::traceCellBoundary(closed, W, H);
  std::erase_if(traced, [](const detail::CellRing& ring) { return !(ring.area > 0); });
  std::stable_sort(traced.begin(), traced.end(),
                   [](const auto& a, const auto& b) { return a.area > b.area; });
  for (detail::CellRing& ring : traced) {
    for (Eigen::Vector2d& q : ring.points) q = Eigen::Vector2d(x0 + q.x() * cell, y0 + q.y() * cell);
    rings.push_back(std::move(ring.points));
  }
  return rings;
}

} // namespace pave
