// A map of Detection::grid on a picture: north up, the same scale on both axes, with the scale bar,
// the north arrow and the distress outlines every map of the report draws.
#pragma once

#include "image.hpp"
#include "pave/pipeline.hpp"

#include <string>

namespace pave::report {

struct MapView {
  const HeightGrid* grid = nullptr;
  double scale = 1;          // pixels per metre
  int left = 0, top = 0;     // pixels, the map's top left corner on the picture
  int width = 0, height = 0; // pixels, the map's size

  // A map of about `maxWidth` × `maxHeight` pixels at (left, top).
  MapView(const HeightGrid& grid, int left, int top, int maxWidth, int maxHeight);
  Eigen::Vector2d pixel(const Eigen::Vector2d& world) const;
  // The grid cell under pixel (x, y) of the picture, or false outside the grid.
  bool cell(int x, int y, int& row, int& col) const;
};

// Outlines (a dark halo under the class colour) and "#id" labels of every distress.
void drawOutlines(Image& im, const MapView& view, const Detection& detection);
// Scale bar with its length in m at (x, y), the bar's left end; returns the height used.
int drawScaleBar(Image& im, const MapView& view, int x, int y);
void drawNorthArrow(Image& im, int x, int y);
// The class colours of the outlines, and their legend at (x, y); returns the height used.
Rgb classColour(DistressClass c);
int drawClassLegend(Image& im, int x, int y);

// Hill shade of the grid's heights in [0, 1], NaN where the cell is empty: light from the north-west,
// 45° up; the relief exaggerated so that the steepest tenth of the cells slope by 30° or more
// (pavement relief is millimetres over metres), at most 50 times.
std::vector<float> hillShade(const HeightGrid& grid);

} // namespace pave::report
