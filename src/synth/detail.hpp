// Private parts of src/synth/: the counter-based RNG, the surface's data and its shape functions.
#pragma once

#include "pave/synth.hpp"

#include <tbb/parallel_for.h>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <utility>
#include <vector>

namespace pave::synth::detail {

// ---- counter-based randomness (SplitMix64): a value is a pure function of its key, so draws made in
// parallel, or in any order, are the same on every run and thread count.

constexpr std::uint64_t mix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

constexpr std::uint64_t key(std::uint64_t seed, std::uint64_t a, std::uint64_t b = 0, std::uint64_t c = 0) {
  return mix64(mix64(mix64(mix64(seed) ^ a) ^ b) ^ c);
}

// A SplitMix64 stream started from a key. Platform-independent (no std:: distributions).
class Rng {
public:
  explicit Rng(std::uint64_t k) : state_(k) {}
  std::uint64_t next() { return mix64(state_ += 0x9e3779b97f4a7c15ULL); }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; } // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  bool chance(double p) { return uniform() < p; }
  void discard(std::uint64_t n) { state_ += n * 0x9e3779b97f4a7c15ULL; } // as n calls of next()
  // Uniform integer in [0, n): the high word of next() · n (Lemire), unbiased enough for n ≪ 2^64.
  std::uint64_t below(std::uint64_t n) {
    const std::uint64_t a = next(), aLo = a & 0xffffffffULL, aHi = a >> 32, nLo = n & 0xffffffffULL,
                        nHi = n >> 32;
    const std::uint64_t lo = aLo * nLo, mid1 = aHi * nLo, mid2 = aLo * nHi;
    const std::uint64_t carry = ((lo >> 32) + (mid1 & 0xffffffffULL) + (mid2 & 0xffffffffULL)) >> 32;
    return aHi * nHi + (mid1 >> 32) + (mid2 >> 32) + carry;
  }
  double normal() { // Box–Muller, one value a call
    const double u1 = 1.0 - uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }
  std::pair<double, double> normal2() { // Box–Muller, both values
    const double u1 = 1.0 - uniform(), u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1)), a = 2.0 * std::numbers::pi * u2;
    return {r * std::cos(a), r * std::sin(a)};
  }

private:
  std::uint64_t state_;
};

// Uniform in [-1, 1) from a key, for lattice noise.
inline double hashSigned(std::uint64_t k) { return static_cast<double>(mix64(k) >> 11) * 0x1.0p-52 - 1.0; }

inline double smoothstep(double t) {
  t = t < 0 ? 0 : (t > 1 ? 1 : t);
  return t * t * (3.0 - 2.0 * t);
}

// ---- rasters

// Node values v(i, j) at (x0 + i·cell, y0 + j·cell); bilinear between nodes, clamped outside.
struct Raster {
  double x0 = 0, y0 = 0, cell = 1, inv = 1; // inv = 1 / cell: a multiply in the inner loop, not a divide
  int nx = 0, ny = 0;
  std::vector<float> v;

  float at(int i, int j) const { return v[static_cast<std::size_t>(j) * nx + i]; }
  double bilinear(double x, double y) const {
    double fx = (x - x0) * inv, fy = (y - y0) * inv;
    fx = fx < 0 ? 0 : (fx > nx - 1 ? nx - 1 : fx);
    fy = fy < 0 ? 0 : (fy > ny - 1 ? ny - 1 : fy);
    int i = static_cast<int>(fx), j = static_cast<int>(fy);
    if (i > nx - 2) i = nx - 2;
    if (j > ny - 2) j = ny - 2;
    const double tx = fx - i, ty = fy - j;
    const float* p = &v[static_cast<std::size_t>(j) * nx + i];
    const double a = p[0] + tx * (p[1] - p[0]);
    const double b = p[nx] + tx * (p[nx + 1] - p[nx]);
    return a + ty * (b - a);
  }
};

// Texture heights around zero (m) over the surface's domain.
Raster renderTexture(const TextureParams& p, const Eigen::AlignedBox2d& domain, std::uint64_t seed);

// ---- shapes

// A rut's slowly varying properties sampled along y (the model is these tables, linearly interpolated).
struct RutTable {
  double y0 = 0, step = 0.002, invStep = 500;      // m, m, 1/m
  std::vector<double> centre, depth, width, heave; // m, per sample (depth and heave include the taper)
  double heaveWidth = 0;                           // m, 0 without heave
  double maxHalfWidth = 0;                         // m, largest width/2 + heave width
  double minCentre = 0, maxCentre = 0;
  double maxDepth = 0, maxHeave = 0;
};
RutTable makeRutTable(const Rut& rut, double y0, double y1);

