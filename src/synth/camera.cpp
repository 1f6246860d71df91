// Sensor (a): an area-array structured-light camera (the first paper's SICK Visionary-S class), a
// hand-held sweep across the lane, and perspective sampling by casting each pixel's ray.
#include "detail.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

namespace pave::synth {

using namespace detail;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Illinois (modified regula falsi) on g between ta (g > 0, above the surface) and tb (g ≤ 0).
// Returns the crossing; sets *discontinuous when the bracket closed on a jump of g (a vertical face).
template <class G>
double refine(const G& g, double ta, double ga, double tb, double gb, double tol, bool* discontinuous) {
  const double gaTrue0 = ga, gbTrue0 = gb;
  double gaTrue = ga, gbTrue = gb;
  int side = 0;
  for (int it = 0; it < 60; ++it) {
    if (tb - ta < tol) break;
    double tc = (ta * gb - tb * ga) / (gb - ga);
    if (!(tc > ta && tc < tb)) tc = 0.5 * (ta + tb);
    const double gc = g(tc);
    if (std::abs(gc) < 1e-7) {
      *discontinuous = false;
      return tc;
    }
    if (gc > 0) {
      ta = tc;
      ga = gaTrue = gc;
      if (side == 1) gb *= 0.5;
      side = 1;
    } else {
      tb = tc;
      gb = gbTrue = gc;
      if (side == -1) ga *= 0.5;
      side = -1;
    }
  }
  // A closed bracket whose ends still differ by more than 0.1 mm in height spans a jump.
  *discontinuous = gaTrue - gbTrue > 1e-4 && gaTrue0 - gbTrue0 > 1e-4;
  return 0.5 * (ta + tb);
}

// The stretch [t0, t1] of a ray (unit direction, pointing down) between the surface's height bounds
// and over its indexed domain (slabs in x and y); nullopt where there is none.
std::optional<std::pair<double, double>> clipRay(const SurfaceData& d, const Eigen::Vector3d& origin,
                                                 const Eigen::Vector3d& dir) {
  const double down = -dir.z();
  double t = std::max(0.0, (origin.z() - d.zHi) / down), tEnd = (origin.z() - d.zLo) / down;
  const double lo[2] = {d.bx0, d.by0}, hi[2] = {d.bx0 + d.nbx * d.bin, d.by0 + d.nby * d.bin};
  for (int k = 0; k < 2; ++k) {
    if (std::abs(dir[k]) < 1e-15) {
      if (origin[k] < lo[k] || origin[k] >= hi[k]) return std::nullopt;
      continue;
    }
    double t0 = (lo[k] - origin[k]) / dir[k], t1 = (hi[k] - origin[k]) / dir[k];
    if (t0 > t1) std::swap(t0, t1);
    t = std::max(t, t0);
    tEnd = std::min(tEnd, t1);
  }
  if (!(t < tEnd)) return std::nullopt;
  return std::pair{t, tEnd};
}

// The bins a ray crosses, in order (a 2D DDA, Amanatides & Woo), from the bin of its point at t.
struct BinTraversal {
  int bx, by, sx, sy;
  double dtx, dty, tMaxX, tMaxY; // m along the ray: per bin, and to the next bin edge in x and y

