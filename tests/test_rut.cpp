// Rut segmentation (issue 5, structured-light paper §2.3): the RANSAC reference surface against
// closed forms, the measurements against shapes of known size, and the whole RANSAC–DBSCAN chain
// against the truth of synthetic lanes (per-point precision, recall and F1 as in §3.3.1).
#include "measure/distress_detail.hpp"
#include "pave/geometry.hpp"
#include "pave/pipeline.hpp"
#include "pave/synth.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <vector>

namespace {

using namespace pave;
using synth::PointClass;

std::uint64_t mix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// A standard normal value that is a pure function of (seed, i), so that a parallel fill is seeded.
double gaussian(std::uint64_t seed, std::uint64_t i) {
  const double u1 = (static_cast<double>(mix64(seed ^ mix64(2 * i)) >> 11) + 0.5) * 0x1.0p-53;
  const double u2 = (static_cast<double>(mix64(seed ^ mix64(2 * i + 1)) >> 11) + 0.5) * 0x1.0p-53;
  return std::sqrt(-2 * std::log(u1)) * std::cos(2 * std::numbers::pi * u2);
}

// A section sampled on a regular grid, with the true class and distress id of every point.
struct Section {
  PointCloud cloud;
  std::vector<PointClass> cls;
  std::vector<int> distress;
};

// The surface's rectangle [0, width] × [0, length] sampled every `step` (m), heights with Gaussian
// noise of σ = sigma (m), like a structured-light section (0.1 mm: the sensor's repeatability).
Section sampleSurface(const synth::Surface& s, double step, double sigma, std::uint64_t seed) {
  const auto nx = static_cast<long>(std::floor(s.params().width / step));
  const auto ny = static_cast<long>(std::floor(s.params().length / step));
  Section out;
  const auto n = static_cast<std::size_t>(nx * ny);
  out.cloud.resize(n);
  out.cls.resize(n);
  out.distress.resize(n);
  tbb::parallel_for(0L, ny, [&](long r) {
    for (long c = 0; c < nx; ++c) {
      const auto i = static_cast<std::size_t>(r * nx + c);
      const double x = (static_cast<double>(c) + 0.5) * step, y = (static_cast<double>(r) + 0.5) * step;
      const synth::SurfacePoint p = s.sample(x, y);
      out.cloud.x[i] = x;
      out.cloud.y[i] = y;
      out.cloud.z[i] = p.z + sigma * gaussian(seed, i);
      out.cls[i] = p.cls;
      out.distress[i] = p.distress;
    }
  });
  return out;
}

struct Score {
  double precision = 0, recall = 0, f1 = 0;
};

// §3.3.1: per-point precision, recall and F1 of one class.
Score score(const Section& s, const RutSegmentation& r, PointClass truth, DistressClass found) {
  std::size_t tp = 0, fp = 0, fn = 0;
  for (std::size_t i = 0; i < s.cls.size(); ++i) {
    const bool t = s.cls[i] == truth, f = r.pointClass[i] == found;
    tp += t && f, fp += !t && f, fn += t && !f;
  }
  Score out;
  out.precision = tp + fp ? double(tp) / double(tp + fp) : 0.0;
  out.recall = tp + fn ? double(tp) / double(tp + fn) : 0.0;
  out.f1 = tp ? 2.0 * double(tp) / double(2 * tp + fp + fn) : 0.0;
  return out;
}

// The found distress most of whose points belong to true distress `id`, or nullptr.
const Distress* matchOf(const Section& s, const RutSegmentation& r, int id) {
  std::map<int, std::size_t> votes;
  for (std::size_t i = 0; i < s.distress.size(); ++i)
    if (s.distress[i] == id && r.pointDistress[i] != 0) ++votes[r.pointDistress[i]];
  const auto best = std::max_element(votes.begin(), votes.end(),
                                     [](const auto& a, const auto& b) { return a.second < b.second; });
  if (best == votes.end()) return nullptr;
  for (const Distress& d : r.distresses)
    if (d.id == best->first) return &d;
  return nullptr;
}

// A lane of the first paper's smooth scenario, 3.75 m × 0.6 m: both wheel paths rutted with heave
// shoulders, a pothole and a crack placed near them.
synth::SurfaceParams rutLane(std::uint64_t seed) {
  synth::LaneParams lane;
  lane.textureCell = 0.001;
  lane.ranges.heaveChance = 1;
  return synth::laneSurface(lane, seed);
}

// Points on a regular grid of `step` over [0, w] × [0, l], height z(x, y), noise σ = 0.1 mm.
template <class Height>
PointCloud gridCloud(double w, double l, double step, Height&& z, std::uint64_t seed) {
  PointCloud c;
  std::size_t i = 0;
  for (double y = step / 2; y < l; y += step)
    for (double x = step / 2; x < w; x += step, ++i) {
      c.x.push_back(x);
      c.y.push_back(y);
      c.z.push_back(z(x, y) + 0.0001 * gaussian(seed, i));
    }
  return c;
}

std::size_t countClass(const RutSegmentation& r, DistressClass c) {
  return static_cast<std::size_t>(std::count(r.pointClass.begin(), r.pointClass.end(), c));
}

} // namespace

