// Sensor (b): a UAV photogrammetry (SfM) road cloud in a projected CRS, after the second paper
// (Biçici & Zeybek 2021): a sloped two-lane road, 5–20 mm point spacing, σ 2–5 mm, kerbs, a
// sidewalk and retaining wall, a grass verge with shrubs, trees and poles, potholes, ruts and cracks.
#include "detail.hpp"

#include <cpl_conv.h>
#include <cpl_error.h>
#include <ogr_spatialref.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <mutex>

namespace pave::synth {

using namespace detail;

std::string utmWkt(int zone) {
  if (zone < 1 || zone > 60) throw Error("synth", {}, {}, "UTM zone must be 1–60");
  const std::string z = std::to_string(zone), cm = std::to_string(-183 + 6 * zone);
  return "PROJCS[\"WGS 84 / UTM zone " + z +
         "N\",GEOGCS[\"WGS 84\",DATUM[\"WGS_1984\",SPHEROID[\"WGS 84\",6378137,298.257223563,"
         "AUTHORITY[\"EPSG\",\"7030\"]],AUTHORITY[\"EPSG\",\"6326\"]],PRIMEM[\"Greenwich\",0,"
         "AUTHORITY[\"EPSG\",\"8901\"]],UNIT[\"degree\",0.0174532925199433,AUTHORITY[\"EPSG\",\"9122\"]],"
         "AUTHORITY[\"EPSG\",\"4326\"]],PROJECTION[\"Transverse_Mercator\"],PARAMETER[\"latitude_of_origin\","
         "0],"
         "PARAMETER[\"central_meridian\"," +
         cm +
         "],PARAMETER[\"scale_factor\",0.9996],PARAMETER[\"false_easting\",500000],"
         "PARAMETER[\"false_northing\",0],UNIT[\"metre\",1,AUTHORITY[\"EPSG\",\"9001\"]],"
         "AXIS[\"Easting\",EAST],AXIS[\"Northing\",NORTH],AUTHORITY[\"EPSG\",\"" +
         std::to_string(32600 + zone) + "\"]]";
}

std::string_view lengthUnitName(LengthUnit u) {
  switch (u) {
  case LengthUnit::Metre: return "m";
  case LengthUnit::Foot: return "ft";
  case LengthUnit::UsSurveyFoot: return "us-ft";
  }
  return "unknown";
}

LengthUnit parseLengthUnit(std::string_view name) {
  for (auto u : {LengthUnit::Metre, LengthUnit::Foot, LengthUnit::UsSurveyFoot})
    if (name == lengthUnitName(u)) return u;
  throw Error("synth", {}, {}, "unknown unit '" + std::string(name) + "' (m, ft or us-ft)");
}

double metresPerUnit(LengthUnit u) {
  switch (u) {
  case LengthUnit::Metre: return 1.0;
  case LengthUnit::Foot: return 0.3048;
  case LengthUnit::UsSurveyFoot: return 1200.0 / 3937.0;
  }
  return 1.0;
}

std::string epsgWkt(int epsg) {
  static std::mutex once; // GDAL's error handler stack is per thread; its PROJ context set-up is not
  const std::lock_guard<std::mutex> lock(once);
  CPLPushErrorHandler(CPLQuietErrorHandler);
  OGRSpatialReference srs;
  const OGRErr err = srs.importFromEPSG(epsg);
  char* wkt = nullptr;
  if (err == OGRERR_NONE) srs.exportToWkt(&wkt);
  CPLPopErrorHandler();
  std::string out = wkt ? wkt : "";
  CPLFree(wkt);
  if (out.empty()) throw Error("synth", {}, {}, "GDAL does not know EPSG:" + std::to_string(epsg));
  return out;
}

namespace {

// The state-plane CRS of a unit (feet), and where a road starts in it: Portland, Oregon and
// Albuquerque, New Mexico (easting, northing, elevation in the CRS's feet).
int statePlaneEpsg(LengthUnit u) { return u == LengthUnit::Foot ? 2994 : 2903; }

} // namespace

RoadParams statePlaneRoad(LengthUnit units) {
  RoadParams p;
  p.units = units;
  if (units == LengthUnit::Foot) {
    p.easting = 753594.0;
    p.northing = 1381648.0;
    p.elevation = 150.0;
  } else if (units == LengthUnit::UsSurveyFoot) {
    p.easting = 1520747.0;
    p.northing = 1484646.0;
    p.elevation = 5000.0;
  }
  return p;
}

RoadParams drawRoad(const RoadParams& params) {
  RoadParams p = params;
  p.variety = true;
  Rng rng(key(params.seed, 0x7a91e7));
  p.grade = rng.uniform(-0.13, 0.13);
  p.gradeEnd = std::clamp(p.grade + rng.uniform(-0.03, 0.03), -0.13, 0.13);
  p.superelevation = rng.uniform(0, 0.06);
  p.noise = rng.uniform(0.002, 0.005);
  p.spacing = std::exp(rng.uniform(std::log(0.005), std::log(0.02)));
  p.texture = kTexturePresets[rng.below(kTexturePresets.size())];
  const bool kerbs = rng.chance(0.7);
  p.kerbHeight = kerbs ? rng.uniform(0.08, 0.2) : 0.0;
  p.kerbWidth = rng.uniform(0.1, 0.3);
  p.sidewalkWidth = rng.uniform(1.0, 3.0);
  p.wall = rng.chance(0.5);
  p.wallHeight = p.wall ? rng.uniform(0.5, 3.0) : 0.0;
  const bool verge = rng.chance(0.6); // with grass, shrubs, trees and poles, or a bare 0.3 m strip
  p.vergeWidth = verge ? rng.uniform(1.0, 4.0) : 0.3;
  p.treesPer100m = verge ? rng.uniform(0, 8) : 0.0;
  p.shrubsPer100m = verge ? rng.uniform(0, 16) : 0.0;
  p.polesPer100m = verge ? rng.uniform(0, 5) : 0.0;
  p.potholesPer100m = rng.uniform(0, 30);
  p.rutsPer100m = rng.uniform(0, 20);
  p.cracksPer100m = rng.uniform(0, 30);
  p.manholesPer100m = rng.uniform(0, 6);
  p.markings = rng.chance(0.8);
  p.azimuth = rng.uniform(0, 2 * std::numbers::pi);
  p.densityVariation = rng.uniform(0.1, 0.5);
  return p;
}

namespace {

// Per-point output columns; rows are written at fixed offsets so parallel writers never meet.
struct Columns {
  double *x, *y, *z, *intensity, *lasClass, *cls, *distress;
};

struct Point {
  Eigen::Vector3d p; // road frame, m
  double reflectance;
  LasClass las;
  PointClass cls;
  int distress;
};

// Smooth value noise in [0, 1] on a lattice of `spacing` (bilinear of hashed nodes).
double valueNoise(std::uint64_t seed, double x, double y, double spacing) {
  const double fx = x / spacing, fy = y / spacing;
  const double ix = std::floor(fx), iy = std::floor(fy), tx = smoothstep(fx - ix), ty = smoothstep(fy - iy);
  auto node = [&](double i, double j) {
    return 0.5 + 0.5 * hashSigned(key(seed, static_cast<std::uint64_t>(static_cast<std::int64_t>(i)),
                                      static_cast<std::uint64_t>(static_cast<std::int64_t>(j))));
  };
  const double a = node(ix, iy) + tx * (node(ix + 1, iy) - node(ix, iy));
  const double b = node(ix, iy + 1) + tx * (node(ix + 1, iy + 1) - node(ix, iy + 1));
  return a + ty * (b - a);
}

struct Shrub {
  Eigen::Vector3d centre, radii;
};
struct Tree {
  Eigen::Vector2d at;
  double trunkRadius, trunkHeight, canopyRadius;
};

double ellipsoidArea(const Eigen::Vector3d& r) { // Knud Thomsen's approximation
  constexpr double p = 1.6075;
  const double a = std::pow(r.x(), p), b = std::pow(r.y(), p), c = std::pow(r.z(), p);
  return 4 * std::numbers::pi * std::pow((a * b + a * c + b * c) / 3, 1 / p);
}

Eigen::Vector3d unitVector(Rng& rng) {
  const double z = rng.uniform(-1, 1), phi = rng.uniform(0, 2 * std::numbers::pi), s = std::sqrt(1 - z * z);
  return {s * std::cos(phi), s * std::sin(phi), z};
}

void checkRoad(const RoadParams& P) {
  auto need = [](bool ok, const char* what) {
    if (!ok) throw Error("synth", {}, {}, what);
  };
  need(P.length > 0 && P.width > 0 && std::isfinite(P.length) && std::isfinite(P.width),
       "road length and width must be positive");
  need(P.spacing >= 0.001 && P.spacing <= 1, "point spacing must be 0.001–1 m");
  need(P.noise >= 0 && P.noise < 0.1, "noise must be 0–0.1 m");
  need(std::abs(P.grade) < 0.5 && std::abs(P.gradeEnd) < 0.5 && std::abs(P.superelevation) < 0.3,
       "grade must be below 50 % and superelevation below 30 %");
  need(P.kerbHeight >= 0 && P.kerbWidth > 0 && P.sidewalkWidth > 0 && P.wallHeight >= 0 && P.vergeWidth > 0,
       "kerb, sidewalk, wall and verge sizes must be positive");
  need(P.densityVariation >= 0 && P.densityVariation < 1 && P.strayPoints >= 0 && P.strayPoints < 0.1,
       "density variation must be in [0, 1) and stray points below 10 %");
  const double area = (P.width + 2 * P.kerbWidth + P.sidewalkWidth + P.vergeWidth + 0.3) * P.length;
  need(area / (P.spacing * P.spacing) < 1.5e9, "too many points (over 1.5 billion); use a larger spacing");
}

// How many of a thing drawn at `per100m` the road holds.
int onRoad(const RoadParams& P, double per100m) {
  return static_cast<int>(std::lround(per100m * P.length / 100));
}

// Ruts in the wheel paths of either lane, each clear of the kerbs and of the ruts before it (50 tries).
void placeRoadRuts(const RoadParams& P, Rng& rng, std::vector<Eigen::AlignedBox2d>& taken, int& id,
                   SurfaceParams& sp) {
  const double laneWidth = P.width / 2;
  for (int k = 0, n = onRoad(P, P.rutsPer100m); k < n; ++k)
    for (int attempt = 0; attempt < 50; ++attempt) {
      const int lane = static_cast<int>(rng.below(2)), side = rng.chance(0.5) ? 1 : -1;
      const double wheelPath = laneWidth * (lane + 0.5) + side * std::min(0.9, laneWidth / 2 - 0.5);
      const double len = std::min(rng.uniform(P.ranges.rutLengthMin, P.ranges.rutLengthMax), P.length - 1.0);
      if (len <= 0.5) break;
      const double start = rng.uniform(0.5, P.length - 0.5 - len);
      Rut r = drawRut(rng, P.ranges, id, wheelPath + rng.uniform(-0.1, 0.1), start, start + len);
      const Eigen::AlignedBox2d box = reach(r, 0, P.length);
      bool clear = box.min().x() > 0.05 && box.max().x() < P.width - 0.05;
      for (const auto& t : taken) clear = clear && !t.intersects(box);
      if (!clear) continue;
      taken.push_back(box);
      sp.ruts.push_back(r);
      ++id;
      break;
    }
}

// Manhole covers near a lane's centre line, where there is room.
void placeRoadManholes(const RoadParams& P, Rng& rng, std::vector<Eigen::AlignedBox2d>& taken,
                       SurfaceParams& sp) {
  const double laneWidth = P.width / 2;
  for (int k = 0, n = onRoad(P, P.manholesPer100m); k < n; ++k) {
    Manhole m;
    m.coverDiameter = rng.uniform(0.55, 0.7);
    m.gapDepth = rng.uniform(0.02, 0.04);
    m.coverOffset = rng.uniform(-0.015, 0.0);
    m.patternAngle = rng.uniform(0, std::numbers::pi / 2);
    const double outer = m.coverDiameter / 2 + m.gap + m.frameWidth;
    const Eigen::AlignedBox2d box(Eigen::Vector2d::Constant(-outer), Eigen::Vector2d::Constant(outer));
    const double x = laneWidth * (static_cast<double>(rng.below(2)) + 0.5);
    const Eigen::AlignedBox2d band(Eigen::Vector2d(x - 0.2 - outer, 0.5),
                                   Eigen::Vector2d(x + 0.2 + outer, P.length - 0.5));
    if (auto s = findPlace(rng, box, band, taken, 0.1)) {
      m.centre = *s;
      taken.emplace_back(box.min() + *s, box.max() + *s);
      sp.manholes.push_back(m);
    }
  }
}

// Edge lines 0.3 m inside the kerbs and a dashed centre line (3 m dashes, 6 m gaps).
void addRoadMarkings(const RoadParams& P, SurfaceParams& sp) {
  Marking edge;
  edge.width = 0.12;
  edge.length = P.length;
  edge.centre = {0.3, P.length / 2};
  sp.markings.push_back(edge);
  edge.centre = {P.width - 0.3, P.length / 2};
  sp.markings.push_back(edge);
  for (double y = 1.5; y - 1.5 < P.length; y += 9.0) {
    Marking dash = edge;
    dash.length = 3.0;
    dash.centre = {P.width / 2, y};
    sp.markings.push_back(dash);
  }
}

// The carriageway's surface: its slopes and texture, distresses, manholes and markings drawn from the
// seed, clear of each other.
SurfaceParams roadSurface(const RoadParams& P) {
  SurfaceParams sp;
  sp.width = P.width;
  sp.length = P.length;
  sp.margin = 0.05;
  sp.crossSlope = P.superelevation;
  sp.grade = P.grade;
  sp.gradeChange = (P.gradeEnd - P.grade) / P.length;
  sp.texture = texturePreset(P.texture, P.textureCell);
  sp.binSize = 0.1;
  sp.seed = key(P.seed, 0x5eed);
  Rng rng(key(P.seed, 0xd157));
  std::vector<Eigen::AlignedBox2d> taken;
  int id = 1;
  placeRoadRuts(P, rng, taken, id, sp);
  placeRoadManholes(P, rng, taken, sp);
  const Eigen::AlignedBox2d region(Eigen::Vector2d(0.3, 0.3), Eigen::Vector2d(P.width - 0.3, P.length - 0.3));
  placePotholesAndCracks(rng, P.ranges, onRoad(P, P.potholesPer100m), onRoad(P, P.cracksPer100m), region, 0.1,
                         taken, id, sp);
  if (P.markings) addRoadMarkings(P, sp);
  return sp;
}

// Road frame → CRS: the road's y axis points along the azimuth (clockwise from grid north). In feet, the
// CRS coordinates are those in metres over the foot; the road frame stays in metres.
void placeInCrs(const RoadParams& P, RoadSurvey& road) {
  const double ca = std::cos(P.azimuth), sa = std::sin(P.azimuth);
  road.roadToWorld = RigidTransform::Identity();
  road.roadToWorld.linear() << ca, sa, 0, -sa, ca, 0, 0, 0, 1;
  const bool metres = P.units == LengthUnit::Metre;
  const Eigen::Vector3d start(P.easting, P.northing, P.elevation); // CRS unit
  road.metresPerUnit = metresPerUnit(P.units);
  road.roadToWorld.translation() = metres ? start : Eigen::Vector3d(start * road.metresPerUnit);
  PointCloud& cloud = road.cloud;
  cloud.origin = suggestedOrigin(start);
  cloud.crs.epsg = metres ? 32600 + P.utmZone : statePlaneEpsg(P.units);
  cloud.crs.wkt = metres ? utmWkt(P.utmZone) : epsgWkt(cloud.crs.epsg);
  setCrsUnits(cloud.crs); // as a reader of its files sets them
  cloud.coordinateType = ScalarType::Float64;
}

// The cross-section (road frame x): wall top | wall face | sidewalk | kerb | carriageway | kerb | verge,
// and the ground sampled on it.
struct CrossSection {
  const RoadParams& P;
  const Surface& surface;
  double s = P.spacing, kw = P.kerbWidth, kh = P.kerbHeight; // m
  double xWall = -kw - P.sidewalkWidth, xMin = xWall - 0.3, xMax = P.width + kw + P.vergeWidth;
  std::uint64_t seedDensity = key(P.seed, 0xde5);

