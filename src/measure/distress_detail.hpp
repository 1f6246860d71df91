// Private to the distress measurement (src/measure/distress*.cpp): the footprint, its outline, its
// walls and border, and the rules.
#pragma once

#include "pave/geometry.hpp"
#include "pave/measure.hpp"

#include "core/cell_grid.hpp"

#include <cstdint>
#include <span>
#include <utility>
#include <vector>

namespace pave::detail {

// A cluster's footprint: raster cells, and their occupancy in the box [i0, i0 + w) × [j0, j0 + h).
struct Footprint {
  std::vector<std::uint32_t> cells; // sorted raster indices
  std::int64_t i0 = 0, j0 = 0, w = 0, h = 0;
  std::vector<std::uint8_t> occupied;             // w · h
  bool at(std::int64_t i, std::int64_t j) const { // box coordinates
    return i >= 0 && j >= 0 && i < w && j < h && occupied[static_cast<std::size_t>(j * w + i)];
  }
};

// The distinct cells of the points `members` (R.cellOf), sorted.
std::vector<std::uint32_t> cellsOf(const DepthRaster& R, std::span<const std::uint32_t> members);

// The distinct cells within `r` cells (Chebyshev distance) of the sorted cells `cells`, sorted,
// `cells` among them.
std::vector<std::uint32_t> dilated(const DepthRaster& R, std::span<const std::uint32_t> cells, int r);

// The cells `own` (sorted) and the empty cells between two of them along a row or a column.
Footprint footprintOf(const DepthRaster& R, std::span<const std::uint32_t> own);

// Adds to a pothole's footprint its dark floor: the cells without any point of the cloud inside the
// convex hull of its cells and inside the scan's field of view (DepthRaster::hull), also where they
// meet the scan's border in a bay wider than the border's closing (a floor that returned nothing,
// cut by the frame's edge: sand would fill it).
void addDarkFloor(const DepthRaster& R, Footprint& f);

// m/m, the 90th percentile slope of the filtered depth (central differences, ±1 cell) over the
// cells on either side of the footprint's boundary.
double wallSlope(const DepthRaster& R, const Footprint& f);

// Of the footprint's cells deeper than `deep` (filtered depth below the reference), the share at its
// rim: within max(2 cells, a tenth of its inradius) of a cell outside it that is not the cloud's border.
double deepAtRim(const DepthRaster& R, const Footprint& f, double deep);

// The sum of the depths (below the rim surface) given to the footprint's empty cells: each the mean
// of its measured or already given 8-neighbours in the footprint, from the measured ones inwards.
double fillEmpty(const DepthRaster& R, const Footprint& f, const RobustPlane& rim);

// Of the footprint's cells, the share in its largest 8-connected piece.
double connectedShare(const Footprint& f);

// Whether a footprint cell touches (8-neighbours) the cloud's border (an exterior cell or the
// raster's edge), and the share of its cells within `band` cells of it.
std::pair<bool, double> borderContact(const DepthRaster& R, std::span<const std::uint32_t> foot, double band);

struct DepthMeasures {
  double maxDepth = 0, maxCellDepth = 0, meanDepth = 0, volume = 0, rutDepth = 0, bowl = 0, maxGap = 0;
  double gapFlank = 0;
};
DepthMeasures depthMeasures(const DepthRaster& R, const Footprint& f, const Distress& d, double sLo,
                            double sHi, const RobustPlane& rim, const MeasureParams& P);
void setDepths(Distress& d, const DepthMeasures& m);

// Sample points a `sub`-th of a cell apart near the cells `own` (sorted) where the candidate field,
// bilinear between cell centres, is at least `level`: what outlineAt traces the alpha shape of.
std::vector<Eigen::Vector2d> contourSamples(const DistressScene& s, std::span<const std::uint32_t> own,
                                            double level, int sub);

struct Outline {
  std::vector<Eigen::Vector2d> polygon;            // the largest ring, counter-clockwise
  double perimeter = 0, diameter = 0, caliper = 0; // m, over every ring
  double area = 0;                                 // m², inside every ring
};
// The contour of the candidate field at `level` near the cells `own`, smoothed over a cell and
// simplified to `tolerance`.
Outline outlineAt(const DistressScene& s, std::span<const std::uint32_t> own, double level, double tolerance);

RobustPlane rimPlane(const DistressScene& s, std::span<const std::uint32_t> foot, const MeasureParams& p);

double rutLength(const DepthRaster& R, std::span<const std::uint32_t> foot, const Eigen::Vector2d& axis,
                 double endDepth, double reach, const RobustPlane& rim);

// The cloud's extent along `axis` over the strip [lo, hi] across it, and across through `through`.
std::pair<double, double> cloudExtents(const DepthRaster& R, const Eigen::Vector2d& axis, double lo,
                                       double hi, const Eigen::Vector2d& through);

// Sets d.cls from the measures (and d.sectionSpan, d.cloudAcross where the span rule needs them);
// sLo, sHi: the members' 2nd and 98th percentile across the axis, from the centroid.
void classify(Distress& d, const DistressScene& s, const MeasureParams& p, const RobustPlane& rim,
              std::span<const std::uint32_t> foot, double sLo, double sHi);

} // namespace pave::detail
