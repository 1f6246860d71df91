#include "pave/raster.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace pave {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

float cellValue(std::vector<float>& z, CellStatistic s) {
  switch (s) {
  case CellStatistic::Mean: return std::accumulate(z.begin(), z.end(), 0.0f) / static_cast<float>(z.size());
  case CellStatistic::Min: return *std::min_element(z.begin(), z.end());
  case CellStatistic::Max: return *std::max_element(z.begin(), z.end());
  case CellStatistic::Median: {
    const auto mid = z.begin() + static_cast<std::ptrdiff_t>(z.size() / 2);
    std::nth_element(z.begin(), mid, z.end());
    if (z.size() % 2) return *mid;
    return 0.5f * (*mid + *std::max_element(z.begin(), mid));
  }
  }
  return kNaN;
}

// Linear interpolation across runs of at most maxGap NaN cells, along a line of n cells `stride` apart.
void fillLine(const float* in, float* out, int n, std::ptrdiff_t stride, int maxGap) {
  int last = -1;
  for (int i = 0; i < n; ++i) {
    const float v = in[i * stride];
    if (std::isnan(v)) continue;
    if (last >= 0 && i - last > 1 && i - last - 1 <= maxGap) {
      const float a = in[last * stride];
      for (int k = last + 1; k < i; ++k)
        out[k * stride] = a + (v - a) * static_cast<float>(k - last) / static_cast<float>(i - last);
    }
    last = i;
  }
}

// The grid over the cloud's bounds and margin; refuses one of more cells than an int32 counts.
HeightGrid gridOver(const PointCloud& cloud, const RasterParams& p) {
  if (cloud.empty()) throw Error("raster", {}, {}, "cloud is empty");
  if (!(p.cell > 0)) throw Error("raster", {}, {}, "cell size must be positive");
  const Bounds b = bounds(cloud);
  const double x0 = b.min.x() - p.margin, y0 = b.min.y() - p.margin;
  const double cols = std::floor((b.max.x() + p.margin - x0) / p.cell) + 1;
  const double rows = std::floor((b.max.y() + p.margin - y0) / p.cell) + 1;
  if (rows * cols > static_cast<double>(std::numeric_limits<std::int32_t>::max()))
    throw Error("raster", {}, {},
                "grid of " + std::to_string(rows) + " × " + std::to_string(cols) +
                    " cells is too large; use a coarser cell");
  return HeightGrid(x0, y0, p.cell, static_cast<int>(rows), static_cast<int>(cols));
}

// The points of each cell: those of cell k are members[start[k] .. start[k + 1]).
struct CellMembers {
  std::vector<std::int32_t> start, members;
};

// Buckets the points by cell (counting sort), so that each cell's statistic sees its own points;
// sets r.pointCell.
CellMembers bucketPoints(const PointCloud& cloud, const RasterParams& p, Raster& r) {
  const std::size_t cells = r.grid.z.size();
  const int nc = r.grid.cols, nr = r.grid.rows;
  r.pointCell.resize(cloud.size());
  const double lx = r.grid.x0 - cloud.origin.x(), ly = r.grid.y0 - cloud.origin.y();
  CellMembers m;
  std::vector<std::int32_t>& start = m.start;
  start.assign(cells + 1, 0);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const int c = std::min(nc - 1, static_cast<int>((cloud.x[i] - lx) / p.cell));
    const int row = std::min(nr - 1, static_cast<int>((cloud.y[i] - ly) / p.cell));
    r.pointCell[i] = row * nc + c;
    ++start[static_cast<std::size_t>(r.pointCell[i]) + 1];
  }
  std::partial_sum(start.begin(), start.end(), start.begin());
  m.members.resize(cloud.size());
  std::vector<std::int32_t> next(start.begin(), start.end() - 1);
  for (std::size_t i = 0; i < cloud.size(); ++i)
    m.members[static_cast<std::size_t>(next[static_cast<std::size_t>(r.pointCell[i])]++)] =
        static_cast<std::int32_t>(i);
  return m;
}