  double edgeLeft(double y) const { return surface.baseHeight(0, y); }
  double edgeRight(double y) const { return surface.baseHeight(P.width, y); }
  double sidewalkZ(double x, double y) const { return edgeLeft(y) + kh + 0.02 * (-kw - x); }
  double vergeZ(double x, double y) const {
    return edgeRight(y) + kh - 0.05 - 0.1 * (x - P.width - kw) / P.vergeWidth +
           0.06 * (valueNoise(key(P.seed, 0x9a55), x, y, 1.5) - 0.5);
  }
  // A node of the jittered ground grid, kept with a probability that varies smoothly (SfM density).
  bool groundCandidate(long i, long j, Rng& r, Eigen::Vector2d& at) const {
    const double x = xMin + (i + 0.5 + 0.8 * (r.uniform() - 0.5)) * s;
    const double y = (j + 0.5 + 0.8 * (r.uniform() - 0.5)) * s;
    at = {x, y};
    const double keep = 1 - P.densityVariation * valueNoise(seedDensity, x, y, 3.0);
    return r.uniform() < keep && x < xMax && y < P.length;
  }
  Point groundPoint(const Eigen::Vector2d& at, Rng& r) const {
    Point pt;
    const double x = at.x(), y = at.y();
    pt.cls = PointClass::NotRoad;
    pt.distress = 0;
    double z;
    if (x >= 0 && x <= P.width) {
      const SurfacePoint sp = surface.sample(x, y);
      z = sp.z;
      pt.cls = sp.cls;
      pt.distress = sp.distress;
      pt.reflectance = sp.reflectance;
      pt.las = LasClass::RoadSurface;
    } else if (x < xWall && P.wall) {
      z = sidewalkZ(xWall, y) + P.wallHeight;
      pt.reflectance = 0.4;
      pt.las = LasClass::Building;
    } else if (x < -kw) {
      z = sidewalkZ(x, y);
      pt.reflectance = 0.35;
      pt.las = LasClass::Ground;
    } else if (x < 0) {
      z = edgeLeft(y) + kh;
      pt.reflectance = 0.45;
      pt.las = LasClass::Ground;
    } else if (x <= P.width + kw) {
      z = edgeRight(y) + kh;
      pt.reflectance = 0.45;
      pt.las = LasClass::Ground;
    } else {
      z = vergeZ(x, y) + 0.015 * r.normal(); // grass
      pt.reflectance = 0.15;
      pt.las = LasClass::Ground;
    }
    pt.p = {x, y, z};
    return pt;
  }
};

Point withNoise(Point pt, Rng& r, double sigma) {
  pt.p += sigma * Eigen::Vector3d(r.normal(), r.normal(), r.normal());
  return pt;
}

// A vertical face x = const from zFrom to zTo above the carriageway's edge on its side.
struct Face {
  double x, zFrom, zTo, reflectance; // m, m, m, 0..1
  LasClass las;
  std::uint64_t tag; // its draws' key
};

// The points off the ground grid: vertical faces (kerbs, wall) and objects (shrubs, trees, poles), drawn
// serially and sampled per object, and stray points.
struct OffGround {
  const CrossSection& cs;
  std::vector<Point> points;

