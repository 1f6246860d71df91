// The report's small raster drawing layer: an RGB image, lines, polygons, text in an embedded 5 × 8
// bitmap font, colour maps. Pixel (0, 0) is the top left; coordinates are pixels (double, sub-pixel
// positions round to the nearest pixel). Drawing outside the image is clipped. Not thread-safe per
// image; distinct images are independent.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace pave::report {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
};

constexpr Rgb kBlack{0, 0, 0}, kWhite{255, 255, 255}, kGrey{128, 128, 128};

struct Image {
  int width = 0, height = 0;
  std::vector<Rgb> pixels; // row-major, width · height

  Image(int width, int height, Rgb fill = kWhite);
  bool inside(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
  Rgb& at(int x, int y) { return pixels[static_cast<std::size_t>(y) * width + x]; }
  // `alpha` 1 paints over, 0 leaves the pixel as it is.
  void blend(int x, int y, Rgb c, double alpha = 1.0);
};

// A line of the given width (pixels), square brush.
void drawLine(Image& im, Eigen::Vector2d a, Eigen::Vector2d b, Rgb c, int width = 1);
void drawPolyline(Image& im, std::span<const Eigen::Vector2d> points, Rgb c, int width = 1,
                  bool closed = false);
// Scan-line fill (even-odd rule).
void fillPolygon(Image& im, std::span<const Eigen::Vector2d> points, Rgb c, double alpha = 1.0);
void fillRect(Image& im, int x0, int y0, int x1, int y1, Rgb c, double alpha = 1.0); // [x0, x1) × [y0, y1)
void drawRect(Image& im, int x0, int y0, int x1, int y1, Rgb c);

// Text in the 5 × 8 font, each font pixel `scale` × `scale` image pixels, top left at (x, y); printable
// ASCII (other bytes draw as '?'). Returns the width drawn.
int drawText(Image& im, int x, int y, std::string_view text, Rgb c, int scale = 2);
int textWidth(std::string_view text, int scale = 2);
constexpr int textHeight(int scale = 2) { return 8 * scale; }
// Text with a one-pixel-wide halo of `halo` around every glyph pixel, readable on any background.
void drawLabel(Image& im, int x, int y, std::string_view text, Rgb c, Rgb halo, int scale = 2);

// The 5 × 8 glyph of a character: 8 rows (the last for descenders), bit 4 the leftmost column.
std::span<const std::uint8_t, 8> glyph(char ch);

// Colour maps over t in [0, 1] (clamped).
Rgb heat(double t);             // pale yellow → red → dark purple (depths)
Rgb terrain(double t);          // green → brown → white (heights)
Rgb shade(Rgb c, double light); // c scaled by light in [0, 1.3], clamped

// A "nice" tick step (1, 2 or 5 × 10^k) giving about `count` ticks over `span`.
double niceStep(double span, int count);

// PNG bytes of the image (GDAL's PNG driver).
std::string encodePng(const Image& im);

} // namespace pave::report