// ---------------------------------------------------------------------------------------------
// Reference surface

// Algorithm 1 oracle: a known plane under 30 % of its points pushed 5–40 mm down (ruts, potholes);
// the consensus and its least-squares refit recover the plane itself.
TEST(RutReference, PlaneUnderThirtyPercentOutliersBelowIsWithinATenthOfAMillimetre) {
  const auto plane = [](double x, double y) { return 0.3 + 0.02 * x - 0.01 * y; };
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> ux(0, 3), uy(0, 2), drop(0.005, 0.04), u(0, 1);
  std::normal_distribution<double> noise(0, 0.0001);
  PointCloud c;
  std::size_t outliers = 0;
  for (int i = 0; i < 60000; ++i) {
    const double x = ux(rng), y = uy(rng);
    const bool out = u(rng) < 0.3;
    outliers += out;
    c.push_back(x, y, plane(x, y) + noise(rng) - (out ? drop(rng) : 0.0));
  }
  const ReferenceSurface ref = fitReferenceSurface(pointsView(c));
  for (const auto& [x, y] : {std::pair{0.0, 0.0}, {3.0, 0.0}, {0.0, 2.0}, {3.0, 2.0}, {1.5, 1.0}})
    EXPECT_NEAR(ref.height(x, y), plane(x, y), 1e-4) << "at " << x << ", " << y;
  EXPECT_NEAR(ref.inlierFraction, 0.7, 0.01);
  EXPECT_NEAR(static_cast<double>(ref.below), static_cast<double>(outliers), 0.01 * 60000);
  EXPECT_LT(ref.residualRms, 0.00015);
  ASSERT_EQ(ref.depth.size(), c.size());
}

// On exact data every model is recovered exactly; with every point an inlier (a wide band), the
// least-squares refit is the closed-form solution of the normal equations over all points.
TEST(RutReference, LeastSquaresRefitOnExactDataIsTheClosedForm) {
  struct Case {
    SurfaceModel model;
    std::vector<double> c; // coefficients in X = x − x̄, Y = y − ȳ, U = X (across = x)
    bool freeCrown;
  };
  const std::vector<Case> cases = {
      {SurfaceModel::Plane, {0.1, -0.02, 0.01}, false},
      {SurfaceModel::Crowned, {0.1, 0.001, 0.01, -0.006}, false},
      {SurfaceModel::CrownLine, {0.1, 0.0005, 0.01, -0.02}, false},
      {SurfaceModel::CrownLine, {0.1, 0.0005, 0.01, -0.02}, true},
      {SurfaceModel::Quadratic, {0.1, -0.02, 0.01, 0.003, -0.002, 0.004}, false},
  };
  const double crownAt = 1.9; // m, x of the crown line
  for (const Case& k : cases) {
    SCOPED_TRACE(std::string(surfaceModelName(k.model)) + (k.freeCrown ? " (crown fitted)" : ""));
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> ux(0, 3.75), uy(0, 1.2);
    std::vector<double> xs(20000), ys(20000);
    for (std::size_t i = 0; i < xs.size(); ++i) xs[i] = ux(rng), ys[i] = uy(rng);
    double mx = 0, my = 0;
    for (std::size_t i = 0; i < xs.size(); ++i) mx += xs[i], my += ys[i];
    mx /= double(xs.size()), my /= double(xs.size());
    const auto phi = [&](double x, double y) {
      const double X = x - mx, Y = y - my;
      switch (k.model) {
      case SurfaceModel::Plane: return std::vector<double>{1, X, Y};
      case SurfaceModel::Crowned: return std::vector<double>{1, X, Y, X * X};
      case SurfaceModel::CrownLine: return std::vector<double>{1, X, Y, std::abs(x - crownAt)};
      case SurfaceModel::Quadratic: return std::vector<double>{1, X, Y, X * X, X * Y, Y * Y};
      case SurfaceModel::Auto: break;
      }
      return std::vector<double>{};
    };
    const auto truth = [&](double x, double y) {
      const auto f = phi(x, y);
      double z = 0;
      for (std::size_t a = 0; a < f.size(); ++a) z += k.c[a] * f[a];
      return z;
    };
    ReferenceParams p;
    p.model = k.model;
    p.scoreSample = 0; // every point: the centre is then exactly (x̄, ȳ)
    p.fitSample = 0;
    if (k.model == SurfaceModel::CrownLine && !k.freeCrown) p.crownAt = crownAt;

    // Exact data.
    PointCloud exact;
    for (std::size_t i = 0; i < xs.size(); ++i) exact.push_back(xs[i], ys[i], truth(xs[i], ys[i]));
    const ReferenceSurface e = fitReferenceSurface(pointsView(exact), p);
    ASSERT_EQ(e.coefficients.size(), static_cast<Eigen::Index>(k.c.size()));
    EXPECT_NEAR(e.centre.x(), mx, 1e-12);
    for (std::size_t a = 0; a < k.c.size(); ++a)
      EXPECT_NEAR(e.coefficients[Eigen::Index(a)], k.c[a], 1e-9) << a;
    if (k.model == SurfaceModel::CrownLine) {
      EXPECT_NEAR(e.crownAt, crownAt, 1e-6);
    }
    EXPECT_EQ(e.inliers, exact.size());
    for (const float d : e.depth) ASSERT_LT(std::abs(d), 1e-7f);

    // Noisy data, one least-squares fit over all points, against the normal equations.
    if (k.freeCrown) continue; // the crown line makes the fit nonlinear
    PointCloud noisy;
    std::normal_distribution<double> noise(0, 0.0005);
    for (std::size_t i = 0; i < xs.size(); ++i)
      noisy.push_back(xs[i], ys[i], truth(xs[i], ys[i]) + noise(rng));
    p.distanceThreshold = 1.0; // every point an inlier
    p.refitIterations = 1;
    const ReferenceSurface f = fitReferenceSurface(pointsView(noisy), p);
    const auto m = static_cast<Eigen::Index>(k.c.size());
    Eigen::MatrixXd A(static_cast<Eigen::Index>(xs.size()), m);
    Eigen::VectorXd z(static_cast<Eigen::Index>(xs.size()));
    for (std::size_t i = 0; i < xs.size(); ++i) {
      const auto row = phi(xs[i], ys[i]);
      for (Eigen::Index a = 0; a < m; ++a) A(Eigen::Index(i), a) = row[std::size_t(a)];
      z[Eigen::Index(i)] = noisy.z[i];
    }
    const Eigen::VectorXd closed = (A.transpose() * A).ldlt().solve(A.transpose() * z);
    for (Eigen::Index a = 0; a < m; ++a) EXPECT_NEAR(f.coefficients[a], closed[a], 1e-10) << a;
  }
}

