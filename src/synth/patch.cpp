// Sensor (c): one small scan of a patch of road as four real sensors write it (docs/synth.md): a
// stereo height map, a hand-held depth camera, a phone's LiDAR, an organised camera cloud.
#include "detail.hpp"
#include "sampling.hpp"
#include "truth_json.hpp"

#include "pave/io.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace pave::synth {

using namespace detail;
using nlohmann::json;

std::string_view patchSensorName(PatchSensor s) {
  switch (s) {
  case PatchSensor::Stereo: return "stereo";
  case PatchSensor::DepthCamera: return "depth-camera";
  case PatchSensor::PhoneLidar: return "phone-lidar";
  case PatchSensor::Organised: return "organised";
  }
  return "unknown";
}

PatchSensor parsePatchSensor(std::string_view name) {
  for (auto s :
       {PatchSensor::Stereo, PatchSensor::DepthCamera, PatchSensor::PhoneLidar, PatchSensor::Organised})
    if (name == patchSensorName(s)) return s;
  throw Error("synth", {}, {},
              "unknown sensor '" + std::string(name) + "' (stereo, depth-camera, phone-lidar or organised)");
}

namespace {

constexpr double kDeg = std::numbers::pi / 180;
constexpr double kTwoPi = 2 * std::numbers::pi;
constexpr double kMaxSamples = 1.2e6; // a patch's grid; above it the spacing grows
constexpr double kLasScale = 1e-4;    // m, the phone scan's LAS lattice

bool isCamera(PatchSensor s) { return s == PatchSensor::DepthCamera || s == PatchSensor::Organised; }

struct Range {
  double lo, hi;
};
// What each sensor draws from (uniformly), in PatchSensor order.
struct SensorRanges {
  Range fieldX;      // m
  Range aspect;      // fieldY / fieldX
  Range spacing;     // m
  Range noise;       // m
  Range correlation; // samples
  Range smoothing;   // samples
  Range height;      // m, cameras
  Range tilt;        // rad
};
constexpr SensorRanges kRanges[] = {
    // stereo: the Fan et al. frames, 1.73 × 1.03 m at 2 mm, σ ≈ 1 mm correlated over a few pixels
    {{0.8, 2.0}, {0.5, 0.75}, {0.0015, 0.004}, {0.0005, 0.0015}, {3, 5}, {1, 2.5}, {0, 0}, {0, 0}},
    // depth-camera: hand-held, ~0.55 × 0.46 m at 1.9 mm, 0.3–0.8 m above the road, tilted up to 15°
    {{0.45, 0.9}, {0.7, 0.9}, {0.0015, 0.003}, {0.0005, 0.002}, {1, 3}, {0, 1.5}, {0.3, 0.8}, {0, 15 * kDeg}},
    // phone-lidar: 0.5–1.5 m fields, 4–10 mm, σ 2–3 mm, the scan tilted a few degrees
    {{0.5, 1.5}, {0.6, 1.0}, {0.004, 0.01}, {0.002, 0.003}, {1, 3}, {0.5, 1.5}, {0, 0}, {0, 4 * kDeg}},
    // organised: PCL / ZED / Kinect exports, 0.5–2 m fields
    {{0.5, 2.0}, {0.55, 0.8}, {0.0015, 0.006}, {0.0005, 0.003}, {1, 5}, {0, 2}, {0.5, 1.5}, {0, 20 * kDeg}}};

} // namespace

