// Dense coarse registration: masked normalised cross-correlation (Padfield, IEEE TIP 2012) of two
// frames' wavelet band images, over a range of turns about z, by FFT.
#include "pave/registration.hpp"

#include <unsupported/Eigen/FFT>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <numeric>

namespace pave {
namespace {

using Complex = std::complex<double>;

// The smallest 2^a 3^b 5^c ≥ n: sizes kissfft transforms fast.
int fftSize(int n) {
  for (int m = std::max(1, n);; ++m) {
    int k = m;
    for (int f : {2, 3, 5})
      while (k % f == 0) k /= f;
    if (k == 1) return m;
  }
}

// A rows × cols complex image, row-major, transformed in place along both axes.
struct Spectrum {
  int rows = 0, cols = 0;
  std::vector<Complex> v;
  Spectrum(int r, int c) : rows(r), cols(c), v(static_cast<std::size_t>(r) * c) {}
  Complex& at(int r, int c) { return v[static_cast<std::size_t>(r) * cols + c]; }
};

// `filled`: rows from it on are zero (the padding of a forward transform), and stay zero along rows.
void fft2(Spectrum& s, bool inverse, Eigen::FFT<double>& fft, int filled) {
  std::vector<Complex> in(static_cast<std::size_t>(std::max(s.rows, s.cols))), out(in.size());
  for (int r = 0; r < std::min(filled, s.rows); ++r) {
    Complex* row = &s.at(r, 0);
    std::copy(row, row + s.cols, in.begin());
    inverse ? fft.inv(row, in.data(), s.cols) : fft.fwd(row, in.data(), s.cols);
  }
  for (int c = 0; c < s.cols; ++c) {
    for (int r = 0; r < s.rows; ++r) in[static_cast<std::size_t>(r)] = s.at(r, c);
    inverse ? fft.inv(out.data(), in.data(), s.rows) : fft.fwd(out.data(), in.data(), s.rows);
    for (int r = 0; r < s.rows; ++r) s.at(r, c) = out[static_cast<std::size_t>(r)];
  }
}

// Spectra of two real images packed as a + i·b: A(k) = (Z(k) + Z*(−k)) / 2, B(k) = (Z(k) − Z*(−k)) / 2i.
void unpack(const Spectrum& z, Spectrum& a, Spectrum& b) {
  for (int r = 0; r < z.rows; ++r)
    for (int c = 0; c < z.cols; ++c) {
      const Complex p = z.v[static_cast<std::size_t>(r) * z.cols + c];
      const Complex q =
          std::conj(z.v[static_cast<std::size_t>((z.rows - r) % z.rows) * z.cols + (z.cols - c) % z.cols]);
      a.at(r, c) = 0.5 * (p + q);
      b.at(r, c) = Complex(0, -0.5) * (p - q);
    }
}

struct Peak {
  double score = -1, overlap = 0;
  // score · √(cells compared): a correlation over few cells is high by chance far more often, so
  // peaks are ranked by how unlikely they are under no match (score ~ N(0, 1/cells)).
  double significance = 0;
  double yaw = 0, dx = 0, dy = 0; // m: target = R(yaw)(s − centre) + centre + (dx, dy)
};

// The turned source goes on a canvas with a margin for its corners; canvas and target are
// zero-padded to one transform size.
struct Canvas {
  double cell = 0;             // m, the band images'
  Eigen::Vector2d centre;      // the source's centre, which the turns are about
  std::size_t sourceCells = 0; // the source's data cells
  int rows = 0, cols = 0;      // the canvas's
  double x0 = 0, y0 = 0;       // m, the canvas's corner
  int R = 0, C = 0;            // the transforms'
};

Canvas canvasFor(const HeightGrid& a, const HeightGrid& b, const CorrelationParams& p) {
  Canvas k;
  k.cell = a.cell;
  const double h = k.cell;
  k.centre = Eigen::Vector2d(a.x0 + 0.5 * a.cols * h, a.y0 + 0.5 * a.rows * h);
  k.sourceCells =
      static_cast<std::size_t>(std::count_if(a.z.begin(), a.z.end(), [](float v) { return !std::isnan(v); }));
  const int margin = static_cast<int>(std::ceil(0.5 * std::max(a.rows, a.cols) * std::sin(p.maxYaw))) + 1;
  k.rows = a.rows + 2 * margin, k.cols = a.cols + 2 * margin;
  k.x0 = a.x0 - margin * h, k.y0 = a.y0 - margin * h;
  k.R = fftSize(k.rows + b.rows - 1), k.C = fftSize(k.cols + b.cols - 1);
  return k;
}

// The target's spectra, once for every turn: G, G² and its mask's M.
struct TargetSpectra {
  Spectrum G, G2, mask;
};

TargetSpectra targetSpectra(const HeightGrid& b, const Canvas& k) {
  Eigen::FFT<double> fft;
  TargetSpectra t{Spectrum(k.R, k.C), Spectrum(k.R, k.C), Spectrum(k.R, k.C)};
  Spectrum tz(k.R, k.C); // G + i·G²
  for (int r = 0; r < b.rows; ++r)
    for (int c = 0; c < b.cols; ++c)
      if (b.filled(r, c)) {
        const double g = b.at(r, c);
        tz.at(r, c) = Complex(g, g * g);
        t.mask.at(r, c) = 1;
      }
  fft2(tz, false, fft, b.rows);
  fft2(t.mask, false, fft, b.rows);
  unpack(tz, t.G, t.G2);
  return t;
}

// The source turned by `yaw` about its centre onto the canvas: F + i·F² in `sz`, its mask in `sm`.
// A canvas cell takes the source at the point it comes from, bilinear where all four cells are data.
void turnedSource(const HeightGrid& a, const Canvas& k, double yaw, Spectrum& sz, Spectrum& sm) {
  const double h = k.cell;
  const Eigen::Rotation2Dd back(-yaw);
  for (int r = 0; r < k.rows; ++r)
    for (int c = 0; c < k.cols; ++c) {
      const Eigen::Vector2d q =
          back * (Eigen::Vector2d(k.x0 + (c + 0.5) * h, k.y0 + (r + 0.5) * h) - k.centre) + k.centre;
      const double u = (q.x() - a.x0) / h - 0.5, v = (q.y() - a.y0) / h - 0.5;
      const int c0 = static_cast<int>(std::floor(u)), r0 = static_cast<int>(std::floor(v));
      if (r0 < 0 || c0 < 0 || r0 + 1 >= a.rows || c0 + 1 >= a.cols) continue;
      const float z00 = a.at(r0, c0), z01 = a.at(r0, c0 + 1), z10 = a.at(r0 + 1, c0),
                  z11 = a.at(r0 + 1, c0 + 1);
      if (std::isnan(z00) || std::isnan(z01) || std::isnan(z10) || std::isnan(z11)) continue;
      const double fu = u - c0, fv = v - r0;
      const double f = (1 - fv) * ((1 - fu) * z00 + fu * z01) + fv * ((1 - fu) * z10 + fu * z11);
      sz.at(r, c) = Complex(f, f * f);
      sm.at(r, c) = 1;
    }
}

// Per shift k (cells, canvas cell n over target cell n + k, stored at k mod size): the masked
// normalised cross-correlation, −1 where fewer cells than minOverlap compare, and N, the cells
// compared.
struct ShiftScores {
  std::vector<double> score, cells;
};

ShiftScores maskedCorrelation(const Spectrum& F, const Spectrum& F2, const Spectrum& sm,
                              const TargetSpectra& t, const Canvas& k, const CorrelationParams& p,
                              Eigen::FFT<double>& fft) {
  const int R = k.R, C = k.C;
  // corr(x, y)[k] = Σ x[n] y[n + k] ↔ conj(X)·Y. Two real results per inverse transform.
  Spectrum fg_n(R, C), f2_g2(R, C), f_g(R, C);
  for (std::size_t i = 0; i < fg_n.v.size(); ++i) {
    const Complex cF = std::conj(F.v[i]), cF2 = std::conj(F2.v[i]), cM = std::conj(sm.v[i]);
    fg_n.v[i] = cF * t.G.v[i] + Complex(0, 1) * (cM * t.mask.v[i]);    // SFG + i·N
    f2_g2.v[i] = cF2 * t.mask.v[i] + Complex(0, 1) * (cM * t.G2.v[i]); // SF² + i·SG²
    f_g.v[i] = cF * t.mask.v[i] + Complex(0, 1) * (cM * t.G.v[i]);     // SF + i·SG
  }
  fft2(fg_n, true, fft, R);
  fft2(f2_g2, true, fft, R);
  fft2(f_g, true, fft, R);
  ShiftScores out{std::vector<double>(static_cast<std::size_t>(R) * C, -1), {}};
  out.cells.resize(out.score.size());
  const double minCells = std::max(16.0, p.minOverlap * static_cast<double>(k.sourceCells));
  for (std::size_t i = 0; i < out.score.size(); ++i) {
    out.cells[i] = fg_n.v[i].imag();
    const double n = std::round(fg_n.v[i].imag());
    if (n < minCells) continue;
    const double sf = f_g.v[i].real(), sg = f_g.v[i].imag();
    const double num = fg_n.v[i].real() - sf * sg / n;
    const double vf = f2_g2.v[i].real() - sf * sf / n, vg = f2_g2.v[i].imag() - sg * sg / n;
    if (vf > 0 && vg > 0) out.score[i] = num / std::sqrt(vf * vg);
  }
  return out;
}

// The sub-cell offset of a parabola's vertex through (−1, m), (0, z), (1, q), within half a cell.
double parabolicVertex(double m, double z, double q) {
  const double d = m - 2 * z + q;
  return m > 0 && q > 0 && d < 0 ? std::clamp(0.5 * (m - q) / d, -0.5, 0.5) : 0.0;
}

// The local maxima of the scores (3 × 3, circular), the best `hypotheses` by significance, with a
// parabolic sub-cell shift.
std::vector<Peak> scorePeaks(const ShiftScores& s, const Canvas& k, const HeightGrid& b, double yaw,
                             const CorrelationParams& p, std::size_t& scored) {
  const int R = k.R, C = k.C;
  const double h = k.cell;
  const auto at = [&](int r, int c) {
    return s.score[static_cast<std::size_t>((r + R) % R) * C + static_cast<std::size_t>((c + C) % C)];
  };
  std::vector<Peak> peaks;
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < C; ++c) {
      const double v = at(r, c);
      if (v > -1) ++scored;
      if (v <= 0) continue;
      bool top = true;
      for (int dr = -1; dr <= 1 && top; ++dr)
        for (int dc = -1; dc <= 1 && top; ++dc)
          if ((dr || dc) && at(r + dr, c + dc) > v) top = false;
      if (!top) continue;
      const double kr = (r < R - k.rows + 1 ? r : r - R) + parabolicVertex(at(r - 1, c), v, at(r + 1, c));
      const double kc = (c < C - k.cols + 1 ? c : c - C) + parabolicVertex(at(r, c - 1), v, at(r, c + 1));
      const double cells = s.cells[static_cast<std::size_t>(r) * C + c];
      Peak pk;
      pk.score = v;
      pk.significance = v * std::sqrt(cells);
      pk.overlap = std::round(cells) / k.sourceCells;
      pk.yaw = yaw;
      pk.dx = b.x0 - k.x0 + kc * h;
      pk.dy = b.y0 - k.y0 + kr * h;
      peaks.push_back(pk);
    }
  const std::size_t keep = std::min<std::size_t>(peaks.size(), static_cast<std::size_t>(p.hypotheses));
  std::partial_sort(peaks.begin(), peaks.begin() + static_cast<std::ptrdiff_t>(keep), peaks.end(),
                    [](const Peak& x, const Peak& y) { return x.significance > y.significance; });
  peaks.resize(keep);
  return peaks;
}

// The best peaks of the source turned by `yaw` over the target.
std::vector<Peak> peaksAtYaw(const HeightGrid& a, const HeightGrid& b, const Canvas& k,
                             const TargetSpectra& t, double yaw, const CorrelationParams& p,
                             std::size_t& scored) {
  Eigen::FFT<double> fft;
  Spectrum sz(k.R, k.C), sm(k.R, k.C), F(k.R, k.C), F2(k.R, k.C);
  turnedSource(a, k, yaw, sz, sm);
  fft2(sz, false, fft, k.rows);
  fft2(sm, false, fft, k.rows);
  unpack(sz, F, F2);
  return scorePeaks(maskedCorrelation(F, F2, sm, t, k, p, fft), k, b, yaw, p, scored);
}

// The motions of the most significant peaks over every turn, one per place: the same motion at a
// neighbouring yaw is the same peak.
std::vector<CorrelationPeak> distinctMotions(std::vector<Peak> all, const Eigen::Vector2d& centre,
                                             double chance, const CorrelationParams& p) {
  std::sort(all.begin(), all.end(), [](const Peak& x, const Peak& y) {
    return x.significance > y.significance || (x.significance == y.significance && x.yaw < y.yaw);
  });
  std::vector<CorrelationPeak> out;
  for (const Peak& pk : all) {
    if (static_cast<int>(out.size()) >= p.hypotheses) break;
    RigidTransform T = RigidTransform::Identity();
    const Eigen::Rotation2Dd turn(pk.yaw);
    T.linear().topLeftCorner<2, 2>() = turn.toRotationMatrix();
    T.translation().head<2>() = centre - turn * centre + Eigen::Vector2d(pk.dx, pk.dy);
    const bool seen = std::any_of(out.begin(), out.end(), [&](const CorrelationPeak& q) {
      return (q.transform.translation() - T.translation()).norm() <
             3 * p.cell + 0.3 * std::abs(q.yaw - pk.yaw);
    });
    if (!seen) out.push_back({T, pk.score, pk.overlap, pk.yaw, pk.significance, chance});
  }
  return out;
}

} // namespace