// Auto takes the quadratic where the road bends (a 30 m sag curve, its grade 7 % to 9 %, 37 mm off
// its chord: a plane leaves most of it outside the 3 mm band), and keeps the plane on a cross-sloped
// lane whose two wheel-path ruts a quadratic across the lane could bend into.
TEST(RutReference, AutoTakesTheQuadraticOnAVerticalCurveAndThePlaneBesideRuts) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, 0.002);
  std::uniform_real_distribution<double> ux(0, 7), uy(0, 30);
  PointCloud curve;
  const auto road = [](double, double y) { return 0.07 * y + 0.02 / (2 * 30) * y * y; };
  for (int i = 0; i < 200000; ++i) {
    const double x = ux(rng), y = uy(rng);
    const double r2 = (x - 3) * (x - 3) + (y - 12) * (y - 12); // a pothole 0.6 m across, 50 mm deep
    curve.push_back(x, y, road(x, y) - (r2 < 0.09 ? 0.05 : 0.0) + noise(rng));
  }
  const ReferenceSurface a = fitReferenceSurface(pointsView(curve));
  EXPECT_EQ(a.model, SurfaceModel::Quadratic);
  ReferenceParams plane;
  plane.model = SurfaceModel::Plane;
  plane.intact.reset();
  EXPECT_LT(fitReferenceSurface(pointsView(curve), plane).inlierFraction, 0.3);
  double worst = 0; // the intact road's depth, away from the pothole
  for (std::size_t i = 0; i < curve.size(); ++i) {
    const double r2 = (curve.x[i] - 3) * (curve.x[i] - 3) + (curve.y[i] - 12) * (curve.y[i] - 12);
    if (r2 > 0.25)
      worst = std::max(worst, std::abs(a.height(curve.x[i], curve.y[i]) - road(curve.x[i], curve.y[i])));
  }
  EXPECT_LT(worst, 0.0015);

  std::uniform_real_distribution<double> lx(0, 3.75), ly(0, 2);
  std::normal_distribution<double> fine(0, 0.0002);
  PointCloud lane;
  for (int i = 0; i < 200000; ++i) {
    const double x = lx(rng), y = ly(rng);
    double rut = 0;
    for (const double c : {0.9, 2.85}) // 20 mm deep, 0.8 m wide bowls
      if (std::abs(x - c) < 0.4) rut = std::max(rut, 0.02 * std::pow(1 - std::pow((x - c) / 0.4, 2), 2));
    lane.push_back(x, y, -0.02 * x - rut + fine(rng));
  }
  const ReferenceSurface l = fitReferenceSurface(pointsView(lane));
  EXPECT_EQ(l.model, SurfaceModel::Plane);
  EXPECT_NEAR(l.height(0.1, 1.0), -0.002, 0.0005);
  EXPECT_NEAR(l.height(1.9, 1.0), -0.038, 0.0005);
}

