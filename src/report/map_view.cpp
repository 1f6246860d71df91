// The parts every map picture shares: placement, outlines, scale bar, north arrow, legend, hill shade.
#include "map_view.hpp"

#include "frame.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace pave::report {

MapView::MapView(const HeightGrid& g, int l, int t, int maxWidth, int maxHeight) : grid(&g), left(l), top(t) {
  const double w = g.cols * g.cell, h = g.rows * g.cell;
  scale = std::min(maxWidth / w, maxHeight / h);
  width = std::max(1, static_cast<int>(std::lround(w * scale)));
  height = std::max(1, static_cast<int>(std::lround(h * scale)));
}

Eigen::Vector2d MapView::pixel(const Eigen::Vector2d& world) const {
  return {left + (world.x() - grid->x0) * scale,
          top + (grid->y0 + grid->rows * grid->cell - world.y()) * scale};
}

bool MapView::cell(int x, int y, int& row, int& col) const {
  col = static_cast<int>(std::floor((x + 0.5 - left) / scale / grid->cell));
  row = grid->rows - 1 - static_cast<int>(std::floor((y + 0.5 - top) / scale / grid->cell));
  return grid->inside(row, col);
}

Rgb classColour(DistressClass c) {
  switch (c) {
  case DistressClass::Rut: return {255, 150, 0};
  case DistressClass::Pothole: return {230, 30, 60};
  case DistressClass::Crack: return {40, 120, 255};
  default: return kGrey;
  }
}

void drawOutlines(Image& im, const MapView& view, const Detection& d) {
  for (const Distress& x : d.segmentation.distresses) {
    std::vector<Eigen::Vector2d> ring;
    for (const Eigen::Vector2d& q : outlineInGrid(d, x)) ring.push_back(view.pixel(q));
    if (ring.empty()) continue;
    drawPolyline(im, ring, kBlack, 4, true);
    drawPolyline(im, ring, classColour(x.cls), 2, true);
  }
  // Labels last, over every outline: at the outline's top right corner, kept on the map.
  for (const Distress& x : d.segmentation.distresses) {
    double right = -INFINITY, top = INFINITY;
    for (const Eigen::Vector2d& q : outlineInGrid(d, x)) {
      const Eigen::Vector2d p = view.pixel(q);
      right = std::max(right, p.x());
      top = std::min(top, p.y());
    }
    if (!std::isfinite(right)) continue;
    // The id in a white box framed in the class colour.
    const std::string label = std::to_string(x.id);
    const int w = textWidth(label) + 6, h = textHeight() + 4;
    const int lx = std::clamp(static_cast<int>(right) + 2, view.left, view.left + view.width - w);
    const int ly = std::clamp(static_cast<int>(top) - h - 2, view.top, view.top + view.height - h);
    fillRect(im, lx, ly, lx + w, ly + h, kWhite, 0.9);
    drawRect(im, lx, ly, lx + w, ly + h, classColour(x.cls));
    drawText(im, lx + 3, ly + 2, label, kBlack);
  }
}

int drawScaleBar(Image& im, const MapView& view, int x, int y) {
  const double metres = view.width / view.scale;
  double length = niceStep(metres / 4, 1); // a round length near a quarter of the map
  while (length * view.scale > view.width * 0.5) length /= 2;
  const int pixels = static_cast<int>(std::lround(length * view.scale));
  for (int k = 0; k < 4; ++k)
    fillRect(im, x + k * pixels / 4, y, x + (k + 1) * pixels / 4, y + 8, k % 2 ? kWhite : kBlack);
  drawRect(im, x, y, x + pixels, y + 8, kBlack);
  const std::string label = length >= 1 ? fmt::format("{:.0f} m", length) : fmt::format("{:.2g} m", length);
  drawText(im, x, y + 12, "0", kBlack);
  drawText(im, x + pixels - textWidth(label) / 2, y + 12, label, kBlack);
  return 12 + textHeight();
}

void drawNorthArrow(Image& im, int x, int y) {
  const Eigen::Vector2d tip(x, y), left(x - 8, y + 22), right(x + 8, y + 22), notch(x, y + 16);
  const Eigen::Vector2d arrow[] = {tip, right, notch, left};
  fillPolygon(im, arrow, kBlack);
  drawText(im, x - textWidth("N") / 2, y + 26, "N", kBlack);
}

int drawClassLegend(Image& im, int x, int y) {
  for (DistressClass c : {DistressClass::Rut, DistressClass::Pothole, DistressClass::Crack}) {
    fillRect(im, x, y + 2, x + 24, y + 12, kBlack);
    fillRect(im, x + 1, y + 3, x + 23, y + 11, classColour(c));
    x += 30 + drawText(im, x + 30, y, distressClassName(c), kBlack) + 16;
  }
  return textHeight();
}

std::vector<float> hillShade(const HeightGrid& g) {
  const std::size_t n = g.z.size();
  std::vector<float> gx(n, NAN), gy(n, NAN);
  const auto height = [&](int r, int c, float fallback) {
    return g.inside(r, c) && g.filled(r, c) ? g.at(r, c) : fallback;
  };
  std::vector<float> slopes;
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c) {
      if (!g.filled(r, c)) continue;
      const float z = g.at(r, c);
      const std::size_t k = static_cast<std::size_t>(r) * g.cols + c;
      gx[k] = static_cast<float>((height(r, c + 1, z) - height(r, c - 1, z)) / (2 * g.cell));
      gy[k] = static_cast<float>((height(r + 1, c, z) - height(r - 1, c, z)) / (2 * g.cell));
      slopes.push_back(std::hypot(gx[k], gy[k]));
    }
  double exaggeration = 50;
  if (!slopes.empty()) {
    const auto p90 = slopes.begin() + static_cast<std::ptrdiff_t>(0.9 * (slopes.size() - 1));
    std::nth_element(slopes.begin(), p90, slopes.end());
    if (*p90 > 0) exaggeration = std::clamp(std::tan(0.5236) / *p90, 1.0, 50.0);
  }
  // Light from azimuth 315° (north-west), 45° above the horizon.
  const Eigen::Vector3d light = Eigen::Vector3d(-1, 1, std::sqrt(2.0)).normalized();
  std::vector<float> out(n, NAN);
  for (std::size_t k = 0; k < n; ++k) {
    if (std::isnan(gx[k])) continue;
    const Eigen::Vector3d normal =
        Eigen::Vector3d(-gx[k] * exaggeration, -gy[k] * exaggeration, 1).normalized();
    out[k] = static_cast<float>(std::max(0.0, normal.dot(light)));
  }
  return out;
}

} // namespace pave::report
