#include "cluster/cell_grid.hpp"

#include <tbb/parallel_reduce.h>

#include <bit>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

namespace pave::detail {

namespace {

constexpr std::int64_t kMaxCellsPerAxis = std::int64_t{1} << 31;

struct Box {
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  bool finite = true;
  std::size_t firstBad = std::numeric_limits<std::size_t>::max();
};

Box boxOf(const PointsView& points) {
  const int dims = points.dimensions();
  const std::span<const double> axis[3] = {points.x, points.y, points.z};
  return tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, points.size(), 16384), Box{},
      [&](const tbb::blocked_range<std::size_t>& r, Box b) {
        for (int a = 0; a < dims; ++a)
          for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const double v = axis[a][i];
            if (!std::isfinite(v)) b.firstBad = std::min(b.firstBad, i);
            b.lo[a] = std::min(b.lo[a], v);
            b.hi[a] = std::max(b.hi[a], v);
          }
        return b;
      },
      [&](Box a, const Box& b) {
        for (int k = 0; k < 3; ++k)
          a.lo[k] = std::min(a.lo[k], b.lo[k]), a.hi[k] = std::max(a.hi[k], b.hi[k]);
        a.firstBad = std::min(a.firstBad, b.firstBad);
        return a;
      });
}

// A point's place in the sort: the key is (column, iz), compared as column · 2^izBits + iz.
struct Entry {
  std::uint64_t column;
  std::uint32_t iz;
  std::uint32_t index;
};

// Stable LSD radix sort of the entries on the izBits + columnBits bits of their key. Each pass
// counts and scatters slices of the entries in parallel; the slices are placed in order, so the
// result is the same whatever the number of threads.
void radixSort(std::vector<Entry>& entries, int izBits, int columnBits) {
  // Digits of at most 12 bits (a 16 KiB histogram), as few passes as that allows.
  const int bits = izBits + columnBits;
  const int passes = (bits + 11) / 12;
  if (passes == 0) return;
  const int digitBits = (bits + passes - 1) / passes;
  const std::uint64_t mask = (std::uint64_t{1} << digitBits) - 1;
  const std::size_t buckets = std::size_t{1} << digitBits;
  const std::size_t n = entries.size();
  const std::size_t slices = std::clamp<std::size_t>(n / 65536, 1, 64), sliceSize = (n + slices - 1) / slices;
  std::vector<Entry> tmp(n);
  std::vector<std::uint32_t> count(slices * buckets);
  const auto digit = [&](const Entry& e, int shift) -> std::size_t {
    if (shift >= izBits) return (e.column >> (shift - izBits)) & mask;
    const std::uint64_t low = std::uint64_t{e.iz} >> shift;
    return (shift + digitBits > izBits ? low | (e.column << (izBits - shift)) : low) & mask;
  };
  const auto eachSlice = [&](auto&& body) {
    tbb::parallel_for(std::size_t{0}, slices, [&](std::size_t sl) {
      body(sl, sl * sliceSize, std::min(n, (sl + 1) * sliceSize), count.data() + sl * buckets);
    });
  };
  for (int shift = 0; shift < bits; shift += digitBits) {
    eachSlice([&](std::size_t, std::size_t from, std::size_t to, std::uint32_t* c) {
      std::fill(c, c + buckets, 0u);
      for (std::size_t i = from; i < to; ++i) ++c[digit(entries[i], shift)];
    });
    std::uint32_t sum = 0;
    for (std::size_t d = 0; d < buckets; ++d)
      for (std::size_t sl = 0; sl < slices; ++sl) sum += std::exchange(count[sl * buckets + d], sum);
    eachSlice([&](std::size_t, std::size_t from, std::size_t to, std::uint32_t* c) {
      for (std::size_t i = from; i < to; ++i) tmp[c[digit(entries[i], shift)]++] = entries[i];
    });
    entries.swap(tmp);
  }
}

void check(const PointsView& points, double cell) {
  const std::size_t n = points.size();
  if (points.y.size() != n || (!points.z.empty() && points.z.size() != n))
    throw Error("cluster", {}, {}, "x, y and z hold different numbers of points");
  if (n >= std::numeric_limits<std::uint32_t>::max())
    throw Error("cluster", {}, {}, std::to_string(n) + " points are more than 32-bit indices can hold");
  if (!(cell > 0) || !std::isfinite(cell)) throw Error("cluster", {}, {}, "cell size must be positive");
}

// Every point's entry, in input order: its column ix · ny + iy, and iz.
std::vector<Entry> entriesOf(const PointsView& points, const CellGrid& grid, std::int64_t ny) {
  const bool planar = points.z.empty();
  std::vector<Entry> entries(points.size());
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, points.size(), 8192), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          const auto [ix, iy, iz] = grid.cellOf(points.x[i], points.y[i], planar ? 0.0 : points.z[i]);
          entries[i] = {static_cast<std::uint64_t>(ix * ny + iy), static_cast<std::uint32_t>(iz),
                        static_cast<std::uint32_t>(i)};
        }
      });
  return entries;
}

} // namespace