PatchDraw drawPatch(const PatchParams& P) {
  Rng rng(key(P.seed, 0x9a7c, static_cast<std::uint64_t>(P.sensor)));
  PatchDraw d;
  d.texture = kTexturePresets[rng.below(kTexturePresets.size())];
  const SensorRanges& r = kRanges[static_cast<std::size_t>(P.sensor)];
  auto draw = [&](const Range& range) { return rng.uniform(range.lo, range.hi); };
  d.fieldX = draw(r.fieldX);
  d.fieldY = d.fieldX * draw(r.aspect);
  d.spacing = draw(r.spacing);
  d.noise = draw(r.noise);
  d.noiseCorrelation = draw(r.correlation);
  d.smoothing = draw(r.smoothing);
  d.height = draw(r.height);
  d.tilt = draw(r.tilt);
  if (P.sensor == PatchSensor::PhoneLidar) {
    d.outline = rng.uniform(2, 8);
    d.offset = {rng.uniform(-0.5, 0.5), -rng.uniform(1.0, 1.5), rng.uniform(-0.5, 0.5)};
    d.lasPointFormat = rng.chance(0.5) ? 2 : 0;
  }
  d.tiltAzimuth = rng.uniform(0, kTwoPi);
  d.yaw = rng.uniform(0, kTwoPi);
  // Half the stereo frames are levelled, as the transformed disparity of Fan et al. flattens the road.
  const bool levelled = P.sensor == PatchSensor::Stereo && rng.chance(0.5);
  d.crossFall = rng.uniform(0, levelled ? 0.003 : 0.04);
  if (rng.chance(0.5)) d.crossFall = -d.crossFall;
  d.grade = rng.uniform(-0.02, 0.02);
  d.swell = rng.chance(0.7) ? rng.uniform(0, 0.01) : 0;
  d.sag = rng.chance(0.3) ? rng.uniform(0.0005, 0.004) : 0;
  d.bigPothole = rng.chance(P.sensor == PatchSensor::DepthCamera ? 0.75 : 0.15);
  d.potholes = static_cast<int>(rng.below(3));
  if (d.bigPothole) d.potholes = std::min(d.potholes, 1);
  d.crack = rng.chance(0.35);
  d.depression = rng.chance(0.25) && !d.bigPothole;
  if (!d.bigPothole && d.potholes == 0 && !d.crack && !d.depression) d.potholes = 1; // a patch with distress
  d.potholeHoles = rng.uniform(0.05, 0.5);
  d.edgeHoles = rng.uniform(0, 0.06);
  d.edgeBand = rng.uniform(3, 15);
  d.randomHoles = rng.uniform(0, 0.002);
  d.holeSize = rng.uniform(1, 3);
  if (P.sensor == PatchSensor::PhoneLidar) d.edgeHoles = 0; // a scan has no frame border

  if (P.texture) d.texture = *P.texture;
  if (P.spacing) d.spacing = *P.spacing;
  if (P.noise) d.noise = *P.noise;
  if (!(d.spacing >= 0.0005 && d.spacing <= 0.05))
    throw Error("synth", {}, {}, "patch spacing must be 0.5–50 mm");
  if (!(d.noise >= 0 && d.noise <= 0.05)) throw Error("synth", {}, {}, "patch noise must be 0–50 mm");
  // At most kMaxSamples samples, the field a whole number of them; a camera sees at most ±45° across.
  d.spacing = std::max(d.spacing, std::sqrt(d.fieldX * d.fieldY / kMaxSamples));
  d.fieldX = std::max(8.0, std::round(d.fieldX / d.spacing)) * d.spacing;
  d.fieldY = std::max(8.0, std::round(d.fieldY / d.spacing)) * d.spacing;
  if (isCamera(P.sensor)) d.height = std::max(d.height, d.fieldX / 2);
  return d;
}

namespace {

using Box = Eigen::AlignedBox2d;

// One sample of a sensor's grid before noise and holes.
struct Sample {
  Eigen::Vector3d scene = Eigen::Vector3d::Zero();  // m, the surface point sampled
  Eigen::Vector3d camera = Eigen::Vector3d::Zero(); // m, cameras: that point in the camera frame
  PointClass cls = PointClass::NotRoad;
  std::int32_t distress = 0;
  float rate = 0;  // probability of a hole here
  bool ok = false; // a ray hit, or inside the scan's outline
};

// Where a patch's shapes go, clear of those before them by 2 cm: inside the field of view, or across
// one of its edges.
struct FieldPlaces {
  const Box& field;
  Rng& rng;
  const std::vector<Box>& taken;