HeightGrid correlationBands(const HeightGrid& grid, const TextureFeatures& f, const CorrelationParams& p) {
  HeightGrid band(grid.x0, grid.y0, grid.cell, grid.rows, grid.cols);
  const int k0 = std::max(1, p.firstLevel) - 1, k1 = std::min(f.levels, p.lastLevel);
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.cols; ++c) {
      if (!grid.filled(r, c)) continue;
      float v = 0;
      for (int k = k0; k < k1; ++k) v += f.at(r, c, k);
      band.at(r, c) = v;
    }
  HeightGrid out = coarsen(band, std::max(1, static_cast<int>(std::lround(p.cell / grid.cell))));
  // Local contrast normalisation: each value over the RMS of its neighbourhood, so that asphalt
  // texture weighs as much as a manhole's ribs and gap, whose pattern repeats; clipped at ±3.
  const int R = out.rows, C = out.cols, w = std::max(1, p.contrastWindow);
  std::vector<double> sat(static_cast<std::size_t>(R + 1) * (C + 1), 0.0), cnt(sat.size(), 0.0);
  for (int r = 0; r < R; ++r) {
    double row = 0, n = 0;
    for (int c = 0; c < C; ++c) {
      const float v = out.at(r, c);
      if (!std::isnan(v)) row += double(v) * v, n += 1;
      const std::size_t i = static_cast<std::size_t>(r + 1) * (C + 1) + c + 1, up = i - (C + 1);
      sat[i] = sat[up] + row;
      cnt[i] = cnt[up] + n;
    }
  }
  const auto box = [&](const std::vector<double>& t, int r0, int c0, int r1, int c1) {
    const auto at = [&](int rr, int cc) { return t[static_cast<std::size_t>(rr) * (C + 1) + cc]; };
    return at(r1, c1) - at(r0, c1) - at(r1, c0) + at(r0, c0);
  };
  HeightGrid normalised = out;
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < C; ++c) {
      if (std::isnan(out.at(r, c))) continue;
      const int r0 = std::max(0, r - w), r1 = std::min(R, r + w + 1), c0 = std::max(0, c - w),
                c1 = std::min(C, c + w + 1);
      const double rms = std::sqrt(box(sat, r0, c0, r1, c1) / std::max(1.0, box(cnt, r0, c0, r1, c1)));
      normalised.at(r, c) = rms > 0 ? static_cast<float>(std::clamp(out.at(r, c) / rms, -3.0, 3.0)) : 0.0f;
    }
  return normalised;
}