struct CrackSegment {
  Eigen::Vector2d a, b;    // m
  double s0 = 0, len = 0;  // m, arc length at a along the branch, segment length
  double invLen2 = 0;      // 1/m², 1 / len² (0 for a degenerate segment)
  double branchLength = 0; // m
  bool startFree = true, endFree = true;
  double scale = 1; // branch width/depth scale
  int crack = 0;    // index into SurfaceParams::cracks
};

enum class Kind : std::uint8_t { Rut, Pothole, CrackSegment, Manhole, Marking };
struct Primitive {
  Kind kind;
  std::uint32_t index;     // into ruts, potholes, segments, manholes, markings
  Eigen::AlignedBox2d box; // m, where it can change the surface
  double lo = 0, hi = 0;   // m, how far it can lower / raise the surface
};

struct SurfaceData {
  SurfaceParams params;
  Raster texture;
  double textureLo = 0, textureHi = 0; // m
  double textureRms = 0;               // m
  std::vector<RutTable> rutTables;
  std::vector<CrackSegment> segments;
  std::vector<Primitive> primitives;
  std::vector<Eigen::Vector2d> markingSinCos, manholeSinCos; // sin, cos of each one's angle
  // Index: bins of binSize over the domain, each listing the primitives that touch it (CSR).
  double bx0 = 0, by0 = 0, bin = 0.032, invBin = 1 / 0.032; // m, m, m, 1/m
  int nbx = 0, nby = 0;
  std::vector<std::uint32_t> binStart, binItems;
  std::vector<float> binLo, binHi; // m, absolute height bounds per bin
  double zLo = 0, zHi = 0;         // m, over the domain
  Eigen::AlignedBox2d domain;

  int binOf(double x, double y) const {
    const double fx = (x - bx0) * invBin, fy = (y - by0) * invBin;
    if (!(fx >= 0 && fy >= 0 && fx < nbx && fy < nby)) return -1; // also rejects NaN
    return static_cast<int>(fy) * nbx + static_cast<int>(fx);
  }
};

double baseHeight(const SurfaceParams& p, double x, double y);
double manholeReach(const Manhole& m); // m, from the centre to the farthest point of the frame
double swellHeight(const Swell& s, double x, double y); // m
double swellCurvature(const Swell& s); // 1/m, bound on the swell's second derivative along any direction
// Own depth (≥ 0) of a pothole / crack segment / rut, and a rut's signed change (heave > 0).
double potholeDepth(const Pothole& h, double x, double y);
double segmentDepth(const SurfaceParams& p, const CrackSegment& s, double x, double y);
double rutDelta(const RutTable& t, double x, double y, double* ownDepth); // heave included

// The full evaluation at one location; distressDepth/distressId receive each distress's own depth.
struct Evaluation {
  double z = 0;         // m
  double intact = 0;    // m, z without distresses
  double bestDepth = 0; // m, deepest own depth among the distresses here
  int bestDistress = 0; // id
  PointClass bestClass = PointClass::Intact;
  Feature feature = Feature::Asphalt;
  double reflectance = 0;
};
Evaluation evaluate(const SurfaceData& d, double x, double y);
// evaluate(d, x, y).z, and nothing else: the ray march's inner loop.
double heightAt(const SurfaceData& d, double x, double y);

// Which distress (rut, pothole or crack index) carries an id: kind and index, or kind = nullopt.
struct DistressRef {
  PointClass cls = PointClass::Intact;
  int index = -1;
};
DistressRef findDistress(const SurfaceParams& p, int id);

// ---- drawing distresses from a seed (distress.cpp)

// A rut on `wheelPath` from y = start to end, its size drawn from the ranges.
Rut drawRut(Rng& rng, const DistressRanges& r, int id, double wheelPath, double start, double end);
// A manhole cover's size, gap, frame, offsets and pattern angle (round, ribbed, default pattern sizes).
struct CoverRanges {
  double diameterMin = 0.55, diameterMax = 0.65;        // m
  double coverOffsetMin = -0.008, coverOffsetMax = 0.0; // m
  double frameOffsetMin = -0.003, frameOffsetMax = 0.0; // m
  double frameWidthMin = 0.04, frameWidthMax = 0.07;    // m
};
Manhole drawManhole(Rng& rng, const CoverRanges& r);
// A cover from the wide ranges of LaneParams::variety: round or square, any pattern, gap 3–20 mm wide.
Manhole drawVarietyCover(Rng& rng);
// A square gully grating of 0.3–0.6 m: bars 8–15 mm wide every 30–50 mm over slots 50–100 mm deep.
Manhole drawGrating(Rng& rng);
// A cover with its centre in `centres` (its frame may reach beyond), clear of `taken` by 20 mm, else at
// `fallback`; it joins `taken` and p.manholes.
void placeCover(Rng& rng, Manhole m, const Eigen::AlignedBox2d& centres, const Eigen::Vector2d& fallback,
                std::vector<Eigen::AlignedBox2d>& taken, SurfaceParams& p);
