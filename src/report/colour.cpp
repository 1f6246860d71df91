// Colour maps of the report's pictures, linear between anchor colours.
#include "image.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace pave::report {

namespace {

template <std::size_t N> Rgb interpolate(const std::array<Rgb, N>& anchors, double t) {
  t = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0) * (N - 1);
  const std::size_t i = std::min(N - 2, static_cast<std::size_t>(t));
  const double f = t - static_cast<double>(i);
  const auto mix = [f](std::uint8_t a, std::uint8_t b) {
    return static_cast<std::uint8_t>(std::lround(a + f * (b - a)));
  };
  return {mix(anchors[i].r, anchors[i + 1].r), mix(anchors[i].g, anchors[i + 1].g),
          mix(anchors[i].b, anchors[i + 1].b)};
}

} // namespace

Rgb heat(double t) {
  // pale yellow → orange → red → dark purple: deeper is darker and hotter
  static constexpr std::array<Rgb, 6> kAnchors{
      {{255, 245, 170}, {254, 204, 92}, {253, 141, 60}, {227, 26, 28}, {150, 0, 45}, {60, 0, 60}}};
  return interpolate(kAnchors, t);
}

Rgb terrain(double t) {
  static constexpr std::array<Rgb, 5> kAnchors{
      {{46, 110, 70}, {130, 170, 90}, {215, 200, 140}, {170, 125, 90}, {240, 235, 230}}};
  return interpolate(kAnchors, t);
}

Rgb shade(Rgb c, double light) {
  const auto s = [light](std::uint8_t v) {
    return static_cast<std::uint8_t>(std::clamp(std::lround(v * light), 0L, 255L));
  };
  return {s(c.r), s(c.g), s(c.b)};
}

} // namespace pave::report