std::vector<CorrelationPeak> correlateFrames(const HeightGrid& sourceGrid, const TextureFeatures& source,
                                             const HeightGrid& targetGrid, const TextureFeatures& target,
                                             const CorrelationParams& p) {
  return correlateFrames(correlationBands(sourceGrid, source, p), correlationBands(targetGrid, target, p), p);
}

double bandCorrelation(const HeightGrid& a, const HeightGrid& b, const RigidTransform& T) {
  double sf = 0, sg = 0, sff = 0, sgg = 0, sfg = 0;
  std::size_t n = 0;
  for (int r = 0; r < a.rows; ++r)
    for (int c = 0; c < a.cols; ++c) {
      const float f = a.at(r, c);
      if (std::isnan(f)) continue;
      const Eigen::Vector2d xy = a.cellCentre(r, c);
      const Eigen::Vector3d q = T * Eigen::Vector3d(xy.x(), xy.y(), 0);
      double g = 0;
      if (!b.bilinear(q.x(), q.y(), g)) continue;
      sf += f, sg += g, sff += double(f) * f, sgg += g * g, sfg += f * g;
      ++n;
    }
  if (n < 16) return std::numeric_limits<double>::quiet_NaN();
  const double m = static_cast<double>(n);
  const double vf = sff - sf * sf / m, vg = sgg - sg * sg / m;
  return vf > 0 && vg > 0 ? (sfg - sf * sg / m) / std::sqrt(vf * vg) : 0.0;
}

