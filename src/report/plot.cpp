// The transverse-profile picture: a few profiles across the lane (the one with the deepest rut among
// them), each with its wire line and, per wheel path, the straightedge resting on the profile and the
// rut depth it measures.
#include "image.hpp"
#include "pave/report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>

namespace pave {

namespace {

using namespace report;

constexpr int kWidth = 1200, kPanel = 270, kLeft = 80, kRight = 20, kTop = 44, kBottom = 40;
const Rgb kProfile{60, 60, 60}, kWire{30, 110, 230}, kStraightedge{220, 40, 40};

std::string depthValue(const RutDepth& r) {
  return r.measured() ? fmt::format("{:.1f}", r.depth * 1e3) : "-";
}
std::string depthText(const RutDepth& r) { return r.measured() ? depthValue(r) + " mm" : "-"; }

double deepest(const ProfileRuts& p) {
  double d = -INFINITY;
  for (const RutDepth* r : {&p.straightedge.left, &p.straightedge.right})
    if (r->measured()) d = std::max(d, r->depth);
  return d;
}

// Up to three profiles by position: the deepest and two spread over the section.
std::vector<std::size_t> chosen(const Detection& d) {
  const std::size_t n = std::min(d.transverse.size(), d.profiles.size());
  if (n == 0) return {};
  std::size_t best = 0;
  for (std::size_t i = 1; i < n; ++i)
    if (deepest(d.profiles[i]) > deepest(d.profiles[best])) best = i;
  std::vector<std::size_t> out{n / 4, best, (3 * n) / 4};
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

// The height of the profile at one of its stations (a straightedge rests on samples).
double heightAt(const TransverseProfile& p, double u) {
  const auto it = std::lower_bound(p.u.begin(), p.u.end(), u - 1e-9);
  return it == p.u.end() ? NAN : p.z[static_cast<std::size_t>(it - p.u.begin())];
}

// A panel's plot area and its scales: stations across, heights up.
struct PanelScale {
  int x0 = 0, x1 = 0, y0 = 0, y1 = 0; // pixels, the plot area
  double ulo = 0, uhi = 0;            // m, the stations it spans
  double zlo = 0, zhi = 0;            // m, the heights it spans
  double ztop = 0;                    // m, the profile's highest sample

  Eigen::Vector2d px(double u, double z) const {
    return Eigen::Vector2d(x0 + (u - ulo) / (uhi - ulo) * (x1 - x0),
                           y1 - (z - zlo) / (zhi - zlo) * (y1 - y0));
  }
};

// The scales of the panel at `top` for a profile; none when it has no sample.
std::optional<PanelScale> panelScale(int top, const TransverseProfile& p) {
  double zlo = INFINITY, zhi = -INFINITY;
  for (double z : p.z)
    if (std::isfinite(z)) {
      zlo = std::min(zlo, z);
      zhi = std::max(zhi, z);
    }
  if (!std::isfinite(zlo)) return std::nullopt;
  const double ztop = zhi, pad = std::max(0.002, 0.1 * (zhi - zlo));
  zlo -= pad;
  // Above the highest sample: the padding and a line of text (depth labels over the straightedge).
  constexpr double kPlotHeight = kPanel - kTop - kBottom, kLabelRoom = 2 * 8 + 10; // pixels
  zhi += pad + (zhi + pad - zlo) * kLabelRoom / (kPlotHeight - kLabelRoom);
  PanelScale s;
  s.x0 = kLeft, s.x1 = kWidth - kRight, s.y0 = top + kTop, s.y1 = top + kPanel - kBottom;
  s.ulo = p.u.front(), s.uhi = p.u.back();
  s.zlo = zlo, s.zhi = zhi, s.ztop = ztop;
  return s;
}

// Axes: stations in m, heights in mm from the profile's highest sample.
void drawAxes(Image& im, const PanelScale& s) {
  drawRect(im, s.x0, s.y0, s.x1 + 1, s.y1 + 1, kBlack);
  const double us = niceStep(s.uhi - s.ulo, 8);
  for (double u = std::ceil(s.ulo / us) * us; u <= s.uhi; u += us) {
    const int x = static_cast<int>(std::lround(s.px(u, s.zlo).x()));
    fillRect(im, x, s.y1, x + 1, s.y1 + 5, kBlack);
    const std::string label = fmt::format("{:.{}f}", u, us < 0.1 ? 2 : 1);
    drawText(im, x - textWidth(label) / 2, s.y1 + 8, label, kBlack);
  }
  drawText(im, s.x1 - textWidth("across the lane, m"), s.y1 + 24, "across the lane, m", kBlack);
  const double zs = niceStep((s.zhi - s.zlo) * 1e3, 4) * 1e-3;
  for (double z = s.ztop; z >= s.zlo; z -= zs) {
    const int y = static_cast<int>(std::lround(s.px(s.ulo, z).y()));
    fillRect(im, s.x0 - 5, y, s.x0, y + 1, kBlack);
    for (int x = s.x0 + 2; x < s.x1; x += 8) im.blend(x, y, kGrey, 0.5); // grid line
    const std::string label = fmt::format("{:.0f}", (z - s.ztop) * 1e3);
    drawText(im, s.x0 - 8 - textWidth(label), y - textHeight() / 2, label, kBlack);
  }
  drawText(im, 8, s.y0 - 14, "mm", kBlack);
}

// The profile, broken where it has no sample, and its wire line.
void drawProfile(Image& im, const PanelScale& s, const TransverseProfile& p, const Wire& wire) {
  std::vector<Eigen::Vector2d> run;
  for (std::size_t i = 0; i <= p.u.size(); ++i) {
    if (i < p.u.size() && std::isfinite(p.z[i])) {
      run.push_back(s.px(p.u[i], p.z[i]));
      continue;
    }
    drawPolyline(im, run, kProfile, 2);
    run.clear();
  }
  std::vector<Eigen::Vector2d> line;
  for (std::size_t i = 0; i < wire.u.size(); ++i) line.push_back(s.px(wire.u[i], wire.z[i]));
  drawPolyline(im, line, kWire, 2);
}

// A wheel path's straightedge on its supports, and the rut depth under it as a dashed line with
// its label.
void drawStraightedge(Image& im, const PanelScale& s, const TransverseProfile& p, const RutDepth& r) {
  if (!r.measured()) return;
  const double za = heightAt(p, r.supportLeft), zb = heightAt(p, r.supportRight);
  const double zs0 = heightAt(p, r.station);
  if (!std::isfinite(za) || !std::isfinite(zb) || !std::isfinite(zs0)) return;
  drawLine(im, s.px(r.supportLeft, za), s.px(r.supportRight, zb), kStraightedge, 3);
  const double t =
      r.supportRight > r.supportLeft ? (r.station - r.supportLeft) / (r.supportRight - r.supportLeft) : 0;
  const Eigen::Vector2d from = s.px(r.station, za + t * (zb - za)), to = s.px(r.station, zs0);
  for (double y = from.y(); y < to.y(); y += 6)
    drawLine(im, {from.x(), y}, {from.x(), std::min(y + 3, to.y())}, kStraightedge, 1);
  // The depth beside the middle of its dashed line, on the side with more room.
  const std::string label = depthText(r);
  const int lx = to.x() + 8 + textWidth(label) < s.x1 ? static_cast<int>(to.x()) + 8
                                                      : static_cast<int>(to.x()) - 8 - textWidth(label);
  // A short line leaves no room beside it: the depth goes above the straightedge, where the profile,
  // lower than the straightedge, leaves the panel clear.
  const int ly = to.y() - from.y() > 2 * textHeight() + 8
                     ? static_cast<int>(0.5 * (from.y() + to.y())) - textHeight() / 2
                     : static_cast<int>(from.y()) - textHeight() - 5;
  drawLabel(im, lx, ly, label, kStraightedge, kWhite);
}

void panel(Image& im, int top, const TransverseProfile& p, const ProfileRuts& ruts) {
  const Wire wire = wireRuts(p);
  const std::optional<PanelScale> s = panelScale(top, p);
  if (!s) return;
  drawAxes(im, *s);
  drawProfile(im, *s, p, wire);
  for (const RutDepth* r : {&ruts.straightedge.left, &ruts.straightedge.right})
    drawStraightedge(im, *s, p, *r);
  const std::string title = fmt::format("Profile at {:.2f} m:", ruts.position) + " straightedge " +
                            depthValue(ruts.straightedge.left) + " / " + depthValue(ruts.straightedge.right) +
                            " mm, wire " + depthValue(ruts.wire.left) + " / " + depthValue(ruts.wire.right) +
                            " mm (left / right)";
  drawText(im, 8, top + 6, title, kBlack);
}

} // namespace

std::string profilesPng(const Detection& d) {
  const std::vector<std::size_t> pick = chosen(d);
  const int legend = 34;
  Image im(kWidth, legend + kPanel * std::max<int>(1, static_cast<int>(pick.size())));
  int x = kLeft;
  for (const auto& [colour, name] : {std::pair{kProfile, "profile"}, std::pair{kWire, "wire line"},
                                     std::pair{kStraightedge, "straightedge and its rut depth"}}) {
    fillRect(im, x, 14, x + 28, 17, colour);
    x += 36 + drawText(im, x + 36, 9, name, kBlack) + 24;
  }
  if (pick.empty()) drawText(im, kLeft, legend + 40, "no transverse profile", kBlack);
  for (std::size_t k = 0; k < pick.size(); ++k)
    panel(im, legend + static_cast<int>(k) * kPanel, d.transverse[pick[k]], d.profiles[pick[k]]);
  return encodePng(im);
}

} // namespace pave