  BinTraversal(const SurfaceData& d, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double t) {
    const double px = origin.x() + t * dir.x(), py = origin.y() + t * dir.y();
    bx = std::clamp(static_cast<int>(std::floor((px - d.bx0) / d.bin)), 0, d.nbx - 1);
    by = std::clamp(static_cast<int>(std::floor((py - d.by0) / d.bin)), 0, d.nby - 1);
    sx = dir.x() > 0 ? 1 : -1;
    sy = dir.y() > 0 ? 1 : -1;
    dtx = std::abs(dir.x()) > 1e-15 ? d.bin / std::abs(dir.x()) : kInf;
    dty = std::abs(dir.y()) > 1e-15 ? d.bin / std::abs(dir.y()) : kInf;
    tMaxX = dtx < kInf ? (d.bx0 + (bx + (sx > 0)) * d.bin - origin.x()) / dir.x() : kInf;
    tMaxY = dty < kInf ? (d.by0 + (by + (sy > 0)) * d.bin - origin.y()) / dir.y() : kInf;
  }
  // Into the next bin, t where the ray enters it; false when that is outside the index.
  bool next(const SurfaceData& d, double& t) {
    if (tMaxX < tMaxY) {
      bx += sx;
      t = tMaxX;
      tMaxX += dtx;
    } else {
      by += sy;
      t = tMaxY;
      tMaxY += dty;
    }
    return bx >= 0 && by >= 0 && bx < d.nbx && by < d.nby;
  }
};

// Near-vertical faces at a hit: a jump of the height, or (where a pothole or crack is) a slope of the
// distress alone (surface − intact surface) steeper than 75° (|∇z| > 3.7). Texture alone is left alone:
// its stones are millimetres high.
bool isWall(const SurfaceData& d, const Eigen::Vector3d& hit, bool jump) {
  if (jump) return true;
  const int hb = d.binOf(hit.x(), hit.y());
  bool steep = false;
  for (std::uint32_t k = hb < 0 ? 0 : d.binStart[static_cast<std::size_t>(hb)];
       hb >= 0 && k < d.binStart[static_cast<std::size_t>(hb) + 1]; ++k)
    steep = steep || d.primitives[d.binItems[k]].kind == Kind::Pothole ||
            d.primitives[d.binItems[k]].kind == Kind::CrackSegment;
  if (!steep) return false;
  constexpr double h = 0.00025;
  auto shape = [&](double x, double y) {
    const Evaluation e = evaluate(d, x, y);
    return e.z - e.intact;
  };
  const double z0 = shape(hit.x(), hit.y());
  return std::hypot(shape(hit.x() + h, hit.y()) - z0, shape(hit.x(), hit.y() + h) - z0) > 3.7 * h;
}

// The march along one ray: g(t) = the ray's height − the surface's, sampled `step` apart horizontally
// where the ray is within a bin's height bounds; the last sample above the surface (ta, ga) and the
// first below it bracket the crossing, which refine closes.
struct RayMarch {
  const SurfaceData& d;
  const Eigen::Vector3d &origin, &dir;
  double step;
  bool* wall;
  double hspeed = std::hypot(dir.x(), dir.y());
  double ta = -1, ga = 0;
  static constexpr double kTol = 1e-6; // m along the ray: far below the range noise

  double g(double t) const {
    return origin.z() + t * dir.z() - heightAt(d, origin.x() + t * dir.x(), origin.y() + t * dir.y());
  }
  // The hit within [tIn, tOut] of one bin, or nullopt (ta, ga then at tOut).
  std::optional<Eigen::Vector3d> inBin(double tIn, double tOut) {
    auto gOf = [this](double t) { return g(t); };
    if (ta != tIn) {
      const double gIn = g(tIn);
      if (gIn <= 0) { // only where a bound was not conservative, or the ray starts inside the surface
        if (ta < 0) return origin + tIn * dir;
        bool jump = false;
        const double th = refine(gOf, ta, ga, tIn, gIn, kTol, &jump);
        if (wall) *wall = jump;
        return origin + th * dir;
      }
      ta = tIn;
      ga = gIn;
    }
    const int n = std::clamp(static_cast<int>(std::ceil((tOut - tIn) * hspeed / step)), 1, 4096);
    for (int k = 1; k <= n; ++k) {
      const double tk = k == n ? tOut : tIn + (tOut - tIn) * k / n;
      const double gk = g(tk);
      if (gk <= 0) {
        bool jump = false;
        const double th = refine(gOf, ta, ga, tk, gk, kTol, &jump);
        const Eigen::Vector3d hit = origin + th * dir;
        if (wall) *wall = isWall(d, hit, jump);
        return hit;
      }
      ta = tk;
      ga = gk;
    }
    return std::nullopt;
  }
};

} // namespace