std::vector<CorrelationPeak> correlateFrames(const HeightGrid& a, const HeightGrid& b,
                                             const CorrelationParams& p) {
  if (a.empty() || b.empty()) return {};
  const Canvas k = canvasFor(a, b, p);
  const TargetSpectra t = targetSpectra(b, k);
  const int steps = std::max(0, static_cast<int>(std::floor(p.maxYaw / p.yawStep + 1e-9)));
  std::vector<std::vector<Peak>> perYaw(static_cast<std::size_t>(2 * steps + 1));
  std::vector<std::size_t> scored(perYaw.size(), 0);
  tbb::parallel_for(0, 2 * steps + 1, [&](int s) {
    const auto i = static_cast<std::size_t>(s);
    perYaw[i] = peaksAtYaw(a, b, k, t, (s - steps) * p.yawStep, p, scored[i]);
  });
  std::vector<Peak> all;
  for (const auto& v : perYaw) all.insert(all.end(), v.begin(), v.end());
  // The best of N scores of unrelated images, each ~ N(0, 1) in significance, comes to about
  // √(2 ln N) (its Gumbel location; neighbouring shifts and turns are not independent, so fewer
  // count, and this errs high by a few tenths).
  const double n = static_cast<double>(std::accumulate(scored.begin(), scored.end(), std::size_t{0}));
  const double chance = n > 1 ? std::sqrt(2 * std::log(n)) : 0.0;
  return distinctMotions(std::move(all), k.centre, chance, p);
}

} // namespace pave