  std::optional<Eigen::Vector2d> inside(const Box& b) const { return findPlace(rng, b, field, taken, 0.02); }
  // Across a random edge of the field: the centre `inset` (a fraction of the shape's half size,
  // negative outside) within that edge, anywhere along it.
  std::optional<Eigen::Vector2d> across(const Box& b, double insetMin, double insetMax) const {
    const int edge = static_cast<int>(rng.below(4));
    const int axis = edge / 2;
    const Eigen::Vector2d half = b.sizes() / 2;
    Box centres = field;
    const double lo = insetMin * half[axis], hi = insetMax * half[axis];
    if (edge % 2 == 0) {
      centres.min()[axis] = field.min()[axis] + lo;
      centres.max()[axis] = field.min()[axis] + hi;
    } else {
      centres.min()[axis] = field.max()[axis] - hi;
      centres.max()[axis] = field.max()[axis] - lo;
    }
    return findPlace(rng, b, Box(centres.min() - half, centres.max() + half), taken, 0.02);
  }
};

// The distresses of a patch, placed relative to the field of view `field` (m): some inside, some cut by
// its border, one big pothole of about half the frame where drawn; ids from 1.
void placeDistresses(const PatchDraw& d, const Box& field, Rng& rng, SurfaceParams& sp) {
  DistressRanges ranges{.rutDepthMin = 0.003,
                        .rutDepthMax = 0.015,
                        .rutWidthMin = 0.3,
                        .rutWidthMax = 0.8,
                        .heaveChance = 0.2,
                        .potholeDiameterMin = 0.1,
                        .potholeDiameterMax = 0.6,
                        .potholeDepthMin = 0.02,
                        .potholeDepthMax = 0.1};
  const Eigen::Vector2d size = field.sizes();
  ranges.crackLengthMin = 0.5 * size.maxCoeff();
  ranges.crackLengthMax = 1.3 * size.maxCoeff();
  std::vector<Box> taken;
  int id = 1;
  if (d.depression) {
    Rut r = drawRut(rng, ranges, id++, field.min().x() + rng.uniform(0.25, 0.75) * size.x(), -1e9, 1e9);
    taken.push_back(reach(r, field.min().y() - 1, field.max().y() + 1));
    sp.ruts.push_back(r);
  }
  const FieldPlaces places{field, rng, taken};
  if (d.bigPothole) {
    auto big = [&] {
      Pothole h = drawPothole(rng, ranges, id);
      h.diameter = std::sqrt(size.x() * size.y()) * rng.uniform(0.7, 1.0);
      h.wallWidth = std::min(h.wallWidth, h.diameter / 6);
      return h;
    };
    auto acrossEdge = [&](const Box& b) { return places.across(b, -0.1, 0.4); };
    placeInto(sp.potholes, id, big, acrossEdge, taken, 3);
  }
  for (int k = 0; k < d.potholes; ++k) {
    const bool cut = rng.chance(0.35);
    auto place = [&](const Box& b) {
      auto s = cut ? std::nullopt : places.inside(b);
      return s ? s : places.across(b, -0.3, 0.5);
    };
    auto pothole = [&] { return drawPothole(rng, ranges, id); };
    placeInto(sp.potholes, id, pothole, place, taken, 3);
  }
  if (d.crack) {
    const Box around(field.min() - Eigen::Vector2d::Constant(0.1),
                     field.max() + Eigen::Vector2d::Constant(0.1));
    auto place = [&](const Box& b) { return findPlace(rng, b, around, taken, 0.02, 100); };
    auto crack = [&] { return drawCrack(rng, ranges, id); };
    placeInto(sp.cracks, id, crack, place, taken, 5);
  }
}

// A camera looking at `look` (scene, m) from `height` above it, tilted and turned as drawn.
PatchCamera makeCamera(const PatchDraw& d, const Eigen::Vector3d& look) {
  PatchCamera c;
  c.columns = static_cast<int>(std::lround(d.fieldX / d.spacing));
  c.rows = static_cast<int>(std::lround(d.fieldY / d.spacing));
  c.f = c.columns * d.height / d.fieldX;
  c.cx = c.columns / 2.0;
  c.cy = c.rows / 2.0;
  // Looking straight down: camera x along the scene's x, camera y against y, camera z down.
  Eigen::Matrix3d down;
  down << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  const Eigen::Vector3d axis(std::cos(d.tiltAzimuth), std::sin(d.tiltAzimuth), 0);
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(d.tilt, axis) * Eigen::AngleAxisd(d.yaw, Eigen::Vector3d::UnitZ()))
          .toRotationMatrix() *
      down;
  const Eigen::Vector3d optical = R.col(2);
  c.cameraToScene.linear() = R;
  c.cameraToScene.translation() = look - optical * (d.height / -optical.z());
  return c;
}

Eigen::Vector3d pixelRay(const PatchCamera& c, double u, double v) {
  return c.cameraToScene.linear() * Eigen::Vector3d((u - c.cx) / c.f, (v - c.cy) / c.f, 1.0);
}

// The camera's footprint on the plane z = gx·x + gy·y + z0 (its four image corners), bounding box.
Box footprint(const PatchCamera& c, double gx, double gy, double z0) {
  Box box;
  const Eigen::Vector3d o = c.cameraToScene.translation();
  for (auto [u, v] :
       {std::pair{0.0, 0.0}, {c.columns * 1.0, 0.0}, {c.columns * 1.0, c.rows * 1.0}, {0.0, c.rows * 1.0}}) {
    const Eigen::Vector3d r = pixelRay(c, u, v);
    const double t = (gx * o.x() + gy * o.y() + z0 - o.z()) / (r.z() - gx * r.x() - gy * r.y());
    box.extend(Eigen::Vector2d((o + t * r).head<2>()));
  }
  return box;
}

// Whether the scene point p projects into the image.
bool inImage(const PatchCamera& c, const RigidTransform& sceneToCamera, const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = sceneToCamera * p;
  if (!(q.z() > 0)) return false;
  const double u = c.f * q.x() / q.z() + c.cx, v = c.f * q.y() / q.z() + c.cy;
  return u >= 0 && u < c.columns && v >= 0 && v < c.rows;
}

// The hole rate of a sample: random, along the frame's border, more in potholes (deeper: darker
// floors), on near-vertical walls (occluded).
float holeRate(const PatchDraw& d, const Surface& s, const Sample& q, int i, int j, int nx, int ny,
               const std::vector<double>& deepestById, bool wall) {
  double r = d.randomHoles;
  if (std::min({i, j, nx - 1 - i, ny - 1 - j}) < d.edgeBand) r += d.edgeHoles;
  if (q.cls == PointClass::Pothole) {
    const double deepest = deepestById[static_cast<std::size_t>(q.distress)];
    const double rel = deepest > 0 ? s.distressDepth(q.distress, q.scene.x(), q.scene.y()) / deepest : 0;
    r += d.potholeHoles * (0.5 + std::min(rel, 1.0));
  }
  if (wall) r += 0.5;
  return static_cast<float>(std::min(r, 0.95));
}