// A bay in the cloud's border (no point in it, the cloud on three sides: a pothole's dark floor
// where it meets the frame's edge) narrower than twice DepthRasterParams::borderClosing is a hole in
// the cloud; a wider one, and the raster's margin beyond the border, are outside it.
TEST(DepthRaster, NarrowBayInTheBorderIsAHoleAWideOneOutside) {
  PointCloud c;
  for (double x = 0.0005; x < 1.2; x += 0.001)
    for (double y = 0.0005; y < 0.6; y += 0.001) {
      const bool narrow = x > 0.2 && x < 0.35 && y > 0.45; // 0.15 m wide, 0.15 m deep, at the top edge
      const bool wide = x > 0.6 && x < 1.0 && y > 0.45;    // 0.4 m wide
      if (!narrow && !wide) c.push_back(x, y, 0.0);
    }
  const std::vector<float> depth(c.size(), 0.0f);
  const DepthRaster R =
      depthRaster(pointsView(c), depth, {}, {.cell = 0.005, .filterRadius = 0, .along = std::nullopt});
  const auto exteriorAt = [&](double x, double y) { return R.exterior[R.cellAt(x, y)] != 0; };
  EXPECT_FALSE(exteriorAt(0.275, 0.55)); // the narrow bay: a hole
  EXPECT_TRUE(R.empty[R.cellAt(0.275, 0.55)]);
  EXPECT_TRUE(exteriorAt(0.8, 0.55));  // the wide one: outside
  EXPECT_FALSE(exteriorAt(0.5, 0.55)); // the cloud itself
  const DepthRaster plain =
      depthRaster(pointsView(c), depth, {},
                  {.cell = 0.005, .filterRadius = 0, .along = std::nullopt, .borderClosing = 0});
  EXPECT_TRUE(plain.exterior[plain.cellAt(0.275, 0.55)]); // without the closing, only enclosed holes
}

// §2.3.1: a point is a candidate where its cell's filtered depth passes the candidate depth or its
// cell's plain mean the strong depth; a point without a cell (off the road) never is. Against a
// brute force over every point of a raster made by hand, with empty (NaN) cells among its cells.
TEST(RutCandidates, DepthRuleMatchesABruteForceOverEveryPoint) {
  pave::DepthRaster R;
  R.cols = 20, R.rows = 10;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> depth(-0.004f, 0.012f);
  for (std::size_t k = 0; k < 200; ++k) {
    R.mean.push_back(depth(rng));
    R.filtered.push_back(k % 17 == 0 ? std::numeric_limits<float>::quiet_NaN() : depth(rng));
  }
  for (std::size_t t = 0; t < 30000; ++t)
    R.cellOf.push_back(t % 11 == 0 ? pave::DepthRaster::kNoCell : static_cast<std::uint32_t>(rng() % 200));
  const double candidate = 0.003, strong = 0.008;
  const std::vector<std::uint8_t> is = pave::depthCandidates(R, candidate, strong);
  ASSERT_EQ(is.size(), R.cellOf.size());
  std::size_t count = 0;
  for (std::size_t i = 0; i < is.size(); ++i) {
    const std::uint32_t k = R.cellOf[i];
    const bool expected =
        k != pave::DepthRaster::kNoCell && (R.filtered[k] > candidate || R.mean[k] > strong);
    EXPECT_EQ(is[i] != 0, expected) << "point " << i;
    count += expected;
  }
  EXPECT_GT(count, 0u);
  EXPECT_LT(count, is.size() - is.size() / 11);
}

TEST(RutReference, BadInputIsAnError) {
  PointCloud two;
  two.push_back(0, 0, 0);
  two.push_back(1, 0, 0);
  EXPECT_THROW(fitReferenceSurface(pointsView(two)), Error);
  PointCloud line; // collinear in xy: no plane is a height function of x and y
  for (int i = 0; i < 100; ++i) line.push_back(0.01 * i, 0.02 * i, 0.001 * i);
  EXPECT_THROW(fitReferenceSurface(pointsView(line)), Error);
  PointCloud flat = gridCloud(
      0.5, 0.5, 0.01, [](double, double) { return 0.0; }, 1);
  flat.z[17] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(fitReferenceSurface(pointsView(flat)), Error);
  flat.z[17] = 0;
  ReferenceParams bad;
  bad.distanceThreshold = 0;
  EXPECT_THROW(fitReferenceSurface(pointsView(flat), bad), Error);
  RutParams badCell;
  badCell.cell = -1;
  EXPECT_THROW(segmentRuts(flat, badCell), Error);
  // Intact pavement is a valid result with nothing in it.
  const RutSegmentation none = segmentRuts(flat);
  EXPECT_EQ(none.candidates, 0u);
  EXPECT_TRUE(none.distresses.empty());
  EXPECT_EQ(countClass(none, DistressClass::Intact), flat.size());
}

// ---------------------------------------------------------------------------------------------
// Measurements of shapes of known size