std::optional<Eigen::Vector3d> castRay(const Surface& surface, const Eigen::Vector3d& origin,
                                       const Eigen::Vector3d& direction, double step, bool* wall) {
  const SurfaceData& d = surface.data();
  if (wall) *wall = false;
  const double norm = direction.norm();
  if (!(norm > 0) || !(step > 0)) return std::nullopt;
  const Eigen::Vector3d dir = direction / norm;
  if (!(dir.z() < -1e-9)) return std::nullopt; // rays must point down at the road
  const auto span = clipRay(d, origin, dir);
  if (!span) return std::nullopt;
  auto [t, tEnd] = *span;
  // Inside a bin only the part of the ray within its height bounds is marched.
  const double down = -dir.z();
  BinTraversal bins(d, origin, dir, t);
  RayMarch march{d, origin, dir, step, wall};
  while (t < tEnd) {
    const double tNext = std::min({bins.tMaxX, bins.tMaxY, tEnd});
    const std::size_t b = static_cast<std::size_t>(bins.by) * d.nbx + bins.bx;
    const double tIn = std::max(t, (origin.z() - d.binHi[b]) / down);
    const double tOut = std::min(tNext, (origin.z() - d.binLo[b]) / down);
    if (tIn < tOut)
      if (auto hit = march.inBin(tIn, tOut)) return hit;
    if (tNext >= tEnd || !bins.next(d, t)) break;
  }
  return std::nullopt;
}

namespace {

// A frame's width across the lane at the working distance (m), and the step between frames.
struct SweepStep {
  double footprint, step;
};
SweepStep sweepStep(const CameraParams& camera, const SweepParams& sweep) {
  const double footprint = 2 * camera.workingDistance * std::tan(camera.fovX / 2);
  return {footprint, footprint * (1 - sweep.overlap)};
}

} // namespace

std::vector<RigidTransform> sweepPoses(const Surface& surface, const CameraParams& camera,
                                       const SweepParams& sweep, std::uint64_t seed) {
  if (sweep.frames < 1) throw Error("synth", {}, {}, "a sweep needs at least one frame");
  if (!(sweep.overlap >= 0 && sweep.overlap < 1))
    throw Error("synth", {}, {}, "frame overlap must be in [0, 1)");
  if (!(camera.workingDistance > 0 && camera.fovX > 0 && camera.fovX < 3 && camera.fovY > 0 &&
        camera.fovY < 3))
    throw Error("synth", {}, {}, "camera working distance and field of view must be positive (fov < π)");
  const SurfaceParams& p = surface.params();
  const double step = sweepStep(camera, sweep).step;
  // Looking straight down: camera x along the lane's x, camera y against the lane's y, camera z down.
  Eigen::Matrix3d down;
  down << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  std::vector<RigidTransform> poses;
  for (int i = 0; i < sweep.frames; ++i) {
    Rng rng(key(seed, 0x905e, static_cast<std::uint64_t>(i)));
    const double x =
        p.width / 2 + (i - (sweep.frames - 1) / 2.0) * step + sweep.positionJitter * rng.normal();
    const double y = p.length / 2 + sweep.positionJitter * rng.normal();
    const double z = surface.baseHeight(x, y) + camera.workingDistance + sweep.heightJitter * rng.normal();
    const double roll = sweep.roll + sweep.tiltJitter * rng.normal();
    const double pitch = sweep.pitch + sweep.tiltJitter * rng.normal();
    const double yaw = sweep.yawJitter * rng.normal();
    RigidTransform T = RigidTransform::Identity();
    T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitY()))
                     .toRotationMatrix() *
                 down;
    T.translation() = Eigen::Vector3d(x, y, z);
    poses.push_back(T);
  }
  return poses;
}

