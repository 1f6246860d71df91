// Macrotexture raster: a random field with a road-texture spectrum plus exposed aggregate and voids.
#include "detail.hpp"

#include <tbb/parallel_for.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>

namespace pave::synth {

namespace {

// What sets the presets apart (the rest are TextureParams' defaults).
struct Mix {
  double fieldRms, peakWavelength;                      // m
  double stoneMin, stoneMax, stoneCover, stoneExposure; // m, m, area fraction, protrusion / size
  double voidCover, voidDepth, reflectance;
};

// In TexturePreset order.
constexpr Mix kMixes[] = {
    // smooth: a worn fine-graded surface, the first paper's low-texture scene
    {0.0002, 0.005, 0.002, 0.006, 0.25, 0.08, 0.0, 0.3, 0.22},
    // dense: dense-graded asphalt concrete, MPD ≈ 0.5–0.8 mm
    {0.0005, 0.01, 0.002, 0.012, 0.5, 0.2, 0.02, 0.3, 0.2},
    // open-graded: a porous friction course, MPD ≈ 1.5–2.5 mm
    {0.0015, 0.02, 0.006, 0.02, 0.6, 0.3, 0.12, 0.4, 0.17},
    // chip-seal: a surface dressing of one-size chips on a thin binder, sharp and proud; the drawn area
    // 1.4 times the area (densely packed, chips touching and overlapping), 6–14 mm chips 1–3 mm proud
    {0.0003, 0.004, 0.006, 0.014, 1.4, 0.19, 0.0, 0.3, 0.16},
    // tined-concrete: transversely tined PCC, smooth mortar, grooves 3 mm wide and deep
    {0.00012, 0.004, 0.001, 0.004, 0.15, 0.08, 0.01, 0.3, 0.35},
    // worn: polished by traffic, flattened aggregate, little relief
    {0.00008, 0.008, 0.003, 0.012, 0.45, 0.03, 0.0, 0.3, 0.25}};

} // namespace

TextureParams texturePreset(TexturePreset p, double cell) {
  const Mix& m = kMixes[static_cast<std::size_t>(p)];
  TextureParams t;
  t.cell = cell;
  t.fieldRms = m.fieldRms;
  t.peakWavelength = m.peakWavelength;
  t.stoneMin = m.stoneMin;
  t.stoneMax = m.stoneMax;
  t.stoneCover = m.stoneCover;
  t.stoneExposure = m.stoneExposure;
  t.voidCover = m.voidCover;
  t.voidDepth = m.voidDepth;
  t.reflectance = m.reflectance;
  if (p == TexturePreset::ChipSeal) t.stoneShape = StoneShape::Chip;
  if (p == TexturePreset::TinedConcrete) {
    t.grooveWidth = 0.003;
    t.grooveDepth = 0.003;
    t.grooveSpacingMin = 0.013;
    t.grooveSpacingMax = 0.026;
  }
  return t;
}

namespace detail {

namespace {

struct Weights {
  int i0; // lattice node of weight 0, relative to the lattice start
  float w[4];
};

// Cubic B-spline weights of the lattice nodes around raster node c (value noise smoothed to C2).
std::vector<Weights> splineWeights(int n, double cellsPerNode, double shift, int latticeStart) {
  std::vector<Weights> out(static_cast<std::size_t>(n));
  for (int c = 0; c < n; ++c) {
    const double u = c / cellsPerNode + shift;
    const double fl = std::floor(u), t = u - fl;
    const double t2 = t * t, t3 = t2 * t;
    Weights& w = out[static_cast<std::size_t>(c)];
    w.i0 = static_cast<int>(fl) - 1 - latticeStart;
    w.w[0] = static_cast<float>((1 - t) * (1 - t) * (1 - t) / 6);
    w.w[1] = static_cast<float>((3 * t3 - 6 * t2 + 4) / 6);
    w.w[2] = static_cast<float>((-3 * t3 + 3 * t2 + 3 * t + 1) / 6);
    w.w[3] = static_cast<float>(t3 / 6);
  }
  return out;
}

// Adds amplitude · (B-spline value noise with node spacing `spacing`) to the raster, separably.
void addOctave(Raster& r, double spacing, double amplitude, std::uint64_t seed) {
  const double cellsPerNode = spacing / r.cell;
  Rng shiftRng(key(seed, 0x5f));
  const double sx = shiftRng.uniform(), sy = shiftRng.uniform();
  const int ixStart = static_cast<int>(std::floor(sx)) - 1, iyStart = static_cast<int>(std::floor(sy)) - 1;
  const int nxL = static_cast<int>(std::floor((r.nx - 1) / cellsPerNode + sx)) + 3 - ixStart;
  const int nyL = static_cast<int>(std::floor((r.ny - 1) / cellsPerNode + sy)) + 3 - iyStart;
  const auto wx = splineWeights(r.nx, cellsPerNode, sx, ixStart);
  const auto wy = splineWeights(r.ny, cellsPerNode, sy, iyStart);

  // Pass 1: along x, for every lattice row.
  std::vector<float> rows(static_cast<std::size_t>(nyL) * r.nx);
  tbb::parallel_for(0, nyL, [&](int jj) {
    std::vector<float> lattice(static_cast<std::size_t>(nxL));
    const auto j = static_cast<std::uint64_t>(static_cast<std::int64_t>(jj + iyStart));
    for (int ii = 0; ii < nxL; ++ii)
      lattice[static_cast<std::size_t>(ii)] = static_cast<float>(
          hashSigned(key(seed, static_cast<std::uint64_t>(static_cast<std::int64_t>(ii + ixStart)), j)));
    float* out = &rows[static_cast<std::size_t>(jj) * r.nx];
    for (int c = 0; c < r.nx; ++c) {
      const Weights& w = wx[static_cast<std::size_t>(c)];
      const float* g = &lattice[static_cast<std::size_t>(w.i0)];
      out[c] = w.w[0] * g[0] + w.w[1] * g[1] + w.w[2] * g[2] + w.w[3] * g[3];
    }
  });
  // Pass 2: along y.
  const auto a = static_cast<float>(amplitude);
  tbb::parallel_for(0, r.ny, [&](int j) {
    const Weights& w = wy[static_cast<std::size_t>(j)];
    const float* g0 = &rows[static_cast<std::size_t>(w.i0) * r.nx];
    const float *g1 = g0 + r.nx, *g2 = g1 + r.nx, *g3 = g2 + r.nx;
    float* out = &r.v[static_cast<std::size_t>(j) * r.nx];
    for (int c = 0; c < r.nx; ++c)
      out[c] += a * (w.w[0] * g0[c] + w.w[1] * g1[c] + w.w[2] * g2[c] + w.w[3] * g3[c]);
  });
}

// Sum and sum of squares in a fixed order (per row in parallel, rows added serially).
std::pair<double, double> moments(const Raster& r) {
  std::vector<double> s(static_cast<std::size_t>(r.ny)), s2(static_cast<std::size_t>(r.ny));
  tbb::parallel_for(0, r.ny, [&](int j) {
    double a = 0, b = 0;
    const float* p = &r.v[static_cast<std::size_t>(j) * r.nx];
    for (int c = 0; c < r.nx; ++c) {
      a += p[c];
      b += static_cast<double>(p[c]) * p[c];
    }
    s[static_cast<std::size_t>(j)] = a;
    s2[static_cast<std::size_t>(j)] = b;
  });
  double a = 0, b = 0;
  for (std::size_t j = 0; j < s.size(); ++j) {
    a += s[j];
    b += s2[j];
  }
  const double n = static_cast<double>(r.v.size());
  return {a / n, b / n};
}

// One stone (or void): an elliptical cap on the binder level at its centre; or a chip (Chips::shapes).
struct Blob {
  double cx, cy, a, b, cosA, sinA, height, base;
  int chip = -1; // index into Chips::shapes, −1 for a cap
};

// A chip's outline, the convex polygon {ρ < 1}, ρ(dx, dy) = max over the sides k of gx[k]·dx + gy[k]·dy.
struct ChipShape {
  int facets = 0;
  std::array<double, 8> gx{}, gy{}; // 1/m, each side's outward normal over its distance from the centre
  double tiltX = 0, tiltY = 0;      // 1/m, the flat top rises by height·(tiltX·dx + tiltY·dy)
};

struct Chips {
  std::vector<Blob> blobs;
  std::vector<ChipShape> shapes;
};

// Draws blobs with sizes ∝ d^-3 (each size class covers a similar share of the area) until `cover`
// of the domain is covered; only sizes of at least two raster cells are drawn (finer ones would alias).
std::vector<Blob> drawBlobs(const Raster& r, double dMin, double dMax, double cover, double relHeight,
                            std::uint64_t seed) {
  std::vector<Blob> out;
  const double lo = std::max(dMin, 2 * r.cell);
  if (!(cover > 0) || lo >= dMax) return out;
  const double share = std::log(dMax / lo) / std::log(dMax / dMin);
  const double area = (r.nx - 1) * r.cell * (r.ny - 1) * r.cell;
  const double target = cover * share * area;
  const double ilo = 1 / (lo * lo), ihi = 1 / (dMax * dMax);
  // Blob q takes draws 6q … 6q + 5 of the stream: batches are drawn in parallel, then kept in order
  // until the cover is reached, which gives the blobs of one serial loop over the stream.
  constexpr std::uint64_t kDraws = 6;
  constexpr std::size_t kBatch = 1 << 15;
  std::vector<Blob> batch(kBatch);
  std::vector<double> blobArea(kBatch);
  double covered = 0;
  for (std::size_t first = 0; covered < target; first += kBatch) {
    tbb::parallel_for(std::size_t{0}, kBatch, [&](std::size_t q) {
      Rng rng(seed);
      rng.discard((first + q) * kDraws);
      const double d = 1 / std::sqrt(ilo - rng.uniform() * (ilo - ihi));
      Blob s{};
      s.cx = r.x0 + rng.uniform() * (r.nx - 1) * r.cell;
      s.cy = r.y0 + rng.uniform() * (r.ny - 1) * r.cell;
      s.a = d / 2;
      s.b = s.a * rng.uniform(0.55, 1.0);
      const double angle = rng.uniform(0, std::numbers::pi);
      s.cosA = std::cos(angle);
      s.sinA = std::sin(angle);
      s.height = relHeight * d * rng.uniform(0.7, 1.3);
      s.base = r.bilinear(s.cx, s.cy);
      batch[q] = s;
      blobArea[q] = std::numbers::pi * s.a * s.b;
    });
    for (std::size_t q = 0; q < kBatch && covered < target; ++q) {
      covered += blobArea[q];
      out.push_back(batch[q]);
    }
  }
  return out;
}

// Chips of one size class (sizes uniform in [dMin, dMax]) until the drawn area is `cover` times the
// domain's (above 1 they touch and overlap): convex polygons of 5–8 sides on an ellipse of axis ratio
// 0.6–1, standing relHeight · d proud of the binder, with flat, slightly tilted tops. Chip q's draws
// come from its own key.
Chips drawChips(const Raster& r, double dMin, double dMax, double cover, double relHeight,
                std::uint64_t seed) {
  Chips out;
  const double lo = std::max(dMin, 2 * r.cell);
  if (!(cover > 0) || lo >= dMax) return out;
  const double target = cover * (r.nx - 1) * r.cell * (r.ny - 1) * r.cell;
  double covered = 0;
  while (covered < target) {
    Rng rng(key(seed, out.blobs.size()));
    const double d = rng.uniform(lo, dMax);
    Blob s{};
    s.cx = r.x0 + rng.uniform() * (r.nx - 1) * r.cell;
    s.cy = r.y0 + rng.uniform() * (r.ny - 1) * r.cell;
    s.a = s.b = d / 2;
    s.chip = static_cast<int>(out.shapes.size());
    ChipShape c;
    c.facets = 5 + static_cast<int>(rng.below(4));
    const double turn = rng.uniform(0, 2 * std::numbers::pi), squash = rng.uniform(0.6, 1.0);
    std::array<Eigen::Vector2d, 8> v;
    for (int k = 0; k < c.facets; ++k) {
      const double theta = 2 * std::numbers::pi * (k + rng.uniform(-0.3, 0.3)) / c.facets;
      const double rad = s.a * rng.uniform(0.8, 1.0);
      v[static_cast<std::size_t>(k)] =
          Eigen::Rotation2Dd(turn) * Eigen::Vector2d(rad * std::cos(theta), squash * rad * std::sin(theta));
    }
    double area = 0;
    for (int k = 0; k < c.facets; ++k) {
      const Eigen::Vector2d& p = v[static_cast<std::size_t>(k)];
      const Eigen::Vector2d& q = v[static_cast<std::size_t>((k + 1) % c.facets)];
      const Eigen::Vector2d n(q.y() - p.y(), p.x() - q.x()); // outward: the vertices run counter-clockwise
      const double dist = n.dot(p);
      c.gx[static_cast<std::size_t>(k)] = n.x() / dist;
      c.gy[static_cast<std::size_t>(k)] = n.y() / dist;
      area += 0.5 * (p.x() * q.y() - q.x() * p.y());
    }
    c.tiltX = rng.uniform(-0.15, 0.15) / s.a;
    c.tiltY = rng.uniform(-0.15, 0.15) / s.a;
    s.height = relHeight * d * rng.uniform(0.7, 1.3);
    s.base = r.bilinear(s.cx, s.cy);
    covered += area;
    out.blobs.push_back(s);
    out.shapes.push_back(c);
  }
  return out;
}

// Tined grooves across the raster (lines of constant y), centre to centre spacing drawn uniformly from
// [grooveSpacingMin, grooveSpacingMax], each 0.85–1.15 × grooveWidth wide and 0.8–1.2 × grooveDepth
// deep: flat-bottomed, each wall 30 % of the width. Averaged over each raster row, so any cell size
// holds the grooves' mean depth.
void carveGrooves(Raster& r, const TextureParams& p, std::uint64_t seed) {
  struct Groove {
    double y, half, depth; // m
  };
  std::vector<Groove> grooves;
  Rng rng(seed);
  const double yEnd = r.y0 + (r.ny - 1) * r.cell + p.grooveWidth;
  for (double y = r.y0 - p.grooveWidth + rng.uniform(0, p.grooveSpacingMax); y < yEnd;
       y += rng.uniform(p.grooveSpacingMin, p.grooveSpacingMax)) {
    const double half = p.grooveWidth * rng.uniform(0.85, 1.15) / 2;
    grooves.push_back({y, half, p.grooveDepth * rng.uniform(0.8, 1.2)});
  }
  constexpr int sub = 8;
  std::vector<float> profile(static_cast<std::size_t>(r.ny));
  std::size_t first = 0;
  for (int j = 0; j < r.ny; ++j) {
    const double yc = r.y0 + j * r.cell;
    while (first < grooves.size() && grooves[first].y + grooves[first].half < yc - r.cell) ++first;
    double sum = 0;
    for (int q = 0; q < sub; ++q) {
      const double y = yc + ((q + 0.5) / sub - 0.5) * r.cell;
      double depth = 0;
      for (std::size_t m = first; m < grooves.size() && grooves[m].y - grooves[m].half <= y; ++m) {
        const Groove& g = grooves[m];
        const double u = std::abs(y - g.y);
        if (u < g.half) depth = std::max(depth, g.depth * smoothstep((g.half - u) / (0.6 * g.half)));
      }
      sum += depth;
    }
    profile[static_cast<std::size_t>(j)] = static_cast<float>(sum / sub);
  }
  tbb::parallel_for(0, r.ny, [&](int j) {
    const float g = profile[static_cast<std::size_t>(j)];
    if (g == 0) return;
    float* row = &r.v[static_cast<std::size_t>(j) * r.nx];
    for (int i = 0; i < r.nx; ++i) row[i] -= g;
  });
}

// Splats blobs into row bands in parallel; `raise` keeps the max (stones), else the min (voids), so
// the result does not depend on the order of the blobs.
void splat(Raster& r, const std::vector<Blob>& blobs, bool raise, const std::vector<ChipShape>& chips = {}) {
  constexpr int band = 64;
  const int bands = (r.ny + band - 1) / band;
  std::vector<std::vector<std::uint32_t>> inBand(static_cast<std::size_t>(bands));
  for (std::uint32_t k = 0; k < blobs.size(); ++k) {
    const Blob& s = blobs[k];
    const int j0 = std::max(0, static_cast<int>(std::floor((s.cy - s.a - r.y0) / r.cell)));
    const int j1 = std::min(r.ny - 1, static_cast<int>(std::ceil((s.cy + s.a - r.y0) / r.cell)));
    for (int b = j0 / band; b <= j1 / band && b < bands; ++b)
      inBand[static_cast<std::size_t>(b)].push_back(k);
  }
  tbb::parallel_for(0, bands, [&](int b) {
    const int jb0 = b * band, jb1 = std::min(r.ny - 1, jb0 + band - 1);
    for (std::uint32_t k : inBand[static_cast<std::size_t>(b)]) {
      const Blob& s = blobs[k];
      const int j0 = std::max(jb0, static_cast<int>(std::floor((s.cy - s.a - r.y0) / r.cell)));
      const int j1 = std::min(jb1, static_cast<int>(std::ceil((s.cy + s.a - r.y0) / r.cell)));
      const int i0 = std::max(0, static_cast<int>(std::floor((s.cx - s.a - r.x0) / r.cell)));
      const int i1 = std::min(r.nx - 1, static_cast<int>(std::ceil((s.cx + s.a - r.x0) / r.cell)));
      for (int j = j0; j <= j1; ++j) {
        float* row = &r.v[static_cast<std::size_t>(j) * r.nx];
        const double dy = r.y0 + j * r.cell - s.cy;
        for (int i = i0; i <= i1; ++i) {
          const double dx = r.x0 + i * r.cell - s.cx;
          if (s.chip >= 0) { // a chip: flat top, sides falling over the outer fifth of its radius
            const ChipShape& c = chips[static_cast<std::size_t>(s.chip)];
            double rho = 0;
            for (int f = 0; f < c.facets; ++f)
              rho = std::max(rho,
                             c.gx[static_cast<std::size_t>(f)] * dx + c.gy[static_cast<std::size_t>(f)] * dy);
            if (rho >= 1) continue;
            const double top = s.height * (1 + c.tiltX * dx + c.tiltY * dy);
            row[i] = std::max(row[i], static_cast<float>(s.base + top * std::min(1.0, (1 - rho) / 0.2)));
            continue;
          }
          const double u = (dx * s.cosA + dy * s.sinA) / s.a, v = (-dx * s.sinA + dy * s.cosA) / s.b;
          const double rho2 = u * u + v * v;
          if (rho2 >= 1) continue;
          if (raise) {
            // A rounded stone partly embedded in the binder: its rim sits a quarter height below.
            const auto z = static_cast<float>(s.base + s.height * (std::sqrt(1 - rho2) - 0.25));
            row[i] = std::max(row[i], z);
          } else {
            const auto z = static_cast<float>(s.base - s.height * std::sqrt(1 - rho2));
            row[i] = std::min(row[i], z);
          }
        }
      }
    }
  });
}

} // namespace

Raster renderTexture(const TextureParams& p, const Eigen::AlignedBox2d& domain, std::uint64_t seed) {
  if (!(p.cell > 0)) throw Error("synth", {}, {}, "texture cell must be positive");
  if (p.grooveDepth > 0 &&
      !(p.grooveWidth > 0 && p.grooveSpacingMin >= p.grooveWidth && p.grooveSpacingMax >= p.grooveSpacingMin))
    throw Error("synth", {}, {},
                "groove spacing must be at least the groove width, its maximum at least its minimum");
  const Eigen::Vector2d size = domain.sizes();
  const double nx = std::ceil(size.x() / p.cell) + 1, ny = std::ceil(size.y() / p.cell) + 1;
  if (!(nx * ny <= 4e8))
    throw Error("synth", {}, {},
                "texture raster of " + std::to_string(static_cast<long long>(nx)) + " x " +
                    std::to_string(static_cast<long long>(ny)) +
                    " cells is too large; use a coarser texture cell");
  Raster r;
  r.x0 = domain.min().x();
  r.y0 = domain.min().y();
  r.cell = p.cell;
  r.inv = 1 / p.cell;
  r.nx = static_cast<int>(nx);
  r.ny = static_cast<int>(ny);
  r.v.assign(static_cast<std::size_t>(r.nx) * static_cast<std::size_t>(r.ny), 0.0f);

  // Octaves of the random field, halving the wavelength from wavelengthMax; node spacing λ/2. The
  // amplitude follows a texture spectrum peaked at peakWavelength (rising ∝ λ below, falling ∝ 1/λ above).
  int octave = 0;
  for (double lambda = p.wavelengthMax; lambda >= std::max(p.wavelengthMin, 2 * p.cell) * 0.999;
       lambda /= 2, ++octave) {
    const double amp = lambda <= p.peakWavelength ? lambda / p.peakWavelength : p.peakWavelength / lambda;
    addOctave(r, lambda / 2, amp, key(seed, 0x7e47, static_cast<std::uint64_t>(octave)));
  }
  if (octave > 0 && p.fieldRms > 0) {
    const auto [mean, meanSq] = moments(r);
    const double rms = std::sqrt(std::max(meanSq - mean * mean, 1e-30));
    const auto scale = static_cast<float>(p.fieldRms / rms), shift = static_cast<float>(mean);
    tbb::parallel_for(std::size_t{0}, r.v.size(), [&](std::size_t k) { r.v[k] = (r.v[k] - shift) * scale; });
  } else {
    std::fill(r.v.begin(), r.v.end(), 0.0f);
  }

  if (p.stoneShape == StoneShape::Chip) {
    const Chips chips =
        drawChips(r, p.stoneMin, p.stoneMax, p.stoneCover, p.stoneExposure, key(seed, 0x570e));
    splat(r, chips.blobs, true, chips.shapes);
  } else {
    splat(r, drawBlobs(r, p.stoneMin, p.stoneMax, p.stoneCover, p.stoneExposure, key(seed, 0x570e)), true);
  }
  splat(r, drawBlobs(r, p.stoneMin, p.stoneMax, p.voidCover, p.voidDepth, key(seed, 0x701d)), false);
  if (p.grooveDepth > 0 && p.grooveWidth > 0) carveGrooves(r, p, key(seed, 0x6007e));

  // Mean zero, so the intact surface lies on the base plane on average.
  const auto mean = static_cast<float>(moments(r).first);
  tbb::parallel_for(std::size_t{0}, r.v.size(), [&](std::size_t k) { r.v[k] -= mean; });
  return r;
}

} // namespace detail
} // namespace pave::synth