void CellGrid::placeCells(const PointsView& points) {
  const std::size_t n = points.size();
  const bool planar = points.z.empty();
  Box box = boxOf(points);
  if (box.firstBad != std::numeric_limits<std::size_t>::max())
    throw Error("cluster", {}, "point " + std::to_string(box.firstBad), "coordinate is not finite");
  for (int a = 0; a < 3; ++a)
    if (n == 0 || (planar && a == 2)) box.lo[a] = box.hi[a] = 0;
  std::int64_t cells[3];
  for (int a = 0; a < 3; ++a) {
    const double span = (box.hi[a] - box.lo[a]) * inverseCell_;
    if (!(span < double(kMaxCellsPerAxis - 1)))
      throw Error("cluster", {}, {},
                  "the points span " + std::to_string(box.hi[a] - box.lo[a]) +
                      " m, more than 2^31 cells of " + std::to_string(cell_) + " m: split them into tiles");
    cells[a] = static_cast<std::int64_t>(span) + 1;
  }
  x0_ = box.lo[0], y0_ = box.lo[1], z0_ = box.lo[2];
  nx_ = cells[0], ny_ = cells[1], nz_ = cells[2];
}

CellGrid::CellGrid(const PointsView& points, double cell) : cell_(cell), inverseCell_(1 / cell) {
  check(points, cell);
  placeCells(points);
  const std::size_t n = points.size();
  const bool planar = points.z.empty();
  std::vector<Entry> entries = entriesOf(points, *this, ny_);
  radixSort(entries, std::bit_width(static_cast<std::uint64_t>(nz_ - 1)),
            std::bit_width(static_cast<std::uint64_t>(nx_ * ny_ - 1)));

  order_.resize(n);
  xs_.resize(n);
  ys_.resize(n);
  if (!planar) zs_.resize(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 8192),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t s = r.begin(); s != r.end(); ++s) {
                        const std::uint32_t i = entries[s].index;
                        order_[s] = i;
                        xs_[s] = points.x[i];
                        ys_[s] = points.y[i];
                        if (!planar) zs_[s] = points.z[i];
                      }
                    });

  // Cells and columns where the key changes: counted first, so that the arrays are sized once.
  const auto newCell = [&](std::size_t s) {
    return s == 0 || entries[s].column != entries[s - 1].column || entries[s].iz != entries[s - 1].iz;
  };
  const auto newColumn = [&](std::size_t s) { return s == 0 || entries[s].column != entries[s - 1].column; };
  std::size_t cellCount = 0, columnCount = 0;
  for (std::size_t s = 0; s < n; ++s) cellCount += newCell(s), columnCount += newColumn(s);
  cellIz_.resize(cellCount);
  cellStart_.resize(cellCount + 1);
  columnKey_.resize(columnCount);
  columnCell_.resize(columnCount + 1);
  std::uint32_t cellAt = 0, columnAt = 0;
  for (std::size_t s = 0; s < n; ++s) {
    if (!newCell(s)) continue;
    if (newColumn(s)) {
      columnKey_[columnAt] = entries[s].column;
      columnCell_[columnAt++] = cellAt;
    }
    cellIz_[cellAt] = entries[s].iz;
    cellStart_[cellAt++] = static_cast<std::uint32_t>(s);
  }
  columnCell_[columnCount] = static_cast<std::uint32_t>(cellCount);
  cellStart_[cellCount] = static_cast<std::uint32_t>(n);
}

std::size_t CellGrid::firstColumnFrom(std::int64_t ix, std::int64_t iy) const {
  if (ix < 0) return 0;
  if (ix >= nx_) return columnKey_.size();
  const auto key = static_cast<std::uint64_t>(ix * ny_ + std::max<std::int64_t>(iy, 0));
  return static_cast<std::size_t>(std::lower_bound(columnKey_.begin(), columnKey_.end(), key) -
                                  columnKey_.begin());
}

std::array<std::int64_t, 3> CellGrid::cellOf(double x, double y, double z) const {
  // v ≥ v0 inside the grid, where truncation is floor; clamped for queries outside it.
  const auto index = [this](double v, double v0, std::int64_t cells) {
    const double u = (v - v0) * inverseCell_;
    return u <= 0 ? std::int64_t{0} : static_cast<std::int64_t>(std::min(u, double(cells - 1)));
  };
  return {index(x, x0_, nx_), index(y, y0_, ny_), nz_ == 1 ? 0 : index(z, z0_, nz_)};
}

} // namespace pave::detail