  void add(const Point& pt, Rng& r, double scale) { points.push_back(withNoise(pt, r, scale * cs.P.noise)); }
  // On a jittered (y, z) grid.
  void face(const Face& f) {
    const double s = cs.s;
    const long nyf = static_cast<long>(std::ceil(cs.P.length / s));
    for (long j = 0; j < nyf; ++j) {
      Rng r(key(cs.P.seed, f.tag, static_cast<std::uint64_t>(j)));
      const double y = (j + 0.5 + 0.8 * (r.uniform() - 0.5)) * s;
      const double z0 = f.zFrom + (f.x <= 0 ? cs.edgeLeft(y) : cs.edgeRight(y));
      const double z1 = f.zTo + (f.x <= 0 ? cs.edgeLeft(y) : cs.edgeRight(y));
      for (double z = z0 + s * r.uniform(); z < z1; z += s)
        add({{f.x, y, z}, f.reflectance, f.las, PointClass::NotRoad, 0}, r, 1);
    }
  }
  void faces() {
    const RoadParams& P = cs.P;
    face({0, 0, cs.kh, 0.45, LasClass::Ground, 0xfa1});
    face({P.width, 0, cs.kh, 0.45, LasClass::Ground, 0xfa2});
    // The wall face rises from the sidewalk's back edge.
    const double back = cs.kh + 0.02 * (-cs.kw - cs.xWall);
    if (P.wall) face({cs.xWall, back, back + P.wallHeight, 0.4, LasClass::Building, 0xfa3});
  }
  // SfM reconstructs foliage sparsely: at 1.5 × the spacing (at least 1 cm).
  double vegetationSpacing() const { return std::max(cs.s, 0.01) * 1.5; }
  void shrubs(Rng& objects) {
    const RoadParams& P = cs.P;
    const double vergeMid = P.width + cs.kw + P.vergeWidth / 2, veg = vegetationSpacing();
    for (int k = 0, n = onRoad(P, P.shrubsPer100m); k < n; ++k) {
      Shrub sh;
      sh.radii = {objects.uniform(0.3, 0.8), objects.uniform(0.3, 0.8), objects.uniform(0.3, 0.7)};
      const double x = vergeMid + objects.uniform(-0.3, 0.3) * P.vergeWidth, y = objects.uniform(0, P.length);
      sh.centre = {x, y, cs.vergeZ(x, y) + 0.6 * sh.radii.z()};
      const auto m = static_cast<std::size_t>(0.7 * ellipsoidArea(sh.radii) / (veg * veg));
      Rng r(key(P.seed, 0x5b, static_cast<std::uint64_t>(k)));
      for (std::size_t q = 0; q < m; ++q) {
        const Eigen::Vector3d u = unitVector(r);
        const Eigen::Vector3d p = sh.centre + (1 + 0.1 * r.normal()) * sh.radii.cwiseProduct(u);
        if (p.z() < cs.vergeZ(p.x(), p.y())) continue;
        add({p, 0.12, LasClass::MediumVegetation, PointClass::NotRoad, 0}, r, 3);
      }
    }
  }
  // A cylinder's mantle (trunks, poles) of `radius` and `height` standing on the ground at `at`.
  void mantle(const Eigen::Vector2d& at, double ground, double radius, double height, double reflectance,
              LasClass las, Rng& r) {
    const auto m = static_cast<std::size_t>(2 * std::numbers::pi * radius * height / (cs.s * cs.s));
    for (std::size_t q = 0; q < m; ++q) {
      const double a = r.uniform(0, 2 * std::numbers::pi), h = r.uniform(0, height);
      const Eigen::Vector3d p(at.x() + radius * std::cos(a), at.y() + radius * std::sin(a), ground + h);
      add({p, reflectance, las, PointClass::NotRoad, 0}, r, 1);
    }
  }
  void trees(Rng& objects) {
    const RoadParams& P = cs.P;
    const double veg = vegetationSpacing();
    for (int k = 0, n = onRoad(P, P.treesPer100m); k < n; ++k) {
      Tree t;
      t.canopyRadius = objects.uniform(1.5, 2.5);
      t.at = {P.width + cs.kw + std::max(P.vergeWidth / 2, t.canopyRadius - 0.5),
              objects.uniform(0, P.length)};
      t.trunkRadius = objects.uniform(0.12, 0.2);
      t.trunkHeight = objects.uniform(2.0, 3.0);
      const double ground = cs.vergeZ(t.at.x(), t.at.y());
      Rng r(key(P.seed, 0x7ee, static_cast<std::uint64_t>(k)));
      mantle(t.at, ground, t.trunkRadius, t.trunkHeight, 0.2, LasClass::HighVegetation, r);
      const Eigen::Vector3d c(t.at.x(), t.at.y(), ground + t.trunkHeight + 0.8 * t.canopyRadius);
      const auto mc = static_cast<std::size_t>(0.6 * 4 * std::numbers::pi * t.canopyRadius * t.canopyRadius /
                                               (veg * veg));
      for (std::size_t q = 0; q < mc; ++q) {
        Eigen::Vector3d u = unitVector(r);
        if (u.z() < -0.3) u.z() = -u.z(); // the underside is hidden from the air
        add({c + t.canopyRadius * (1 + 0.12 * r.normal()) * u, 0.1, LasClass::HighVegetation,
             PointClass::NotRoad, 0},
            r, 4);
      }
    }
  }
  void poles(Rng& objects) {
    const RoadParams& P = cs.P;
    for (int k = 0, n = onRoad(P, P.polesPer100m); k < n; ++k) {
      const Eigen::Vector2d at(P.width + cs.kw + 0.4, objects.uniform(0, P.length));
      const double ground = cs.vergeZ(at.x(), at.y());
      Rng r(key(P.seed, 0x901e, static_cast<std::uint64_t>(k)));
      mantle(at, ground, 0.08, 6.0, 0.3, LasClass::Unclassified, r);
    }
  }
  // Stray SfM points floating above or sunk below the ground.
  void strays(std::size_t nGround) {
    const RoadParams& P = cs.P;
    const auto m = static_cast<std::size_t>(P.strayPoints * static_cast<double>(nGround));
    Rng r(key(P.seed, 0x57a));
    for (std::size_t q = 0; q < m; ++q) {
      const double x = r.uniform(cs.xMin, cs.xMax), y = r.uniform(0, P.length);
      const double z = cs.surface.baseHeight(std::clamp(x, 0.0, P.width), y) + r.uniform(-0.3, 2.0);
      points.push_back({{x, y, z}, 0.2, LasClass::LowNoise, PointClass::NotRoad, 0});
    }
  }
};

// Writes points into the cloud's columns in CRS coordinates less the cloud's origin.
struct ColumnWriter {
  Columns col;
  Eigen::Matrix3d R; // road frame → CRS
  bool metres;
  double unit;                  // m per CRS unit
  Eigen::Vector3d shiftToLocal; // CRS unit, the road's start less the cloud's origin

