// The outline of a region of raster cells, for the footprints of distresses and the concave hull of
// the road surface.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <span>
#include <vector>

namespace pave::detail {

struct CellRing {
  std::vector<Eigen::Vector2d> points; // in cell units: cell (x, y) spans [x, x + 1] × [y, y + 1]
  double area = 0;                     // signed, in cells: positive counter-clockwise (an outer ring)
};

// The boundary of the occupied cells of a w × h row-major raster (occupied[y·w + x] ≠ 0), traced
// into closed rings with the region on their left: outer rings counter-clockwise, holes clockwise.
// Two cells that meet at a corner only are one region (the ring turns right there). The points are
// the midpoints of the boundary's cell edges: the marching-squares contour of the occupancy sampled
// at the cell centres. Rings in the order of their first edge, row by row.
std::vector<CellRing> traceCellBoundary(std::span<const std::uint8_t> occupied, std::int64_t w,
                                        std::int64_t h);

} // namespace pave::detail