// A box-shaped trench (a rut of constant depth), a cylindrical pothole and a straight crack, cut
// into a 2 % cross-sloped plane: class, area, volume, depth, length, width and perimeter as drawn,
// to within the footprint raster's cell.
TEST(RutMeasure, BoxTrenchCylinderAndStraightCrackMeasureAsDrawn) {
  const Eigen::Vector2d potholeCentre(0.5, 0.8), crackFrom(1.55, 0.3), crackTo(1.75, 1.3);
  const double trenchDepth = 0.01, potholeRadius = 0.15, potholeDepth = 0.025, crackHalfWidth = 0.006;
  const auto depression = [&](double x, double y) {
    if (x >= 1.0 && x <= 1.3 && y >= 0.2 && y <= 1.4) return trenchDepth;
    if ((Eigen::Vector2d(x, y) - potholeCentre).norm() <= potholeRadius) return potholeDepth;
    const Eigen::Vector2d d = crackTo - crackFrom, q = Eigen::Vector2d(x, y) - crackFrom;
    const double t = std::clamp(q.dot(d) / d.squaredNorm(), 0.0, 1.0);
    if ((q - t * d).norm() <= crackHalfWidth) return 0.006;
    return 0.0;
  };
  const PointCloud cloud = gridCloud(
      2.0, 1.6, 0.002, [&](double x, double y) { return -0.02 * x + 0.005 * y - depression(x, y); }, 2);
  const RutSegmentation r = segmentRuts(cloud);
  ASSERT_EQ(r.distresses.size(), 3u);
  const double cell = RutParams{}.cell;
  std::map<DistressClass, const Distress*> byClass;
  for (const Distress& d : r.distresses) byClass[d.cls] = &d;
  ASSERT_EQ(byClass.size(), 3u) << "one rut, one pothole, one crack";

  const Distress& rut = *byClass.at(DistressClass::Rut);
  EXPECT_NEAR(rut.length, 1.2, 2 * cell);
  EXPECT_NEAR(rut.width, 0.3, 2 * cell);
  EXPECT_NEAR(rut.area, 0.36, 3.0 * cell); // perimeter · cell: one cell either side of the outline
  EXPECT_NEAR(rut.perimeter, 3.0, 0.03 * 3.0);
  EXPECT_NEAR(rut.volume, 0.36 * trenchDepth, 0.02 * 0.36 * trenchDepth);
  EXPECT_NEAR(rut.maxDepth, trenchDepth, 0.0003);
  EXPECT_NEAR(rut.centroid.x(), 1.15, cell);
  EXPECT_NEAR(rut.centroid.y(), 0.8, cell);
  EXPECT_NEAR(rut.axis.y(), 1.0, 1e-12); // the lane frame's y

  const Distress& hole = *byClass.at(DistressClass::Pothole);
  const double discArea = std::numbers::pi * potholeRadius * potholeRadius;
  EXPECT_NEAR(hole.diameter, 2 * potholeRadius, 2 * cell);
  EXPECT_NEAR(hole.width, 2 * potholeRadius, 2 * cell);
  EXPECT_NEAR(hole.area, discArea, 2 * std::numbers::pi * potholeRadius * cell);
  EXPECT_NEAR(hole.perimeter, 2 * std::numbers::pi * potholeRadius,
              0.05 * 2 * std::numbers::pi * potholeRadius);
  EXPECT_NEAR(hole.volume, discArea * potholeDepth, 0.02 * discArea * potholeDepth);
  EXPECT_NEAR(hole.maxDepth, potholeDepth, 0.0003);
  EXPECT_NEAR(hole.centroid.x(), potholeCentre.x(), cell);
  EXPECT_NEAR(hole.centroid.y(), potholeCentre.y(), cell);
  EXPECT_LT(hole.elongation, 1.1);

  const Distress& crack = *byClass.at(DistressClass::Crack);
  const double crackLength = (crackTo - crackFrom).norm();
  EXPECT_NEAR(crack.length, crackLength, 0.1 * crackLength);
  EXPECT_NEAR(crack.width, 2 * crackHalfWidth, cell);
  EXPECT_NEAR(crack.maxDepth, 0.006, 0.001);

  // The outline: counter-clockwise, around the footprint, its shoelace area that of the footprint.
  for (const Distress& d : r.distresses) {
    ASSERT_GE(d.polygon.size(), 4u);
    double area = 0;
    for (std::size_t i = 0; i < d.polygon.size(); ++i) {
      const Eigen::Vector2d &a = d.polygon[i], &b = d.polygon[(i + 1) % d.polygon.size()];
      area += (a.x() * b.y() - b.x() * a.y()) / 2;
    }
    EXPECT_NEAR(area, d.area, 0.1 * d.area) << distressClassName(d.cls);
  }
  // Labels: every point of a distress, and only those, carry its id and class.
  for (const Distress& d : r.distresses) {
    std::size_t labelled = 0;
    for (std::size_t i = 0; i < cloud.size(); ++i)
      if (r.pointDistress[i] == d.id) {
        ++labelled;
        ASSERT_EQ(r.pointClass[i], d.cls);
      }
    EXPECT_EQ(labelled, d.points);
  }
}

