// Points sorted into a uniform grid of cells, for fixed-radius neighbour search in O(n) expected
// time. Private to the segment module.
//
// Cells are keyed by (column, iz), a column being one (ix, iy); the points are stably sorted by key
// (LSD radix sort), so that a cell's points are contiguous and in input order, and so are the cells
// iz − r … iz + r of one column: the cells within r of a cell are at most (2r + 1)² contiguous runs
// of cells (2r + 1 in 2D, where the columns iy − r … iy + r are adjacent too). Only occupied cells
// are stored, so memory is O(n) whatever the extent; the neighbour columns of a run of columns are
// found by cursors that only move forward, without hashing or searching.
#pragma once

#include "pave/cluster.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace pave::detail {

// Cells [begin, end), contiguous in the grid's cell order.
struct CellRun {
  std::uint32_t begin = 0, end = 0;
};

// A cell and the runs of cells within `reach` cells of it (Chebyshev distance, itself included).
struct CellNeighbourhood {
  static constexpr int kMaxReach = 2;
  std::uint32_t cell = 0;
  std::array<CellRun, (2 * kMaxReach + 1) * (2 * kMaxReach + 1)> runs;
  int count = 0; // runs used
};

class CellGrid {
public:
  // Cells of side `cell` (m). Throws pave::Error for a non-finite coordinate, spans of different
  // lengths, more points than 32-bit indices hold, or an extent of more than 2³¹ cells on an axis.
  CellGrid(const PointsView& points, double cell);

  std::size_t size() const { return order_.size(); }
  int dimensions() const { return zs_.empty() ? 2 : 3; }
  double cell() const { return cell_; }
  std::size_t columns() const { return columnKey_.size(); }
  std::size_t cells() const { return cellIz_.size(); }
  std::int64_t maxReach() const { return std::max({nx_, ny_, nz_}); } // a reach that covers every cell

  // Sorted position → input index, and the coordinates (m) in sorted order.
  const std::vector<std::uint32_t>& order() const { return order_; }
  const double* xs() const { return xs_.data(); }
  const double* ys() const { return ys_.data(); }
  const double* zs() const { return zs_.data(); }
  // The points of cell k are the sorted positions [cellStart(k), cellStart(k + 1)).
  std::uint32_t cellStart(std::uint32_t k) const { return cellStart_[k]; }

  // Calls f(const CellNeighbourhood&) for every cell k with wanted(k), in parallel over columns,
  // with the runs of cells within `reach` ≤ CellNeighbourhood::kMaxReach; f must be safe to call
  // concurrently. With Half::Forward, only the runs of cells after k (for visiting each pair of
  // cells once); a run may still hold cells before k, at its start.
  enum class Half : std::uint8_t { Both, Forward };
  template <class Wanted, class F> void forEachCell(int reach, Half half, Wanted&& wanted, F&& f) const {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, columns(), 128),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        visitColumns(r.begin(), r.end(), reach, half, wanted, f);
                      });
  }

  // Calls f(sorted position) for every point in the cells within `reach` cells (Chebyshev) of the
  // cell of the point at sorted position `s`: all the points within reach · cell() of it, and more.
  template <class F> void forEachPointNear(std::uint32_t s, std::int64_t reach, F&& f) const;

  // The cell (ix, iy, iz) of a point, clamped to the grid.
  std::array<std::int64_t, 3> cellOf(double x, double y, double z) const;

private:
  static constexpr int kRows = 2 * CellNeighbourhood::kMaxReach + 1;
  using Cursors = std::array<std::size_t, kRows>;
  // The neighbour columns of a column: row ix + dx holds the columns [first[j], last[j]),
  // j = dx + reach, whose cells lie between izLo[j] and izHi[j]; rows[0 … rowCount) are the rows
  // with a column, the middle row first: its points are the nearest, so that a count of neighbours
  // can stop early.
  struct ColumnWindow {
    std::array<std::size_t, kRows> first{}, last{};
    std::array<std::int64_t, kRows> izLo{}, izHi{};
    std::array<int, kRows> rows{};
    int rowCount = 0;
  };

  // The grid's corner and extent over the points' box. Throws as the constructor.
  void placeCells(const PointsView& points);
  // The window of column c; cursor[j] only moves forward, from one column of a run to the next.
  ColumnWindow windowOf(std::size_t c, int reach, Half half, Cursors& cursor) const;
  // The runs of cells within `reach` of cell k of the window's column.
  CellNeighbourhood neighbourhoodOf(std::uint32_t k, const ColumnWindow& w, int reach) const;
  template <class Wanted, class F>
  void visitColumns(std::size_t begin, std::size_t end, int reach, Half half, Wanted& wanted, F& f) const;
  // The first column whose key is at least that of (ix, max(iy, 0)).
  std::size_t firstColumnFrom(std::int64_t ix, std::int64_t iy) const;

  double cell_ = 0, inverseCell_ = 0;
  double x0_ = 0, y0_ = 0, z0_ = 0; // m, the grid corner (least coordinates)
  std::int64_t nx_ = 1, ny_ = 1, nz_ = 1;
  std::vector<std::uint32_t> order_;
  std::vector<double> xs_, ys_, zs_;
  std::vector<std::uint64_t> columnKey_;  // ix · ny + iy, ascending
  std::vector<std::uint32_t> columnCell_; // first cell of each column, plus the end
  std::vector<std::uint32_t> cellIz_;     // iz of each cell, ascending within a column
  std::vector<std::uint32_t> cellStart_;  // first sorted position of each cell, plus the end
};