// Each cell's height, the statistic of its own points' z.
void measureCells(const PointCloud& cloud, const CellMembers& m, CellStatistic statistic, Raster& r) {
  const int nc = r.grid.cols, nr = r.grid.rows;
  r.state.assign(r.grid.z.size(), CellState::Empty);
  tbb::parallel_for(0, nr, [&](int row) {
    std::vector<float> z;
    for (int c = 0; c < nc; ++c) {
      const std::size_t k = static_cast<std::size_t>(row) * nc + c;
      z.clear();
      for (auto i = m.start[k]; i < m.start[k + 1]; ++i)
        z.push_back(
            static_cast<float>(cloud.z[static_cast<std::size_t>(m.members[static_cast<std::size_t>(i)])]));
      if (z.empty()) continue;
      r.grid.z[k] = cellValue(z, statistic);
      r.state[k] = CellState::Measured;
    }
  });
}

// A measured cell is a spike when it lies farther from its window's median than spikeSigma robust
// standard deviations (1.4826 · MAD) and spikeMinDeviation. Heights are read from `base`, the grid
// before any cell is rejected.
class SpikeTest {
public:
  SpikeTest(const std::vector<float>& base, const HeightGrid& grid, const RasterParams& p)
      : base_(base), grid_(grid), p_(p), nc_(grid.cols), nr_(grid.rows), w_(p.spikeWindow),
        rowLo_(base.size()), rowHi_(base.size()) {
    findRowExtremes();
  }

  bool spike(int row, int c, std::vector<float>& nb, std::vector<float>& dev) const {
    const std::size_t k = static_cast<std::size_t>(row) * nc_ + c;
    if (std::isnan(base_[k])) return false;
    float windowLo = INFINITY, windowHi = -INFINITY;
    for (int rr = std::max(0, row - w_); rr <= std::min(nr_ - 1, row + w_); ++rr) {
      windowLo = std::min(windowLo, rowLo_[static_cast<std::size_t>(rr) * nc_ + c]);
      windowHi = std::max(windowHi, rowHi_[static_cast<std::size_t>(rr) * nc_ + c]);
    }
    if (!(base_[k] > windowLo + p_.spikeMinDeviation || base_[k] < windowHi - p_.spikeMinDeviation))
      return false;
    nb.clear();
    float lo = INFINITY, hi = -INFINITY;
    // Neighbours further than (just under) spikeMinDeviation below and above the cell.
    const double z = base_[k], near = p_.spikeMinDeviation * (1 - 1e-6);
    std::size_t below = 0, above = 0;
    for (int dr = -w_; dr <= w_; ++dr)
      for (int dc = -w_; dc <= w_; ++dc) {
        if ((dr == 0 && dc == 0) || !grid_.inside(row + dr, c + dc)) continue;
        const float v = base_[static_cast<std::size_t>(row + dr) * nc_ + c + dc];
        if (std::isnan(v)) continue;
        nb.push_back(v);
        lo = std::min(lo, v);
        hi = std::max(hi, v);
        below += v < z - near;
        above += v > z + near;
      }
    // The median lies within [lo, hi], so a cell within spikeMinDeviation of both ends cannot
    // fail the test: skip the sorting for it (nearly every cell of real pavement).
    if (!(base_[k] > lo + p_.spikeMinDeviation || base_[k] < hi - p_.spikeMinDeviation)) return false;
    if (nb.size() < 4) return false;
    // Nor can a cell whose median neighbour (the upper one, sorted[n / 2]) lies within `near` of it:
    // fewer than n / 2 + 1 neighbours below it by more, and fewer than n − n / 2 above (a road's
    // cross fall or a kerb's edge in the window, where the ends alone do not tell).
    const std::size_t m = nb.size() / 2;
    if (below < m + 1 && above < nb.size() - m) return false;
    const auto mid = nb.begin() + static_cast<std::ptrdiff_t>(m);
    std::nth_element(nb.begin(), mid, nb.end());
    const float median = *mid;
    dev.clear();
    for (float v : nb) dev.push_back(std::abs(v - median));
    const auto dmid = dev.begin() + static_cast<std::ptrdiff_t>(dev.size() / 2);
    std::nth_element(dev.begin(), dmid, dev.end());
    const double sigma = 1.4826 * *dmid;
    return std::abs(base_[k] - median) > std::max(p_.spikeMinDeviation, p_.spikeSigma * sigma);
  }

private:
  // The window's least and greatest height, the cell itself included, by rows then columns: a
  // cell within spikeMinDeviation of both cannot be a spike, nor of the neighbours' alone (they
  // lie between), which is nearly every cell of real pavement.
  void findRowExtremes() {
    tbb::parallel_for(0, nr_, [&](int row) {
      const float* z = &base_[static_cast<std::size_t>(row) * nc_];
      for (int c = 0; c < nc_; ++c) {
        float lo = INFINITY, hi = -INFINITY;
        for (int cc = std::max(0, c - w_); cc <= std::min(nc_ - 1, c + w_); ++cc)
          if (!std::isnan(z[cc])) lo = std::min(lo, z[cc]), hi = std::max(hi, z[cc]);
        rowLo_[static_cast<std::size_t>(row) * nc_ + c] = lo;
        rowHi_[static_cast<std::size_t>(row) * nc_ + c] = hi;
      }
    });
  }