// A pothole centred at the origin.
Pothole drawPothole(Rng& rng, const DistressRanges& r, int id);
// A crack whose main branch starts at the origin, straight or meandering, branching with the chance.
Crack drawCrack(Rng& rng, const DistressRanges& r, int id);
// A crack in 2–5 pieces along one line from the origin, with gaps of 10–60 mm between them.
Crack drawPiecedCrack(Rng& rng, const DistressRanges& r, int id);
// Bounding box of what a shape can touch (m).
Eigen::AlignedBox2d reach(const Pothole& h);
Eigen::AlignedBox2d reach(const Crack& c);
Eigen::AlignedBox2d reach(const Rut& r, double y0, double y1);
void shift(Pothole& h, const Eigen::Vector2d& by);
void shift(Crack& c, const Eigen::Vector2d& by);
// A shift that puts `box` inside `region` clear of every box in `taken` (each grown by `gap`);
// nullopt after `tries` random attempts.
std::optional<Eigen::Vector2d> findPlace(Rng& rng, const Eigen::AlignedBox2d& box,
                                         const Eigen::AlignedBox2d& region,
                                         const std::vector<Eigen::AlignedBox2d>& taken, double gap,
                                         int tries = 200);

// Draws a shape with `draw` and places it with `place` (the shift of its reach, or nullopt where there
// is no room), up to `attempts` draws; the placed shape's reach joins `taken`. nullopt when none fits.
template <class Draw, class Place>
auto placeShape(Draw&& draw, Place&& place, std::vector<Eigen::AlignedBox2d>& taken, int attempts)
    -> std::optional<decltype(draw())> {
  for (int a = 0; a < attempts; ++a) {
    auto shape = draw();
    if (const auto at = place(reach(shape))) {
      shift(shape, *at);
      taken.push_back(reach(shape));
      return shape;
    }
  }
  return std::nullopt;
}

// placeShape, and the placed shape into `into` under the next id (which `draw` gives it).
template <class Shape, class Draw, class Place>
void placeInto(std::vector<Shape>& into, int& id, Draw&& draw, Place&& place,
               std::vector<Eigen::AlignedBox2d>& taken, int attempts) {
  if (auto shape = placeShape(draw, place, taken, attempts)) {
    into.push_back(std::move(*shape));
    ++id;
  }
}

// The nodes (i, j) of an nx × ny grid, each with its own Rng from (seed, j, i): `keep(i, j, rng, at)`
// says whether the node gives a point (and where, m); keptPerRow counts them per row (in parallel) as
// offsets, the last one the total; writeKept calls `write(k, at, rng)` for each kept node, k its offset
// (the rng continuing where keep left it). Points in row-major order, on any thread count.
template <class Keep>
std::vector<std::size_t> keptPerRow(long nx, long ny, std::uint64_t seed, const Keep& keep) {
  std::vector<std::size_t> rowStart(static_cast<std::size_t>(ny) + 1, 0);
  tbb::parallel_for(0L, ny, [&](long j) {
    std::size_t n = 0;
    Eigen::Vector2d at;
    for (long i = 0; i < nx; ++i) {
      Rng r(key(seed, static_cast<std::uint64_t>(j), static_cast<std::uint64_t>(i)));
      n += keep(i, j, r, at) ? 1 : 0;
    }
    rowStart[static_cast<std::size_t>(j) + 1] = n;
  });
  for (std::size_t j = 0; j < static_cast<std::size_t>(ny); ++j) rowStart[j + 1] += rowStart[j];
  return rowStart;
}
template <class Keep, class Write>
void writeKept(long nx, long ny, std::uint64_t seed, const std::vector<std::size_t>& rowStart,
               const Keep& keep, const Write& write) {
  tbb::parallel_for(0L, ny, [&](long j) {
    std::size_t k = rowStart[static_cast<std::size_t>(j)];
    Eigen::Vector2d at;
    for (long i = 0; i < nx; ++i) {
      Rng r(key(seed, static_cast<std::uint64_t>(j), static_cast<std::uint64_t>(i)));
      if (keep(i, j, r, at)) write(k++, at, r);
    }
  });
}

// `potholes` potholes (one draw each, 200 places tried) then `cracks` cracks (up to 5 draws, 100
// places each) inside `region`, clear of `taken` by `gap`; ids from `id` on (advanced), into `p`.
void placePotholesAndCracks(Rng& rng, const DistressRanges& r, int potholes, int cracks,
                            const Eigen::AlignedBox2d& region, double gap,
                            std::vector<Eigen::AlignedBox2d>& taken, int& id, SurfaceParams& p);

} // namespace pave::synth::detail