  ColumnWriter(const RoadSurvey& road, PointCloud& cloud, std::size_t total)
      : R(road.roadToWorld.linear()), metres(road.params.units == LengthUnit::Metre),
        unit(road.metresPerUnit),
        shiftToLocal(Eigen::Vector3d(road.params.easting, road.params.northing, road.params.elevation) -
                     cloud.origin) {
    cloud.resize(total);
    for (auto [name, type] : {std::pair{"intensity", ScalarType::UInt16},
                              {"classification", ScalarType::UInt8},
                              {"class", ScalarType::Int32},
                              {"distress", ScalarType::Int32}})
      cloud.addAttribute(name, type);
    col = {cloud.x.data(),
           cloud.y.data(),
           cloud.z.data(),
           cloud.attributes[0].values.data(),
           cloud.attributes[1].values.data(),
           cloud.attributes[2].values.data(),
           cloud.attributes[3].values.data()};
  }
  void operator()(std::size_t at, const Point& pt, double nIntensity) const {
    const Eigen::Vector3d w =
        metres ? Eigen::Vector3d(R * pt.p + shiftToLocal) : Eigen::Vector3d(R * pt.p / unit + shiftToLocal);
    col.x[at] = w.x();
    col.y[at] = w.y();
    col.z[at] = w.z();
    col.intensity[at] = std::round(65535 * std::clamp(pt.reflectance + 0.03 * nIntensity, 0.0, 1.0));
    col.lasClass[at] = static_cast<double>(pt.las);
    col.cls[at] = static_cast<double>(pt.cls);
    col.distress[at] = pt.distress;
  }
};

// The truth into CRS coordinates: horizontal measures are unchanged by the turn (and stay in metres);
// positions move.
void truthToCrs(RoadSurvey& road) {
  const RoadParams& P = road.params;
  const bool metres = P.units == LengthUnit::Metre;
  const Eigen::Vector3d start(P.easting, P.northing, P.elevation);
  const Eigen::Matrix3d turn = road.roadToWorld.linear();
  const double unit = road.metresPerUnit;
  auto toCrs = [&](const Eigen::Vector3d& v) -> Eigen::Vector3d {
    return metres ? Eigen::Vector3d(road.roadToWorld * v) : Eigen::Vector3d(turn * v / unit + start);
  };
  for (DistressTruth& t : road.distresses) {
    t.centroid = toCrs(t.centroid);
    t.deepest = toCrs(t.deepest);
    auto toWorld = [&](Eigen::Vector2d& v) { v = toCrs(Eigen::Vector3d(v.x(), v.y(), 0)).head<2>(); };
    for (auto& v : t.polygon) toWorld(v);
    for (auto& line : t.centreLines)
      for (auto& v : line) toWorld(v);
  }
}

} // namespace

RoadSurvey makeRoad(const RoadParams& P) {
  checkRoad(P);
  RoadSurvey road;
  road.params = P;
  road.surface = makeSurface(roadSurface(P));
  placeInCrs(P, road);
  const CrossSection cs{P, road.surface};

  // The ground on a jittered grid: pass 1 counts the kept points of every row, pass 2 writes them at
  // their offsets (no per-point allocation).
  const std::uint64_t seedGround = key(P.seed, 0x96d);
  const long nx = static_cast<long>(std::ceil((cs.xMax - cs.xMin) / cs.s)),
             ny = static_cast<long>(std::ceil(P.length / cs.s));
  auto groundCandidate = [&](long i, long j, Rng& r, Eigen::Vector2d& at) {
    return cs.groundCandidate(i, j, r, at);
  };
  const std::vector<std::size_t> rowStart = keptPerRow(nx, ny, seedGround, groundCandidate);
  const std::size_t nGround = rowStart.back();

  OffGround extra{cs, {}};
  Rng objects(key(P.seed, 0x0b1));
  extra.faces();
  extra.shrubs(objects);
  extra.trees(objects);
  extra.poles(objects);
  extra.strays(nGround);

  const ColumnWriter store(road, road.cloud, nGround + extra.points.size());
  writeKept(nx, ny, seedGround, rowStart, groundCandidate,
            [&](std::size_t k, const Eigen::Vector2d& xy, Rng& r) {
              const Point pt = withNoise(cs.groundPoint(xy, r), r, P.noise);
              store(k, pt, r.normal());
            });
  tbb::parallel_for(std::size_t{0}, extra.points.size(), [&](std::size_t q) {
    Rng r(key(P.seed, 0x1e7, q));
    store(nGround + q, extra.points[q], r.normal());
  });

  TruthParams tp;
  tp.cell = 0.002;
  road.distresses = measureDistresses(road.surface, tp);
  truthToCrs(road);
  return road;
}

} // namespace pave::synth