namespace {

void checkCamera(const CameraParams& c) {
  if (c.columns < 1 || c.rows < 1 || c.columns > 16384 || c.rows > 16384)
    throw Error("synth", {}, {}, "camera size must be 1–16384 pixels each way");
  if (!(c.fovX > 0 && c.fovX < 3 && c.fovY > 0 && c.fovY < 3))
    throw Error("synth", {}, {}, "camera field of view must be in (0, 3) rad");
  if (!(c.rangeNoise >= 0 && c.outlierMin >= 0 && c.outlierMax >= c.outlierMin && c.marchStep > 0))
    throw Error("synth", {}, {},
                "camera noise and outlier sizes must be non-negative, the march step positive");
}

struct Pixel {
  float x, y, z, intensity;
  std::int32_t distress;
  PointClass cls;
  Feature feature;
  std::uint8_t outlier, valid;
};

// The pinhole camera of one frame over the surface.
struct FrameCamera {
  const Surface& surface;
  const CameraParams& c;
  Eigen::Matrix3d R; // camera → lane
  Eigen::Vector3d o; // m, the camera's centre in the lane frame
  double fx, fy;     // px, focal lengths
  std::uint64_t seed;

  // What the sensor records at one pixel: dropped, or the ray's hit with range noise, a spike, and the
  // surface's labels. Every pixel draws the same numbers in the same order from its own key.
  Pixel pixel(int col, int r) const {
    const int W = c.columns, H = c.rows;
    Pixel px{};
    Rng rng(key(seed, static_cast<std::size_t>(r) * W + col));
    const double uDrop = rng.uniform(), uOut = rng.uniform(), uEdge = rng.uniform(), uMag = rng.uniform();
    const double uSign = rng.uniform();
    const auto [nRange, nIntensity] = rng.normal2();
    if (uDrop < c.dropout) return px;
    const Eigen::Vector3d ray((col + 0.5 - W / 2.0) / fx, (r + 0.5 - H / 2.0) / fy, 1.0);
    bool wall = false;
    const auto hit = castRay(surface, o, R * ray, c.marchStep, &wall);
    if (!hit) return px;
    if (wall && uEdge < c.edgeDropout) return px;
    const Eigen::Vector3d pc = R.transpose() * (*hit - o);
    if (!(pc.z() > 0)) return px;
    double range = pc.z() + c.rangeNoise * nRange;
    const bool spike = uOut < c.outliers;
    if (spike) range += (uSign < 0.5 ? -1 : 1) * (c.outlierMin + uMag * (c.outlierMax - c.outlierMin));
    const Eigen::Vector3d p = pc * (range / pc.z()); // along the pixel's ray
    const SurfacePoint s = surface.sample(hit->x(), hit->y());
    px.x = static_cast<float>(p.x());
    px.y = static_cast<float>(p.y());
    px.z = static_cast<float>(p.z());
    px.intensity = static_cast<float>(std::clamp(s.reflectance + c.intensityNoise * nIntensity, 0.0, 1.0));
    px.cls = s.cls;
    px.distress = s.distress;
    px.feature = s.feature;
    px.outlier = spike ? 1 : 0;
    px.valid = 1;
    return px;
  }
};

// The valid pixels in the sensor's point order, which is disordered (§2.1): a seeded Fisher–Yates shuffle.
std::vector<std::uint32_t> pointOrder(const std::vector<Pixel>& pix, std::uint64_t seed) {
  std::vector<std::uint32_t> order;
  order.reserve(pix.size());
  for (std::uint32_t k = 0; k < pix.size(); ++k)
    if (pix[k].valid) order.push_back(k);
  Rng shuffle(key(seed, 0x5aff1e));
  for (std::size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[shuffle.below(i)]);
  return order;
}

} // namespace