void setLabel(Sample& q, const SurfacePoint& p) {
  q.cls = p.cls;
  q.distress = p.distress;
}

// A PLY of float x y z, NaN included (pave::writePly refuses non-finite coordinates), and the cloud's
// attributes as their types (Int32, UInt8), with PCL's obj_info lines for an organised grid.
void writeOrganisedPly(const PointCloud& cloud, int columns, int rows, const std::filesystem::path& file) {
  std::string header = "ply\nformat binary_little_endian 1.0\ncomment pavecloud synth patch (organised)\n"
                       "obj_info num_cols " +
                       std::to_string(columns) + "\nobj_info num_rows " + std::to_string(rows) +
                       "\nelement vertex " + std::to_string(cloud.size()) +
                       "\nproperty float x\nproperty float y\nproperty float z\n";
  for (const Attribute& a : cloud.attributes) {
    if (a.type != ScalarType::Int32 && a.type != ScalarType::UInt8)
      throw Error("synth", file.string(), {}, "organised PLY: attribute " + a.name + " is not int or uchar");
    header += std::string("property ") + (a.type == ScalarType::Int32 ? "int " : "uchar ") + a.name + "\n";
  }
  header += "end_header\n";
  writeAtomically(file, [&](std::ostream& out) {
    out << header;
    std::string row;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      row.clear();
      for (double v : {cloud.x[i], cloud.y[i], cloud.z[i]}) {
        const auto f = static_cast<float>(v);
        row.append(reinterpret_cast<const char*>(&f), 4);
      }
      for (const Attribute& a : cloud.attributes) {
        if (a.type == ScalarType::Int32) {
          const auto k = static_cast<std::int32_t>(a.values[i]);
          row.append(reinterpret_cast<const char*>(&k), 4);
        } else {
          row.push_back(static_cast<char>(static_cast<std::uint8_t>(a.values[i])));
        }
      }
      out.write(row.data(), static_cast<std::streamsize>(row.size()));
    }
  });
}

// The scene laid out: its slopes and texture, the distresses placed about the field of view, and all
// shifted so that the surface rectangle from (0, 0) holds the field and every distress whole (their sand
// volume). `field` moves with them; the shift is returned.
Eigen::Vector2d layOutScene(const PatchParams& P, const PatchDraw& d, Box& field, SurfaceParams& sp) {
  sp.crossSlope = d.crossFall;
  sp.grade = d.grade;
  sp.sag = d.sag;
  sp.margin = 0.1;
  sp.texture = texturePreset(d.texture, std::clamp(d.spacing / 3, 0.0005, 0.002));
  sp.seed = key(P.seed, 0x5eed);
  Rng rng(key(P.seed, 0xd157));
  placeDistresses(d, field, rng, sp);
  Box rect = field;
  for (const Pothole& h : sp.potholes) rect.extend(reach(h));
  for (const Crack& c : sp.cracks) rect.extend(reach(c));
  rect = Box(rect.min() - Eigen::Vector2d::Constant(0.02), rect.max() + Eigen::Vector2d::Constant(0.02));
  const Eigen::Vector2d by = -rect.min();
  for (Pothole& h : sp.potholes) shift(h, by);
  for (Crack& c : sp.cracks) shift(c, by);
  for (Rut& r : sp.ruts) r.wheelPath += by.x();
  field.translate(by);
  sp.width = rect.sizes().x();
  sp.length = rect.sizes().y();
  sp.swell = drawSwell(d.swell, Box(Eigen::Vector2d::Zero(), rect.sizes()), key(P.seed, 0x5e11));
  return by;
}

// The sensor's sample grid over the laid-out scene: columns × rows, row-major from the grid's first row;
// stereo samples the surface on it, phone-lidar jittered inside its outline, the cameras cast each
// pixel's ray.
struct SampleGrid {
  const Patch& patch;
  const Box field;
  const double s = patch.draw.spacing; // m
  const bool camera = isCamera(patch.params.sensor);
  const int nx = camera ? patch.camera.columns : static_cast<int>(std::lround(patch.draw.fieldX / s));
  const int ny = camera ? patch.camera.rows : static_cast<int>(std::lround(patch.draw.fieldY / s));
  const Eigen::Vector2d first = field.min() + Eigen::Vector2d::Constant(s / 2); // stereo, phone-lidar
  const Eigen::Vector2d centre = field.center(), halfField = field.sizes() / 2;
  const RigidTransform sceneToCamera = patch.camera.cameraToScene.inverse();
  const std::uint64_t seedSamples = key(patch.params.seed, 0x5a3);   // phone-lidar's jitter
  std::vector<double> deepest = deepestById(patch.surface.params()); // m, by pothole id