// Points as far apart as the depth cells (a UAV cloud at 5 mm): rows of cells fall between the
// points, and the footprint is bridged over them rather than broken into cell-sized rings.
TEST(RutMeasure, PotholeSampledAtTheCellSpacingHasOneOutlineAroundIt) {
  const Eigen::Vector2d centre(0.5, 0.5);
  const double radius = 0.15, depth = 0.025;
  const PointCloud cloud = gridCloud(
      1.0, 1.0, RutParams{}.cell,
      [&](double x, double y) { return (Eigen::Vector2d(x, y) - centre).norm() <= radius ? -depth : 0.0; },
      4);
  const RutSegmentation r = segmentRuts(cloud);
  ASSERT_EQ(r.distresses.size(), 1u);
  const Distress& hole = r.distresses[0];
  EXPECT_EQ(hole.cls, DistressClass::Pothole);
  const double disc = std::numbers::pi * radius * radius, rim = 2 * std::numbers::pi * radius;
  EXPECT_NEAR(hole.area, disc, 0.1 * disc);
  EXPECT_NEAR(hole.perimeter, rim, 0.08 * rim);
  EXPECT_NEAR(hole.volume, disc * depth, 0.1 * disc * depth);
  EXPECT_NEAR(hole.meanDepth, depth, 0.1 * depth);
  // The polygon winds once around the centre (point in polygon by crossings).
  bool inside = false;
  for (std::size_t i = 0, j = hole.polygon.size() - 1; i < hole.polygon.size(); j = i++) {
    const Eigen::Vector2d &a = hole.polygon[i], &b = hole.polygon[j];
    if ((a.y() > centre.y()) != (b.y() > centre.y()) &&
        centre.x() < (b.x() - a.x()) * (centre.y() - a.y()) / (b.y() - a.y()) + a.x())
      inside = !inside;
  }
  EXPECT_TRUE(inside);
}

// ---------------------------------------------------------------------------------------------
// Synthetic lanes