inline CellGrid::ColumnWindow CellGrid::windowOf(std::size_t c, int reach, Half half, Cursors& cursor) const {
  const std::size_t columns = columnKey_.size();
  const auto ix = static_cast<std::int64_t>(columnKey_[c] / static_cast<std::uint64_t>(ny_));
  const auto iy = static_cast<std::int64_t>(columnKey_[c]) - ix * ny_;
  ColumnWindow w;
  for (int step = 0; step <= 2 * reach; ++step) {
    // Rows reach, reach + 1, reach − 1, … (Both), or reach … 2·reach (Forward).
    const int j = half == Half::Forward ? reach + step : reach + (step % 2 ? (step + 1) / 2 : -step / 2);
    if (j > 2 * reach) break;
    const std::int64_t row = ix + j - reach;
    if (row < 0 || row >= nx_) continue;
    const std::int64_t fromIy = half == Half::Forward && j == reach ? iy : iy - reach;
    const auto lo = static_cast<std::uint64_t>(row * ny_ + std::max<std::int64_t>(fromIy, 0));
    const auto hi = static_cast<std::uint64_t>(row * ny_ + std::min<std::int64_t>(iy + reach, ny_ - 1));
    std::size_t& cur = cursor[j];
    while (cur != columns && columnKey_[cur] < lo) ++cur;
    std::size_t stop = cur;
    w.izLo[j] = std::numeric_limits<std::int64_t>::max();
    w.izHi[j] = std::numeric_limits<std::int64_t>::min();
    for (; stop != columns && columnKey_[stop] <= hi; ++stop) {
      w.izLo[j] = std::min<std::int64_t>(w.izLo[j], cellIz_[columnCell_[stop]]);
      w.izHi[j] = std::max<std::int64_t>(w.izHi[j], cellIz_[columnCell_[stop + 1] - 1]);
    }
    w.first[j] = cur;
    w.last[j] = stop;
    if (cur != stop) w.rows[w.rowCount++] = j;
  }
  return w;
}

inline CellNeighbourhood CellGrid::neighbourhoodOf(std::uint32_t k, const ColumnWindow& w, int reach) const {
  CellNeighbourhood nb;
  nb.cell = k;
  const std::int64_t iz = cellIz_[k];
  const auto add = [&nb](std::uint32_t from, std::uint32_t to) {
    if (from == to) return;
    if (nb.count > 0 && nb.runs[nb.count - 1].end == from)
      nb.runs[nb.count - 1].end = to;
    else
      nb.runs[nb.count++] = {from, to};
  };
  for (int r = 0; r < w.rowCount; ++r) {
    const int j = w.rows[r];
    if (w.izLo[j] >= iz - reach && w.izHi[j] <= iz + reach) { // the whole row is near: one run
      add(columnCell_[w.first[j]], columnCell_[w.last[j]]);
      continue;
    }
    for (std::size_t c2 = w.first[j]; c2 != w.last[j]; ++c2) {
      std::uint32_t from = columnCell_[c2];
      const std::uint32_t end2 = columnCell_[c2 + 1];
      while (from != end2 && cellIz_[from] < iz - reach) ++from;
      std::uint32_t to = from;
      while (to != end2 && cellIz_[to] <= iz + reach) ++to;
      add(from, to);
    }
  }
  return nb;
}

template <class Wanted, class F>
void CellGrid::visitColumns(std::size_t begin, std::size_t end, int reach, Half half, Wanted& wanted,
                            F& f) const {
  const auto ncols = static_cast<std::uint64_t>(ny_);
  // cursor[j]: the first column of row ix + j − reach not before the current window.
  Cursors cursor{};
  const auto ix0 = static_cast<std::int64_t>(columnKey_[begin] / ncols);
  const auto iy0 = static_cast<std::int64_t>(columnKey_[begin] % ncols);
  for (int j = 0; j <= 2 * reach; ++j) cursor[j] = firstColumnFrom(ix0 + j - reach, iy0 - reach);
  for (std::size_t c = begin; c != end; ++c) {
    const ColumnWindow w = windowOf(c, reach, half, cursor);
    for (std::uint32_t k = columnCell_[c]; k != columnCell_[c + 1]; ++k)
      if (wanted(k)) f(neighbourhoodOf(k, w, reach));
  }
}

template <class F> void CellGrid::forEachPointNear(std::uint32_t s, std::int64_t reach, F&& f) const {
  const auto [ix, iy, iz] = cellOf(xs_[s], ys_[s], zs_.empty() ? 0.0 : zs_[s]);
  for (std::int64_t row = std::max<std::int64_t>(ix - reach, 0); row <= std::min(ix + reach, nx_ - 1);
       ++row) {
    const auto hi = static_cast<std::uint64_t>(row * ny_ + std::min(iy + reach, ny_ - 1));
    for (std::size_t c = firstColumnFrom(row, iy - reach); c != columnKey_.size() && columnKey_[c] <= hi; ++c)
      for (std::uint32_t k = columnCell_[c]; k != columnCell_[c + 1]; ++k) {
        const std::int64_t kz = cellIz_[k];
        if (kz < iz - reach || kz > iz + reach) continue;
        for (std::uint32_t t = cellStart_[k]; t != cellStart_[k + 1]; ++t) f(t);
      }
  }
}

} // namespace pave::detail