  static std::vector<double> deepestById(const SurfaceParams& sp) {
    std::vector<double> deepest(
        static_cast<std::size_t>(sp.potholes.size() + sp.ruts.size() + sp.cracks.size()) + 1);
    for (const Pothole& h : sp.potholes) deepest[static_cast<std::size_t>(h.id)] = h.depth;
    return deepest;
  }
  // The phone's scan outline, a superellipse of exponent `outline` over the field.
  bool inOutline(double x, double y) const {
    return std::pow(std::abs(x - centre.x()) / halfField.x(), patch.draw.outline) +
               std::pow(std::abs(y - centre.y()) / halfField.y(), patch.draw.outline) <=
           1;
  }
  Sample at(int i, int j) const {
    const Surface& surface = patch.surface;
    Sample q;
    bool wall = false;
    if (patch.params.sensor == PatchSensor::Stereo) {
      const double x = first.x() + i * s, y = first.y() + j * s;
      const SurfacePoint p = surface.sample(x, y);
      q.scene = {x, y, p.z};
      setLabel(q, p);
      q.ok = true;
    } else if (patch.params.sensor == PatchSensor::PhoneLidar) {
      Rng r(key(seedSamples, static_cast<std::uint64_t>(j), static_cast<std::uint64_t>(i)));
      const double x = first.x() + (i + 0.8 * (r.uniform() - 0.5)) * s;
      const double y = first.y() + (j + 0.8 * (r.uniform() - 0.5)) * s;
      q.ok = inOutline(x, y);
      if (!q.ok) return q;
      const SurfacePoint p = surface.sample(x, y);
      q.scene = {x, y, p.z};
      setLabel(q, p);
    } else {
      const PatchCamera& c = patch.camera;
      const auto hit =
          castRay(surface, c.cameraToScene.translation(), pixelRay(c, i + 0.5, j + 0.5), 0.0005, &wall);
      if (!hit) return q;
      q.scene = *hit;
      q.camera = sceneToCamera * *hit;
      q.ok = q.camera.z() > 0;
      setLabel(q, surface.sample(hit->x(), hit->y()));
    }
    q.rate = holeRate(patch.draw, surface, q, i, j, nx, ny, deepest, wall);
    return q;
  }
  std::vector<Sample> samples() const {
    std::vector<Sample> grid(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny));
    tbb::parallel_for(0, ny, [&](int j) {
      for (int i = 0; i < nx; ++i) grid[static_cast<std::size_t>(j) * nx + i] = at(i, j);
    });
    return grid;
  }
};

// The sensor's window (stereo matching, depth filtering, mesh fusion) smooths the heights or ranges.
void smoothWindow(std::vector<Sample>& grid, const SampleGrid& g, double smoothing) {
  std::vector<double> v(grid.size());
  std::vector<std::uint8_t> ok(grid.size());
  for (std::size_t k = 0; k < grid.size(); ++k) {
    v[k] = g.camera ? grid[k].camera.z() : grid[k].scene.z();
    ok[k] = grid[k].ok;
  }
  smoothGrid(v, ok, g.nx, g.ny, smoothing);
  for (std::size_t k = 0; k < grid.size(); ++k) {
    if (!ok[k]) continue;
    if (g.camera)
      grid[k].camera *= v[k] / grid[k].camera.z();
    else
      grid[k].scene.z() = v[k];
  }
}

// A point as the sensor writes it, before its coordinates: scene (stereo, phone-lidar) or camera frame.
struct Reading {
  Eigen::Vector3d p;
  PointClass cls;
  std::int32_t distress;
  std::uint8_t truthClass;
};

// Noise (correlated over the grid), holes, and the points in the sensor's order: stereo's rows from the
// top (largest y) down, like the real height maps; a camera writes every pixel, an invalid one as
// (0, 0, 0) or NaN (organised).
std::vector<Reading> readings(const PatchParams& P, const PatchDraw& d, const std::vector<Sample>& grid,
                              const SampleGrid& g) {
  const int nx = g.nx, ny = g.ny;
  const std::vector<float> noise = correlatedNoise(nx, ny, d.noiseCorrelation, key(P.seed, 0x401e));
  std::vector<float> rate(grid.size());
  for (std::size_t k = 0; k < grid.size(); ++k) rate[k] = grid[k].rate;
  const std::vector<std::uint8_t> holes = holeMask(nx, ny, rate, d.holeSize, key(P.seed, 0x401));
  const std::uint64_t seedAcross = key(P.seed, 0x5a4);
  std::vector<Reading> points;
  points.reserve(grid.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int j = 0; j < ny; ++j) {
    const int row = P.sensor == PatchSensor::Stereo ? ny - 1 - j : j;
    for (int i = 0; i < nx; ++i) {
      const std::size_t k = static_cast<std::size_t>(row) * nx + i;
      const Sample& q = grid[k];
      const bool valid = q.ok && !holes[k];
      const double n = d.noise * noise[k];
      if (g.camera) {
        if (!valid) {
          const double bad = P.sensor == PatchSensor::Organised ? nan : 0.0;
          points.push_back({Eigen::Vector3d::Constant(bad), PointClass::NotRoad, 0, 0});
          continue;
        }
        const double range = q.camera.z() + n; // along the pixel's ray
        points.push_back({q.camera * (range / q.camera.z()), q.cls, q.distress, 0});
        continue;
      }
      if (!valid) continue;
      Eigen::Vector3d p = q.scene + Eigen::Vector3d(0, 0, n);
      if (P.sensor == PatchSensor::PhoneLidar) {
        Rng r(key(seedAcross, k)); // and a third of it across
        const auto [a, b] = r.normal2();
        p += Eigen::Vector3d(a, b, 0) * (d.noise / 3);
      }
      points.push_back(
          {p, q.cls, q.distress, static_cast<std::uint8_t>(q.cls == PointClass::Pothole ? 2 : 0)});
    }
  }
  return points;
}

