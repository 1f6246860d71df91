// The map pictures: a hill-shaded height map with the distress outlines and ids, and a depth heat
// map with its colour bar; both with a scale bar and a north arrow.
#include "frame.hpp"
#include "map_view.hpp"
#include "pave/report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace pave {

namespace {

using namespace report;

// m, shallower cells are drawn grey (the depth of detect's candidates, RutParams' candidateDepth)
constexpr double kShallow = 0.001;
constexpr int kMargin = 20, kTitle = 36, kMaxMapWidth = 1200, kMaxMapHeight = 800;

// The value at quantile q of the finite values.
double quantile(std::vector<float> v, double q) {
  std::erase_if(v, [](float x) { return !std::isfinite(x); });
  if (v.empty()) return NAN;
  const auto at = v.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), at, v.end());
  return *at;
}

// Title, map, and below it the legend, the scale bar and the north arrow.
struct MapPicture {
  Image image;
  MapView view;
  int legendTop;

  MapPicture(const HeightGrid& g, int extraRight)
      : image(1, 1), view(g, kMargin, kTitle, kMaxMapWidth, kMaxMapHeight),
        legendTop(kTitle + std::max(view.height, 200) + 14) {
    image = Image(std::max(view.width + 2 * kMargin + extraRight, 720), legendTop + 50);
  }

  // Every pixel of the map from its cell of `g`: colourOf(row, col), light grey where `g` is empty.
  template <class ColourOf> void paint(const HeightGrid& g, ColourOf colourOf) {
    for (int y = view.top; y < view.top + view.height; ++y)
      for (int x = view.left; x < view.left + view.width; ++x) {
        int r, c;
        image.at(x, y) = view.cell(x, y, r, c) && g.filled(r, c) ? colourOf(r, c) : Rgb{235, 235, 235};
      }
  }

  void furniture(const std::string& title, const Detection& d) {
    drawRect(image, view.left - 1, view.top - 1, view.left + view.width + 1, view.top + view.height + 1,
             kBlack);
    drawText(image, kMargin, 12, title, kBlack);
    drawOutlines(image, view, d);
    const int legendWidth = 3 * 30 + 3 * 16 + textWidth("rutpotholecrack");
    drawClassLegend(image, kMargin, legendTop);
    drawScaleBar(image, view, kMargin + legendWidth + 30, legendTop + 3);
    drawNorthArrow(image, image.width - kMargin - 10, legendTop - 4);
  }
};

} // namespace

std::string heightMapPng(const ReportGrids& grids, const Detection& d) {
  const HeightGrid& g = grids.height;
  if (g.empty()) throw Error("report", {}, {}, "no height grid to draw");
  MapPicture pic(g, 0);
  const std::vector<float> light = hillShade(g);
  // The tint spans the 2nd–98th percentile of the heights, 1 cm at least (texture alone stays one colour).
  const double q2 = quantile(g.z, 0.02), q98 = quantile(g.z, 0.98);
  const double lo = std::min(q2, 0.5 * (q2 + q98) - 0.005), hi = std::max(q98, 0.5 * (q2 + q98) + 0.005);
  pic.paint(g, [&](int r, int c) {
    const double t = hi > lo ? (g.at(r, c) - lo) / (hi - lo) : 0.5;
    return shade(terrain(t), 0.35 + 0.8 * light[static_cast<std::size_t>(r) * g.cols + c]);
  });
  pic.furniture(fmt::format("Height, hill shaded: {:.3f} to {:.3f} m", q2, q98) +
                    (grids.levelled ? " (levelled frame)" : ""),
                d);
  return encodePng(pic.image);
}

std::string depthMapPng(const ReportGrids& grids, const Detection& d) {
  const HeightGrid& g = grids.depth;
  if (g.empty()) throw Error("report", {}, {}, "no depth grid to draw");
  constexpr int kBar = 150; // pixels right of the map for the colour bar
  MapPicture pic(g, kBar);
  const std::vector<float> light = hillShade(grids.height);
  double deepest = 0.005;
  for (const Distress& x : d.segmentation.distresses) deepest = std::max(deepest, x.maxDepth);
  const double step = niceStep(deepest, 5);
  const double top = std::ceil(deepest / step) * step; // m, the colour bar's end
  const double shallow = kShallow;
  pic.paint(g, [&](int r, int c) {
    const double depth = g.at(r, c);
    const float l = light[static_cast<std::size_t>(r) * g.cols + c];
    return depth > shallow ? heat(depth / top)
                           : shade({205, 205, 205}, 0.8 + 0.25 * (std::isnan(l) ? 0.7f : l));
  });
  // The colour bar, deepest at the top, with a tick every `step`.
  const int bx = pic.view.left + pic.view.width + 30, by = pic.view.top + 10;
  const int bh = std::max(160, pic.view.height - 20);
  for (int y = 0; y < bh; ++y)
    fillRect(pic.image, bx, by + y, bx + 20, by + y + 1, heat(1.0 - double(y) / (bh - 1)));
  drawRect(pic.image, bx - 1, by - 1, bx + 21, by + bh + 1, kBlack);
  for (double v = 0; v <= top * (1 + 1e-9); v += step) {
    const int y = by + static_cast<int>(std::lround((1 - v / top) * (bh - 1)));
    fillRect(pic.image, bx + 20, y, bx + 26, y + 1, kBlack);
    drawText(pic.image, bx + 30, y - textHeight() / 2,
             fmt::format("{:.{}f}", v * 1e3, step * 1e3 < 1 ? 1 : 0), kBlack);
  }
  drawText(pic.image, bx - 4, by + bh + 8, "mm", kBlack);
  pic.furniture("Depth below the reference surface (" +
                    (grids.fittedReference ? std::string("a plane fitted to the heights")
                                           : std::string(surfaceModelName(d.segmentation.reference.model))) +
                    fmt::format("), 0 to {:.0f} mm", top * 1e3),
                d);
  return encodePng(pic.image);
}

} // namespace pave
