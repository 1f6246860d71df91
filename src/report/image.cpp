// Lines, polygons and text on an RGB image.
#include "image.hpp"

#include <algorithm>
#include <cmath>

namespace pave::report {

static_assert(sizeof(Rgb) == 3, "pixels are packed RGB bytes");

Image::Image(int w, int h, Rgb fill)
    : width(w), height(h), pixels(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), fill) {}

void Image::blend(int x, int y, Rgb c, double alpha) {
  if (!inside(x, y)) return;
  Rgb& p = at(x, y);
  const auto mix = [alpha](std::uint8_t a, std::uint8_t b) {
    return static_cast<std::uint8_t>(std::lround(a + alpha * (b - a)));
  };
  p = {mix(p.r, c.r), mix(p.g, c.g), mix(p.b, c.b)};
}

void drawLine(Image& im, Eigen::Vector2d a, Eigen::Vector2d b, Rgb c, int width) {
  const double length = (b - a).norm();
  const int steps = std::max(1, static_cast<int>(std::ceil(length * 2)));
  const int lo = -(width - 1) / 2, hi = width / 2;
  for (int s = 0; s <= steps; ++s) {
    const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(s) / steps);
    const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
    for (int dy = lo; dy <= hi; ++dy)
      for (int dx = lo; dx <= hi; ++dx) im.blend(x + dx, y + dy, c);
  }
}

void drawPolyline(Image& im, std::span<const Eigen::Vector2d> points, Rgb c, int width, bool closed) {
  for (std::size_t i = 1; i < points.size(); ++i) drawLine(im, points[i - 1], points[i], c, width);
  if (closed && points.size() > 2) drawLine(im, points.back(), points.front(), c, width);
}

void fillPolygon(Image& im, std::span<const Eigen::Vector2d> points, Rgb c, double alpha) {
  if (points.size() < 3) return;
  double top = INFINITY, bottom = -INFINITY;
  for (const Eigen::Vector2d& p : points) {
    top = std::min(top, p.y());
    bottom = std::max(bottom, p.y());
  }
  const int y0 = std::max(0, static_cast<int>(std::floor(top))),
            y1 = std::min(im.height - 1, static_cast<int>(std::ceil(bottom)));
  std::vector<double> xs;
  for (int y = y0; y <= y1; ++y) {
    const double yc = y + 0.5; // pixel centres
    xs.clear();
    for (std::size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector2d& p = points[i];
      const Eigen::Vector2d& q = points[(i + 1) % points.size()];
      if ((p.y() <= yc) == (q.y() <= yc)) continue;
      xs.push_back(p.x() + (yc - p.y()) / (q.y() - p.y()) * (q.x() - p.x()));
    }
    std::sort(xs.begin(), xs.end());
    for (std::size_t i = 0; i + 1 < xs.size(); i += 2)
      for (int x = std::max(0, static_cast<int>(std::ceil(xs[i] - 0.5)));
           x <= std::min(im.width - 1, static_cast<int>(std::floor(xs[i + 1] - 0.5))); ++x)
        im.blend(x, y, c, alpha);
  }
}

void fillRect(Image& im, int x0, int y0, int x1, int y1, Rgb c, double alpha) {
  for (int y = std::max(0, y0); y < std::min(im.height, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(im.width, x1); ++x) im.blend(x, y, c, alpha);
}

void drawRect(Image& im, int x0, int y0, int x1, int y1, Rgb c) {
  fillRect(im, x0, y0, x1, y0 + 1, c);
  fillRect(im, x0, y1 - 1, x1, y1, c);
  fillRect(im, x0, y0, x0 + 1, y1, c);
  fillRect(im, x1 - 1, y0, x1, y1, c);
}

int textWidth(std::string_view text, int scale) {
  return text.empty() ? 0 : static_cast<int>(text.size()) * 6 * scale - scale;
}

int drawText(Image& im, int x, int y, std::string_view text, Rgb c, int scale) {
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto rows = glyph(text[i]);
    const int left = x + static_cast<int>(i) * 6 * scale;
    for (int r = 0; r < 8; ++r)
      for (int col = 0; col < 5; ++col)
        if (rows[static_cast<std::size_t>(r)] & (0x10 >> col))
          fillRect(im, left + col * scale, y + r * scale, left + (col + 1) * scale, y + (r + 1) * scale, c);
  }
  return textWidth(text, scale);
}

void drawLabel(Image& im, int x, int y, std::string_view text, Rgb c, Rgb halo, int scale) {
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx)
      if (dx != 0 || dy != 0) drawText(im, x + dx, y + dy, text, halo, scale);
  drawText(im, x, y, text, c, scale);
}

double niceStep(double span, int count) {
  if (!(span > 0) || count < 1) return 1;
  const double raw = span / count;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}

} // namespace pave::report