// Scene → the sensor's coordinates: stereo's grid from its first sample and the median height, a
// camera's frame, or the phone's y-up scan frame ((x, y, z) → (x, z, −y)) turned about the new up,
// tilted and offset.
RigidTransform sensorFrame(const Patch& out, const SampleGrid& g, const std::vector<Reading>& points) {
  const PatchDraw& d = out.draw;
  if (out.params.sensor == PatchSensor::Stereo) {
    std::vector<double> z;
    for (const Reading& o : points) z.push_back(o.p.z());
    double median = 0;
    if (!z.empty()) {
      std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(z.size() / 2), z.end());
      median = z[z.size() / 2];
    }
    return Eigen::Translation3d(-g.first.x(), -g.first.y(), -median) * RigidTransform::Identity();
  }
  if (g.camera) return out.camera.cameraToScene.inverse();
  Eigen::Matrix3d yUp;
  yUp << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  const Eigen::Vector3d axis(std::cos(d.tiltAzimuth), 0, std::sin(d.tiltAzimuth));
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(d.tilt, axis) * Eigen::AngleAxisd(d.yaw, Eigen::Vector3d::UnitY()))
          .toRotationMatrix() *
      yUp;
  const Eigen::Vector3d c(g.centre.x(), g.centre.y(), out.surface.baseHeight(g.centre.x(), g.centre.y()));
  RigidTransform T = RigidTransform::Identity();
  T.linear() = R;
  T.translation() = d.offset - R * c;
  return T;
}

// The points into the cloud in the sensor's order (phone-lidar unordered: a seeded Fisher–Yates
// shuffle), float32 or on the phone's LAS lattice, with their labels.
void fillCloud(Patch& out, const std::vector<Reading>& points) {
  const PatchParams& P = out.params;
  const bool camera = isCamera(P.sensor);
  PointCloud& cloud = out.cloud;
  const std::size_t n = points.size();
  cloud.coordinateType = P.sensor == PatchSensor::PhoneLidar ? ScalarType::Float64 : ScalarType::Float32;
  cloud.resize(n);
  out.cls.resize(n);
  out.distress.resize(n);
  std::vector<std::size_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = i;
  if (P.sensor == PatchSensor::PhoneLidar) {
    Rng shuffle(key(P.seed, 0x5aff1e));
    for (std::size_t i = n; i > 1; --i) std::swap(order[i - 1], order[shuffle.below(i)]);
  }
  Attribute* truthClass =
      P.sensor == PatchSensor::Stereo ? &cloud.addAttribute("truth_class", ScalarType::UInt8) : nullptr;
  for (std::size_t i = 0; i < n; ++i) {
    const Reading& o = points[order[i]];
    const Eigen::Vector3d p = camera ? o.p : Eigen::Vector3d(out.sceneToCloud * o.p);
    for (int a = 0; a < 3; ++a) {
      double v = p[a];
      v = P.sensor == PatchSensor::PhoneLidar ? std::round(v / kLasScale) * kLasScale : static_cast<float>(v);
      (a == 0 ? cloud.x : a == 1 ? cloud.y : cloud.z)[i] = v;
    }
    out.cls[i] = o.cls;
    out.distress[i] = o.distress;
    if (truthClass) truthClass->values[i] = o.truthClass;
  }
}

// Asphalt's colour under the phone's light, from the surface's reflectance.
void colourScan(Patch& out) {
  PointCloud& cloud = out.cloud;
  for (const char* name : {"red", "green", "blue"}) cloud.addAttribute(name, ScalarType::UInt16);
  Attribute* rgb[3] = {cloud.attribute("red"), cloud.attribute("green"), cloud.attribute("blue")};
  const RigidTransform toScene = out.sceneToCloud.inverse();
  const double tint[3] = {1.0, 0.96, 0.9};
  tbb::parallel_for(std::size_t{0}, cloud.size(), [&](std::size_t i) {
    const Eigen::Vector3d q = toScene * cloud.local(i);
    const double grey = out.surface.sample(q.x(), q.y()).reflectance;
    for (int c = 0; c < 3; ++c)
      rgb[c]->values[i] = std::round(65535 * std::clamp(1.6 * grey * tint[c], 0.0, 1.0));
  });
}

