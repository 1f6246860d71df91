// Rasterisation (structured-light paper §2.1): a levelled, z-up cloud onto a regular HeightGrid.
//
// A cell's height is a robust statistic of its points (the median by default), cells whose height
// departs from their neighbourhood's median by far more than the local spread are removed as
// outlier spikes (sparse spikes of centimetres dominate every band-pass texture feature), and
// empty cells are filled by linear interpolation along rows and columns between measured cells.
// The point ↔ cell mapping is kept. Units: metres; the grid is in the cloud's world xy.
// Thread-safe: a pure function.
#pragma once

#include "pave/core.hpp"

#include <cstdint>
#include <vector>

namespace pave {

enum class CellStatistic { Mean, Median, Min, Max };

enum class CellState : std::uint8_t {
  Empty,        // no point and too far from measured cells to interpolate: NaN
  Measured,     // height from the cell's own points
  Interpolated, // filled by linear interpolation between measured cells
  Spike,        // its points failed the local median test; then interpolated like an empty cell
};

struct RasterParams {
  double cell = 0.001; // m, cell edge (the paper: 1 mm)
  CellStatistic statistic = CellStatistic::Median;
  int maxFillGap = 16;              // cells, longest run of empty cells filled along a row or column
  bool rejectSpikes = true;         // local median test before filling
  int spikeWindow = 2;              // cells, half-size of the local median window (5 × 5)
  double spikeMinDeviation = 0.004; // m, a spike departs from the local median by at least this ...
  double spikeSigma = 5.0;          // ... and by this many local robust σ (1.4826 · MAD)
  double margin = 0.0;              // m, added around the points' xy bounds
};

struct Raster {
  HeightGrid grid;                     // world xy, heights in m, NaN where Empty
  std::vector<CellState> state;        // per cell, same layout as grid.z
  std::vector<std::int32_t> pointCell; // per point: its cell (row · cols + col), or -1 when a spike
  std::size_t measuredCells = 0, interpolatedCells = 0, spikeCells = 0, emptyCells = 0;
};

// Throws pave::Error when the cloud is empty or the grid would exceed 2^31 cells.
Raster rasterize(const PointCloud& cloud, const RasterParams& params = {});

// The height raster transverse profiles are taken from (pave::Detection::grid): median heights in cells of
// `cell`, or 1.5 point spacings where the points are sparser (`spacing`, m: the cloud's mean point
// spacing where known, else 0 and found); the cloud z up, the grid in its world xy.
HeightGrid profileGrid(const PointCloud& cloud, double cell = 0.002, double spacing = 0);

} // namespace pave