  const std::vector<float>& base_;
  const HeightGrid& grid_;
  const RasterParams& p_;
  const int nc_, nr_, w_;
  std::vector<float> rowLo_, rowHi_;
};

// Spike cells become NaN, and their points lose their cell.
void rejectSpikes(const RasterParams& p, Raster& r) {
  const std::vector<float> base = r.grid.z;
  const int nc = r.grid.cols, nr = r.grid.rows;
  const SpikeTest test(base, r.grid, p);
  tbb::parallel_for(0, nr, [&](int row) {
    std::vector<float> nb, dev;
    for (int c = 0; c < nc; ++c) {
      if (!test.spike(row, c, nb, dev)) continue;
      const std::size_t k = static_cast<std::size_t>(row) * nc + c;
      r.grid.z[k] = kNaN;
      r.state[k] = CellState::Spike;
    }
  });
  for (std::size_t i = 0; i < r.pointCell.size(); ++i)
    if (r.state[static_cast<std::size_t>(r.pointCell[i])] == CellState::Spike) r.pointCell[i] = -1;
}

// Holes: linear interpolation along rows and along columns between measured cells; the mean of
// both where both reach a cell. Counts the cells of each state.
void fillHoles(int maxFillGap, Raster& r) {
  const std::size_t cells = r.grid.z.size();
  const int nc = r.grid.cols, nr = r.grid.rows;
  std::vector<float> alongRows(cells, kNaN), alongCols(cells, kNaN);
  tbb::parallel_for(0, nr, [&](int row) {
    const std::size_t k = static_cast<std::size_t>(row) * nc;
    fillLine(&r.grid.z[k], &alongRows[k], nc, 1, maxFillGap);
  });
  tbb::parallel_for(0, nc, [&](int c) {
    fillLine(&r.grid.z[static_cast<std::size_t>(c)], &alongCols[static_cast<std::size_t>(c)], nr, nc,
             maxFillGap);
  });
  for (std::size_t k = 0; k < cells; ++k) {
    if (r.state[k] == CellState::Measured) {
      ++r.measuredCells;
      continue;
    }
    const float a = alongRows[k], c = alongCols[k];
    const float v = std::isnan(a) ? c : (std::isnan(c) ? a : 0.5f * (a + c));
    if (r.state[k] == CellState::Spike) ++r.spikeCells;
    if (std::isnan(v)) {
      if (r.state[k] != CellState::Spike) ++r.emptyCells;
      continue;
    }
    r.grid.z[k] = v;
    if (r.state[k] != CellState::Spike) {
      r.state[k] = CellState::Interpolated;
      ++r.interpolatedCells;
    }
  }
}

} // namespace

Raster rasterize(const PointCloud& cloud, const RasterParams& p) {
  Raster r;
  r.grid = gridOver(cloud, p);
  const CellMembers members = bucketPoints(cloud, p, r);
  measureCells(cloud, members, p.statistic, r);
  if (p.rejectSpikes) rejectSpikes(p, r);
  fillHoles(p.maxFillGap, r);
  return r;
}

HeightGrid profileGrid(const PointCloud& cloud, double cell, double spacing) {
  RasterParams raster;
  // A cell finer than the points leaves whole rows and columns empty, which no fill along rows or
  // columns reaches: at least 1.5 point spacings.
  raster.cell = std::max(cell, 1.5 * (spacing > 0 ? spacing : cloudStats(cloud).spacing));
  return rasterize(cloud, raster).grid;
}

} // namespace pave