// The truth: each distress whole, and the part of it in view (in the image, the scan's outline or the
// field).
std::vector<PatchDistress> distressesInView(const Patch& out, const SampleGrid& g) {
  const Surface& surface = out.surface;
  const std::vector<DistressTruth> whole = measureDistresses(surface, out.params.truth);
  TruthParams inView = out.params.truth;
  if (g.camera) {
    inView.region = [&surface, cam = out.camera, sceneToCamera = g.sceneToCamera](double x, double y) {
      return inImage(cam, sceneToCamera, Eigen::Vector3d(x, y, surface.height(x, y)));
    };
  } else if (out.params.sensor == PatchSensor::PhoneLidar) {
    inView.region = [&g](double x, double y) { return g.inOutline(x, y); };
  } else {
    inView.region = [field = g.field](double x, double y) { return field.contains(Eigen::Vector2d(x, y)); };
  }
  const std::vector<DistressTruth> seen = measureDistresses(surface, inView);
  std::vector<PatchDistress> distresses;
  for (std::size_t k = 0; k < whole.size(); ++k)
    distresses.push_back({whole[k], seen[k].area < whole[k].area, seen[k].area, seen[k].volume});
  return distresses;
}

} // namespace

Patch makePatch(const PatchParams& P) {
  Patch out;
  out.params = P;
  out.draw = drawPatch(P);
  const PatchDraw& d = out.draw;
  const bool camera = isCamera(P.sensor);

  // The field of view before the scene is laid out: the rectangle [0, fx] × [0, fy], or a camera's
  // footprint on the base plane through the rectangle's centre.
  Box field(Eigen::Vector2d::Zero(), Eigen::Vector2d(d.fieldX, d.fieldY));
  const Eigen::Vector2d look = field.center();
  if (camera) {
    out.camera = makeCamera(d, Eigen::Vector3d(look.x(), look.y(), 0));
    field = footprint(out.camera, -d.crossFall, d.grade, d.crossFall * look.x() - d.grade * look.y());
  }
  SurfaceParams sp;
  const Eigen::Vector2d by = layOutScene(P, d, field, sp);
  out.surface = makeSurface(sp);
  if (camera) {
    const Eigen::Vector2d at = look + by;
    out.camera = makeCamera(d, Eigen::Vector3d(at.x(), at.y(), out.surface.baseHeight(at.x(), at.y())));
  }

  const SampleGrid g{out, field};
  out.columns = g.nx;
  out.rows = g.ny;
  std::vector<Sample> grid = g.samples();
  smoothWindow(grid, g, d.smoothing);
  const std::vector<Reading> points = readings(P, d, grid, g);
  out.sceneToCloud = sensorFrame(out, g, points);
  out.up = out.sceneToCloud.linear() * Eigen::Vector3d::UnitZ();
  fillCloud(out, points);
  if (P.sensor == PatchSensor::PhoneLidar && d.lasPointFormat == 2) colourScan(out);
  out.distresses = distressesInView(out, g);
  return out;
}

namespace {

// What drawPatch drew (and the options set over it).
json drawnJson(const PatchDraw& d, PatchSensor sensor) {
  json drawn = {{"texture", texturePresetName(d.texture)},
                {"field_x_m", d.fieldX},
                {"field_y_m", d.fieldY},
                {"spacing_m", d.spacing},
                {"noise_m", d.noise},
                {"noise_correlation_samples", d.noiseCorrelation},
                {"smoothing_samples", d.smoothing},
                {"swell_m", d.swell},
                {"sag_m", d.sag},
                {"cross_fall", d.crossFall},
                {"grade", d.grade},
                {"potholes", d.potholes},
                {"big_pothole", d.bigPothole},
                {"crack", d.crack},
                {"depression", d.depression},
                {"pothole_holes", d.potholeHoles},
                {"edge_holes", d.edgeHoles},
                {"edge_band_samples", d.edgeBand},
                {"random_holes", d.randomHoles},
                {"hole_size_samples", d.holeSize}};
  if (isCamera(sensor)) drawn["height_m"] = d.height;
  if (isCamera(sensor) || sensor == PatchSensor::PhoneLidar) {
    drawn["tilt_rad"] = d.tilt;
    drawn["tilt_azimuth_rad"] = d.tiltAzimuth;
    drawn["yaw_rad"] = d.yaw;
  }
  if (sensor == PatchSensor::PhoneLidar) {
    drawn["outline_exponent"] = d.outline;
    drawn["offset_m"] = vec(d.offset);
    drawn["las_point_format"] = d.lasPointFormat;
  }
  return drawn;
}

// The cloud's axes, and the file as the sensor writes it.
json axesJson(const Patch& patch) {
  const PatchSensor sensor = patch.params.sensor;
  const char* up = sensor == PatchSensor::Stereo ? "+z" : sensor == PatchSensor::PhoneLidar ? "+y" : "-z";
  return {{"up", up},
          {"up_vector", vec(patch.up)},
          {"note", sensor == PatchSensor::Stereo
                       ? "x = column·spacing, y = row·spacing (from the bottom row), z = height − the median"
                   : sensor == PatchSensor::PhoneLidar
                       ? "y up (x, z horizontal), turned about y and tilted as drawn"
                       : "camera frame: x along the columns, y along the rows, z the range along the optical "
                         "axis toward the road"}};
}

json cloudJson(const Patch& patch) {
  const PatchSensor sensor = patch.params.sensor;
  std::size_t valid = 0;
  for (PointClass c : patch.cls) valid += c != PointClass::NotRoad;
  const char* invalid = sensor == PatchSensor::DepthCamera ? "(0, 0, 0)"
                        : sensor == PatchSensor::Organised ? "NaN"
                                                           : "left out";
  json cloud = {{"file", sensor == PatchSensor::PhoneLidar ? "patch.las" : "patch.ply"},
                {"points", patch.cloud.size()},
                {"valid_points", valid},
                {"invalid_points", invalid},
                {"order", sensor == PatchSensor::Stereo
                              ? "rows from the top (largest y) down, columns from x = 0"
                          : sensor == PatchSensor::PhoneLidar ? "unordered"
                                                              : "row-major, every pixel"}};
  if (sensor != PatchSensor::PhoneLidar) cloud["grid"] = {{"columns", patch.columns}, {"rows", patch.rows}};
  return cloud;
}

// Each distress whole, how much of it is in view, and its centroid and deepest point in the cloud.
json patchDistressesJson(const Patch& patch) {
  json distresses = json::array();
  for (const PatchDistress& t : patch.distresses) {
    json j = distressJson(patch.surface.params(), t.truth, RigidTransform::Identity());
    j["truncated"] = t.truncated;
    j["area_in_view_m2"] = t.areaInView;
    j["volume_in_view_m3"] = t.volumeInView;
    j["centroid_cloud"] = vec(Eigen::Vector3d(patch.sceneToCloud * t.truth.centroid));
    j["deepest_cloud"] = vec(Eigen::Vector3d(patch.sceneToCloud * t.truth.deepest));
    distresses.push_back(j);
  }
  return distresses;
}

} // namespace