Frame renderFrame(const Surface& surface, const RigidTransform& cameraToLane, const CameraParams& c,
                  std::uint64_t seed) {
  checkCamera(c);
  const int W = c.columns, H = c.rows;
  const FrameCamera camera{surface,
                           c,
                           cameraToLane.linear(),
                           cameraToLane.translation(),
                           (W / 2.0) / std::tan(c.fovX / 2),
                           (H / 2.0) / std::tan(c.fovY / 2),
                           seed};
  std::vector<Pixel> pix(static_cast<std::size_t>(W) * static_cast<std::size_t>(H));
  tbb::parallel_for(0, H, [&](int r) {
    for (int col = 0; col < W; ++col) pix[static_cast<std::size_t>(r) * W + col] = camera.pixel(col, r);
  });
  const std::vector<std::uint32_t> order = pointOrder(pix, seed);

  Frame f;
  f.cameraToLane = cameraToLane;
  const std::size_t n = order.size();
  f.cloud.coordinateType = ScalarType::Float32;
  f.cloud.resize(n);
  Attribute& intensity = f.cloud.addAttribute("intensity", ScalarType::Float32);
  f.cls.resize(n);
  f.distress.resize(n);
  f.feature.resize(n);
  f.outlier.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Pixel& px = pix[order[i]];
    f.cloud.x[i] = px.x;
    f.cloud.y[i] = px.y;
    f.cloud.z[i] = px.z;
    intensity.values[i] = px.intensity;
    f.cls[i] = px.cls;
    f.distress[i] = px.distress;
    f.feature[i] = px.feature;
    f.outlier[i] = px.outlier;
  }
  return f;
}

PointCloud frameLabels(const Frame& frame) {
  PointCloud labels;
  labels.coordinateType = ScalarType::Float32;
  labels.origin = frame.cloud.origin;
  labels.x = frame.cloud.x;
  labels.y = frame.cloud.y;
  labels.z = frame.cloud.z;
  const std::size_t n = labels.size();
  for (const char* name : {"class", "distress"}) labels.addAttribute(name, ScalarType::Int32);
  for (const char* name : {"feature", "outlier"}) labels.addAttribute(name, ScalarType::UInt8);
  auto& cls = labels.attributes[0].values;
  auto& distress = labels.attributes[1].values;
  auto& feature = labels.attributes[2].values;
  auto& outlier = labels.attributes[3].values;
  for (std::size_t i = 0; i < n; ++i) {
    cls[i] = static_cast<double>(frame.cls[i]);
    distress[i] = frame.distress[i];
    feature[i] = static_cast<double>(frame.feature[i]);
    outlier[i] = frame.outlier[i];
  }
  return labels;
}

FrameSweep makeFrameSweep(const FrameSweepParams& params) {
  FrameSweep s;
  s.params = params;
  s.surface = makeSurface(laneSurface(params.lane, params.seed));
  const auto poses = sweepPoses(s.surface, params.camera, params.sweep, key(params.seed, 2));
  for (std::size_t i = 0; i < poses.size(); ++i)
    s.frames.push_back(renderFrame(s.surface, poses[i], params.camera, key(params.seed, 100 + i)));
  s.distresses = measureDistresses(s.surface, params.truth);
  return s;
}

FrameSweepParams drawFrameSweep(const FrameSweepParams& params) {
  FrameSweepParams p = params;
  Rng rng(key(params.seed, 0x7a51e7));
  LaneParams& lane = p.lane;
  lane.variety = true;
  constexpr std::array scenarios{Scenario::Smooth, Scenario::Manhole, Scenario::Marking, Scenario::Grating};
  lane.scenario = scenarios[rng.below(scenarios.size())];
  lane.texture = kTexturePresets[rng.below(kTexturePresets.size())];
  lane.crossSlope = rng.uniform(0, 0.04) * (rng.chance(0.5) ? 1 : -1);
  lane.grade = rng.uniform(-0.06, 0.06);
  p.camera.workingDistance += rng.uniform(-0.05, 0.05);
  const double tilt = rng.uniform(0, 6 * std::numbers::pi / 180),
               toward = rng.uniform(0, 2 * std::numbers::pi);
  p.sweep.roll = tilt * std::cos(toward);
  p.sweep.pitch = tilt * std::sin(toward);
  p.sweep.overlap = rng.uniform(0.25, 0.60);
  const auto [footprint, step] = sweepStep(p.camera, p.sweep);
  p.sweep.frames = std::max(2, static_cast<int>(std::ceil((lane.width - footprint) / step)) + 1);
  return p;
}

} // namespace pave::synth