// §3.3: ruts with heave shoulders, and a pothole and a crack beside them: the rut points found are
// the true ones (F1 ≥ 0.95; the paper reports 0.905 on field data), each rut's max depth is within
// 1 mm of the truth, and the pothole is a pothole.
TEST(RutSegment, RutsWithHeaveBesidePotholeAndCrackMatchTheTruth) {
  for (const std::uint64_t seed : {2u, 5u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const synth::Surface surface = synth::makeSurface(rutLane(seed));
    ASSERT_EQ(surface.params().ruts.size(), 2u);
    for (const auto& rut : surface.params().ruts) ASSERT_GT(rut.heave, 0);
    ASSERT_EQ(surface.params().potholes.size(), 1u);
    ASSERT_EQ(surface.params().cracks.size(), 1u);
    const Section s = sampleSurface(surface, 0.002, 0.0001, seed);
    const std::vector<synth::DistressTruth> truth = synth::measureDistresses(surface);
    const RutSegmentation r = segmentRuts(s.cloud);

    const Score ruts = score(s, r, PointClass::Rut, DistressClass::Rut);
    EXPECT_GE(ruts.f1, 0.95) << "precision " << ruts.precision << ", recall " << ruts.recall;
    EXPECT_GE(ruts.precision, 0.95);
    EXPECT_GE(ruts.recall, 0.95);
    std::size_t foundRuts = 0;
    for (const Distress& d : r.distresses) foundRuts += d.cls == DistressClass::Rut;
    EXPECT_EQ(foundRuts, 2u);

    for (const synth::DistressTruth& t : truth) {
      const Distress* d = matchOf(s, r, t.id);
      if (t.cls == PointClass::Crack) continue; // narrow cracks are found or not: not this test's subject
      ASSERT_NE(d, nullptr) << synth::className(t.cls) << " " << t.id;
      SCOPED_TRACE(std::string(synth::className(t.cls)) + " " + std::to_string(t.id));
      EXPECT_EQ(static_cast<int>(d->cls), static_cast<int>(t.cls));
      EXPECT_NEAR(d->maxDepth, t.maxDepth, 0.001);
      EXPECT_NEAR(d->meanDepth, t.meanDepth, 0.001);
      EXPECT_NEAR(d->area, t.area, 0.03 * t.area);
      EXPECT_NEAR(d->volume, t.volume, 0.03 * t.volume);
      EXPECT_NEAR(d->width, t.width, 0.01);
      EXPECT_NEAR(d->length, t.length, 0.01);
    }
    // No rut label on the pothole.
    const Score hole = score(s, r, PointClass::Pothole, DistressClass::Pothole);
    EXPECT_GE(hole.f1, 0.95);
    for (std::size_t i = 0; i < s.cls.size(); ++i)
      if (s.cls[i] == PointClass::Pothole) {
        ASSERT_NE(r.pointClass[i], DistressClass::Rut);
      }
  }
}

// Intact lanes (flat, cross-sloped with a grade, crowned) give no rut, whatever their slope, when
// the reference model fits them.
TEST(RutSegment, NoRutOnIntactFlatCrossSlopedOrCrownedPavement) {
  struct Case {
    const char* name;
    double crossSlope, grade;
    bool crown;
    SurfaceModel model;
    synth::TexturePreset texture;
  };
  for (const Case& k :
       {Case{"flat", 0.0, 0.0, false, SurfaceModel::Plane, synth::TexturePreset::Smooth},
        Case{"cross-sloped", 0.02, 0.01, false, SurfaceModel::Plane, synth::TexturePreset::Dense},
        Case{"crowned", 0.02, 0.01, true, SurfaceModel::CrownLine, synth::TexturePreset::Smooth}}) {
    SCOPED_TRACE(k.name);
    synth::LaneParams lane;
    lane.textureCell = 0.001;
    lane.ruts = lane.potholes = lane.cracks = 0;
    lane.crossSlope = k.crossSlope;
    lane.grade = k.grade;
    lane.texture = k.texture;
    synth::SurfaceParams sp = synth::laneSurface(lane, 11);
    sp.crown = k.crown;
    const Section s = sampleSurface(synth::makeSurface(sp), 0.003, 0.0001, 11);
    RutParams p;
    p.reference.model = k.model;
    const RutSegmentation r = segmentRuts(s.cloud, p);
    EXPECT_EQ(countClass(r, DistressClass::Rut), 0u);
    EXPECT_TRUE(r.distresses.empty())
        << r.distresses.size() << " distresses, the first a " << distressClassName(r.distresses.front().cls);
    EXPECT_GT(r.reference.inlierFraction, 0.9);
    if (k.crown) {
      EXPECT_NEAR(r.reference.crownAt, sp.width / 2, 0.002);
    }
  }
}

// A pothole as long as a short rut (0.6 m) but as wide as it is long is a pothole.
TEST(RutSegment, WidePotholeIsAPotholeNotARut) {
  synth::SurfaceParams sp;
  sp.width = 2.0;
  sp.length = 1.2;
  sp.texture = synth::texturePreset(synth::TexturePreset::Smooth, 0.001);
  synth::Pothole h;
  h.id = 1;
  h.centre = {1.0, 0.6};
  h.diameter = 0.6;
  h.depth = 0.03;
  h.lobes = {0.08, 0.05, 0.0, 0.0};
  sp.potholes.push_back(h);
  const synth::Surface surface = synth::makeSurface(sp);
  const Section s = sampleSurface(surface, 0.003, 0.0001, 4);
  const auto truth = synth::measureDistresses(surface);
  const RutSegmentation r = segmentRuts(s.cloud);
  ASSERT_EQ(r.distresses.size(), 1u);
  const Distress& d = r.distresses.front();
  EXPECT_EQ(d.cls, DistressClass::Pothole);
  EXPECT_GE(d.extentAlong, RutParams{}.measure.rut.minLength); // long enough to be a rut, were it not round
  EXPECT_NEAR(d.diameter, truth.front().diameter, 0.01);
  EXPECT_NEAR(d.maxDepth, truth.front().maxDepth, 0.001);
  EXPECT_EQ(countClass(r, DistressClass::Rut), 0u);
  EXPECT_GE(score(s, r, PointClass::Pothole, DistressClass::Pothole).f1, 0.95);
}

// The same seed gives the same segmentation on one thread and on all of them.
TEST(RutSegment, SameResultOnAnyThreadCount) {
  const Section s = sampleSurface(synth::makeSurface(rutLane(6)), 0.003, 0.0001, 6);
  const RutSegmentation all = segmentRuts(s.cloud);
  RutSegmentation one;
  {
    tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
    one = segmentRuts(s.cloud);
  }
  ASSERT_EQ(one.reference.coefficients.size(), all.reference.coefficients.size());
  for (Eigen::Index a = 0; a < all.reference.coefficients.size(); ++a)
    EXPECT_EQ(one.reference.coefficients[a], all.reference.coefficients[a]);
  EXPECT_EQ(one.reference.depth, all.reference.depth);
  EXPECT_EQ(one.dbscan.eps, all.dbscan.eps);
  EXPECT_EQ(one.dbscan.minPts, all.dbscan.minPts);
  EXPECT_EQ(one.pointClass, all.pointClass);
  EXPECT_EQ(one.pointDistress, all.pointDistress);
  ASSERT_EQ(one.distresses.size(), all.distresses.size());
  for (std::size_t k = 0; k < all.distresses.size(); ++k) {
    EXPECT_EQ(one.distresses[k].area, all.distresses[k].area);
    EXPECT_EQ(one.distresses[k].volume, all.distresses[k].volume);
    EXPECT_EQ(one.distresses[k].polygon, all.distresses[k].polygon);
  }
  // Given DBSCAN parameters are used as they are, without a search.
  RutParams given;
  given.dbscan = DbscanParams{0.01, 10};
  const RutSegmentation fixed = segmentRuts(s.cloud, given);
  EXPECT_EQ(fixed.dbscan.eps, 0.01);
  EXPECT_EQ(fixed.dbscan.minPts, 10);
  EXPECT_TRUE(fixed.dbscanChoice.table.empty());
  EXPECT_TRUE(std::isnan(fixed.silhouette));
  EXPECT_GE(score(s, fixed, PointClass::Rut, DistressClass::Rut).f1, 0.95);
}

namespace {

// The footprint's cells of a cluster's points, and the cells within r of them, against a brute force
// over every cell: clusters dense and sparse (a diagonal line, whose box is mostly empty), at the
// raster's edges.
TEST(DistressCells, CellsOfAndDilatedMatchABruteForce) {
  pave::DepthRaster R;
  R.cols = 37, R.rows = 23;
  std::mt19937 rng(5);
  for (int trial = 0; trial < 40; ++trial) {
    std::vector<std::uint32_t> members;
    R.cellOf.clear();
    const int n = 1 + static_cast<int>(rng() % 300);
    for (int t = 0; t < n; ++t) {
      std::int64_t i, j;
      if (trial % 3 == 0) { // a diagonal line
        i = t % R.cols, j = (t * 7 / 11) % R.rows;
      } else { // a blob, clipped at the raster's edges
        i = std::clamp<std::int64_t>(trial + static_cast<std::int64_t>(rng() % 13) - 6, 0, R.cols - 1);
        j = std::clamp<std::int64_t>(static_cast<std::int64_t>(rng() % 9) - 2, 0, R.rows - 1);
      }
      R.cellOf.push_back(static_cast<std::uint32_t>(R.index(i, j)));
      members.push_back(static_cast<std::uint32_t>(t));
    }
    const std::set<std::uint32_t> distinct(R.cellOf.begin(), R.cellOf.end());
    const std::vector<std::uint32_t> own = pave::detail::cellsOf(R, members);
    ASSERT_EQ(own, std::vector<std::uint32_t>(distinct.begin(), distinct.end())) << "trial " << trial;
    for (const int r : {0, 1, 2, 3}) {
      std::vector<std::uint32_t> expected;
      for (std::int64_t j = 0; j < R.rows; ++j)
        for (std::int64_t i = 0; i < R.cols; ++i)
          if (std::any_of(own.begin(), own.end(), [&](std::uint32_t k) {
                return std::max(std::abs(static_cast<std::int64_t>(k % R.cols) - i),
                                std::abs(static_cast<std::int64_t>(k / R.cols) - j)) <= r;
              }))
            expected.push_back(static_cast<std::uint32_t>(R.index(i, j)));
      EXPECT_EQ(pave::detail::dilated(R, own, r), expected) << "trial " << trial << ", r " << r;
    }
  }
}

// The contour samples leave out the cells deep inside a footprint; the alpha shape's outer rings
// must stay those of every sample (the brute force below), also where the footprint has an island
// of shallower cells with a deep spot in it (a ring of its own inside the island's hole).
TEST(DistressOutline, SkippedInteriorLeavesTheOuterRingsOfEverySample) {
  pave::DepthRaster R;
  R.cols = 64, R.rows = 44, R.cell = 0.005;
  const double level = 0.010;
  for (const bool island : {false, true}) {
    R.filtered.assign(R.cols * R.rows, 0.0f);
    R.mean = R.filtered;
    const auto box = [&](std::int64_t i0, std::int64_t i1, std::int64_t j0, std::int64_t j1, float depth) {
      for (std::int64_t j = j0; j <= j1; ++j)
        for (std::int64_t i = i0; i <= i1; ++i) R.filtered[R.index(i, j)] = R.mean[R.index(i, j)] = depth;
    };
    box(8, 52, 4, 36, 0.020f);
    box(52, 60, 18, 24, 0.015f); // a tongue to the raster's edge
    if (island) {
      box(24, 36, 14, 26, 0.002f);
      box(29, 31, 19, 21, 0.030f);
    }
    std::vector<std::uint32_t> own;
    for (std::size_t k = 0; k < R.filtered.size(); ++k)
      if (R.filtered[k] >= level) own.push_back(static_cast<std::uint32_t>(k));
    pave::DistressScene scene;
    scene.raster = &R;
    scene.strongDepth = 1.0;
    constexpr int kSub = 4;
    const std::vector<Eigen::Vector2d> skipped = pave::detail::contourSamples(scene, own, level, kSub);
    std::vector<Eigen::Vector2d> every;
    const auto field = [&](std::int64_t i, std::int64_t j) {
      return i < 0 || j < 0 || i >= R.cols || j >= R.rows ? 0.0
                                                          : static_cast<double>(R.filtered[R.index(i, j)]);
    };
    for (const std::uint32_t k : pave::detail::dilated(R, own, 1))
      for (int sj = 0; sj < kSub; ++sj)
        for (int si = 0; si < kSub; ++si) {
          const double fa = static_cast<double>(k % R.cols) - 0.5 + (si + 0.5) / kSub;
          const double fb = static_cast<double>(k / R.cols) - 0.5 + (sj + 0.5) / kSub;
          const auto ia = static_cast<std::int64_t>(std::floor(fa)),
                     ib = static_cast<std::int64_t>(std::floor(fb));
          const double u = fa - static_cast<double>(ia), v = fb - static_cast<double>(ib);
          const double z = (1 - u) * (1 - v) * field(ia, ib) + u * (1 - v) * field(ia + 1, ib) +
                           (1 - u) * v * field(ia, ib + 1) + u * v * field(ia + 1, ib + 1);
          if (z >= level) every.emplace_back((fa + 0.5) * R.cell, (fb + 0.5) * R.cell);
        }
    if (!island) {
      EXPECT_LT(skipped.size(), every.size() / 2) << "the interior was not left out";
    }
    const double step = R.cell / kSub;
    const auto a = pave::alphaShape(skipped, {.alpha = step, .cell = step / 2});
    const auto b = pave::alphaShape(every, {.alpha = step, .cell = step / 2});
    ASSERT_EQ(a.size(), b.size()) << "island " << island;
    EXPECT_EQ(b.size(), island ? 2u : 1u);
    for (std::size_t r = 0; r < a.size(); ++r) {
      ASSERT_EQ(a[r].size(), b[r].size()) << "island " << island << ", ring " << r;
      for (std::size_t q = 0; q < a[r].size(); ++q) EXPECT_LT((a[r][q] - b[r][q]).norm(), 1e-12);
    }
  }
}

} // namespace