std::string patchTruthJson(const Patch& patch) {
  const PatchSensor sensor = patch.params.sensor;
  const SurfaceParams& sp = patch.surface.params();
  const json cloud = cloudJson(patch);
  json doc = {{"schema", "pavecloud.synth.patch/1"},
              {"seed", patch.params.seed},
              {"sensor", patchSensorName(sensor)},
              {"frame",
               "scene: z up, metres, x and y as a lane's from the surface rectangle's corner; distresses "
               "in the scene frame, scene_to_cloud maps it into the cloud's coordinates"},
              {"axes", axesJson(patch)},
              {"scene_to_cloud", matrix(patch.sceneToCloud)},
              {"files", {{"cloud", cloud["file"]}, {"truth", "truth.ply"}}},
              {"cloud", cloud},
              {"drawn", drawnJson(patch.draw, sensor)},
              {"surface", surfaceJson(sp)},
              {"class_counts", classCounts(patch.cls)},
              {"distresses", patchDistressesJson(patch)},
              {"features", featuresJson(sp, RigidTransform::Identity(), true)}};
  if (isCamera(sensor)) {
    const PatchCamera& c = patch.camera;
    doc["camera"] = {{"columns", c.columns}, {"rows", c.rows}, {"f_px", c.f},
                     {"cx_px", c.cx},        {"cy_px", c.cy},  {"camera_to_scene", matrix(c.cameraToScene)}};
  }
  return doc.dump(1) + "\n";
}

void writePatch(const Patch& patch, const std::filesystem::path& dir) {
  makeDir(dir);
  const PatchSensor sensor = patch.params.sensor;
  PointCloud truth;
  truth.coordinateType = patch.cloud.coordinateType;
  truth.origin = patch.cloud.origin;
  truth.x = patch.cloud.x;
  truth.y = patch.cloud.y;
  truth.z = patch.cloud.z;
  Attribute& cls = truth.addAttribute("class", ScalarType::Int32);
  Attribute& distress = truth.addAttribute("distress", ScalarType::Int32);
  for (std::size_t i = 0; i < truth.size(); ++i) {
    cls.values[i] = static_cast<double>(patch.cls[i]);
    distress.values[i] = patch.distress[i];
  }
  PlyWriteOptions ply;
  ply.coordinates = patch.cloud.coordinateType;
  if (sensor == PatchSensor::PhoneLidar) {
    LasWriteOptions las;
    las.minorVersion = 2;
    las.pointFormat = patch.draw.lasPointFormat;
    las.scale = kLasScale;
    las.zeroBounds = true;
    las.systemIdentifier = "libLAS";
    las.generatingSoftware = "libLAS 1.8.1";
    writeLas(patch.cloud, dir / "patch.las", las);
    writePly(truth, dir / "truth.ply", ply);
  } else if (sensor == PatchSensor::Organised) {
    writeOrganisedPly(patch.cloud, patch.columns, patch.rows, dir / "patch.ply");
    writeOrganisedPly(truth, patch.columns, patch.rows, dir / "truth.ply");
  } else {
    writePly(patch.cloud, dir / "patch.ply", ply);
    writePly(truth, dir / "truth.ply", ply);
  }
  writeText(dir / "truth.json", patchTruthJson(patch));
}

} // namespace pave::synth
