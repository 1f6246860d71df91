#include "pave/measure.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

namespace {

using pave::Severity;
using pave::StationRange;
using pave::TransverseProfile;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The quartic rut of the closed-form tests: depth D at c, width w, flat ground beside.
double rut(double u, double c, double w, double D) {
  const double t = 2 * (u - c) / w;
  return std::abs(t) < 1 ? -D * (1 - t * t) * (1 - t * t) : 0.0;
}

TransverseProfile profileOf(double from, double to, double step, const std::function<double(double)>& f) {
  TransverseProfile p;
  for (long j = 0; j <= std::lround((to - from) / step); ++j) {
    p.u.push_back(from + static_cast<double>(j) * step);
    p.z.push_back(f(p.u.back()));
  }
  return p;
}

// The samples of a profile, missing ones dropped.
struct Samples {
  std::vector<double> u, z;
  explicit Samples(const TransverseProfile& p) {
    for (std::size_t i = 0; i < p.u.size(); ++i)
      if (!std::isnan(p.z[i])) u.push_back(p.u[i]), z.push_back(p.z[i]);
  }
  double chord(std::size_t i, std::size_t j, std::size_t k) const {
    return z[i] + (z[j] - z[i]) * (u[k] - u[i]) / (u[j] - u[i]);
  }
  std::size_t at(double station) const {
    return static_cast<std::size_t>(std::find(u.begin(), u.end(), station) - u.begin());
  }
  StationRange half(bool left) const {
    const double mid = 0.5 * (u.front() + u.back());
    return left ? StationRange{u.front(), mid} : StationRange{mid, u.back()};
  }
};

// The straightedge by its definition, in O(n³): it rests on samples i < j at most L apart, with no
// gap wider than maxGap and no sample above it between them; the depth is the largest drop from it
// to a sample between them in the path (0 for a path holding a sample, NaN for one holding none).
double bruteStraightedge(const Samples& s, double L, double maxGap, StationRange path) {
  const std::size_t n = s.u.size();
  const auto inside = [&](double u) { return u >= path.begin && u <= path.end; };
  const auto inPath = [&](std::size_t k) { return inside(s.u[k]); };
  // Not `best = kNaN; for (k) if (inPath(k)) best = 0;`: GCC 12 at -O3 vectorises that as a
  // constant conditional reduction finished by minpd, which drops a hit in an odd lane against the
  // NaN start and returns NaN (wrong code; the same loop is right at -O2 and with -fno-tree-vectorize).
  double best = std::any_of(s.u.begin(), s.u.end(), inside) ? 0 : kNaN;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n && s.u[j] - s.u[i] <= L; ++j) {
      bool rests = s.u[i + 1] - s.u[i] <= maxGap;
      for (std::size_t m = i + 1; m < j && rests; ++m)
        rests = s.z[m] <= s.chord(i, j, m) && s.u[m + 1] - s.u[m] <= maxGap;
      if (!rests) continue;
      for (std::size_t k = i + 1; k < j; ++k)
        if (inPath(k)) best = std::max(best, s.chord(i, j, k) - s.z[k]);
    }
  return best;
}

// The wire by its definition: the least concave function over the samples, at each sample the
// highest chord over it.
double bruteWire(const Samples& s, StationRange path) {
  double best = kNaN;
  for (std::size_t k = 0; k < s.u.size(); ++k) {
    if (s.u[k] < path.begin || s.u[k] > path.end) continue;
    double wire = s.z[k];
    for (std::size_t i = 0; i <= k; ++i)
      for (std::size_t j = k; j < s.u.size(); ++j)
        if (i < j) wire = std::max(wire, s.chord(i, j, k));
    best = std::isnan(best) ? wire - s.z[k] : std::max(best, wire - s.z[k]);
  }
  return best;
}

// The straightedge reported rests on two samples at most L apart with none above it between them,
// and its drop to the deepest sample is the depth.
void expectRests(const Samples& s, const pave::RutDepth& r, double L) {
  if (r.depth == 0) return;
  const std::size_t i = s.at(r.supportLeft), j = s.at(r.supportRight), k = s.at(r.station);
  ASSERT_LT(j, s.u.size());
  ASSERT_LT(k, s.u.size());
  ASSERT_TRUE(i < k && k < j);
  EXPECT_LE(s.u[j] - s.u[i], L);
  EXPECT_NEAR(s.chord(i, j, k) - s.z[k], r.depth, 1e-12);
  for (std::size_t m = i + 1; m < j; ++m) EXPECT_LE(s.z[m], s.chord(i, j, m) + 1e-12);
}

TEST(Profile, StraightedgeAndWireMatchTheirDefinitionsOnRandomProfiles) {
  std::mt19937_64 rng(20240605);
  std::uniform_real_distribution<double> unit(0, 1);
  for (int trial = 0; trial < 400; ++trial) {
    TransverseProfile p;
    double u = 0, walk = 0;
    const int kind = trial % 3;
    for (int j = 0; j < 60; ++j) {
      u += 0.01 + 0.05 * unit(rng);
      walk += 0.004 * (unit(rng) - 0.5);
      const double noise = 0.002 * (unit(rng) - 0.5);
      p.u.push_back(u);
      p.z.push_back(kind == 0   ? 5 * noise
                    : kind == 1 ? walk
                                : rut(u, 0.8, 0.6, 0.02) + rut(u, 1.5, 0.5, 0.01) + noise);
      if (unit(rng) < 0.1) p.z.back() = kNaN;
    }
    pave::RutDepthParams params;
    params.straightedge = 0.15 + 2.2 * unit(rng);
    params.maxGap = trial % 2 ? std::numeric_limits<double>::infinity() : 0.03 + 0.12 * unit(rng);
    const Samples s(p);
    StationRange left = s.half(true), right = s.half(false);
    if (trial % 4 == 3) {
      left = {0.3 + unit(rng), 1.6};
      right = {2.0, 2.0 + unit(rng)};
      params.left = left, params.right = right;
    }
    const pave::WheelPathRuts se = pave::straightedgeRuts(p, params);
    const pave::Wire wire = pave::wireRuts(p, params);
    SCOPED_TRACE("trial " + std::to_string(trial));
    for (const auto& [got, path] : {std::pair{se.left, left}, std::pair{se.right, right}}) {
      const double want = bruteStraightedge(s, params.straightedge, params.maxGap, path);
      if (std::isnan(want)) {
        EXPECT_FALSE(got.measured());
        continue;
      }
      EXPECT_NEAR(got.depth, want, 1e-12);
      expectRests(s, got, params.straightedge);
    }
    for (const auto& [got, path] : {std::pair{wire.ruts.left, left}, std::pair{wire.ruts.right, right}}) {
      const double want = bruteWire(s, path);
      if (std::isnan(want))
        EXPECT_FALSE(got.measured());
      else
        EXPECT_NEAR(got.depth, want, 1e-12);
    }
  }
}

TEST(Profile, RutOnFlatGroundMeasuresItsDepthWhenTheStraightedgeSpansIt) {
  const TransverseProfile p =
      profileOf(0, 3.6, 0.001, [](double u) { return rut(u, 0.9, 0.8, 0.020) + rut(u, 2.7, 0.6, 0.012); });
  const pave::WheelPathRuts se = pave::straightedgeRuts(p);
  const pave::WheelPathRuts wire = pave::wireRuts(p).ruts;
  for (const pave::WheelPathRuts& r : {se, wire}) {
    EXPECT_NEAR(r.left.depth, 0.020, 1e-9);
    EXPECT_NEAR(r.left.station, 0.9, 1e-9);
    EXPECT_LE(r.left.supportLeft, 0.5 + 1e-9);
    EXPECT_GE(r.left.supportRight, 1.3 - 1e-9);
    EXPECT_NEAR(r.right.depth, 0.012, 1e-9);
    EXPECT_NEAR(r.right.station, 2.7, 1e-9);
  }
  EXPECT_LE(se.left.supportRight - se.left.supportLeft, 1.8);
  // A straightedge shorter than the rut is wide cannot reach the ground on both sides.
  pave::RutDepthParams shortEdge;
  shortEdge.straightedge = 0.4;
  EXPECT_LT(pave::straightedgeRuts(p, shortEdge).left.depth, 0.019);
}

TEST(Profile, HeavedShouldersAddTheirHeightToTheDepth) {
  const double c = 1.0, w = 0.6, D = 0.015, H = 0.005, ws = 0.3;
  const TransverseProfile p = profileOf(0, 2, 0.001, [&](double u) {
    return rut(u, c, w, D) - rut(u, c - (w + ws) / 2, ws, H) - rut(u, c + (w + ws) / 2, ws, H);
  });
  pave::RutDepthParams params;
  params.left = StationRange{0, 2};
  EXPECT_NEAR(pave::straightedgeRuts(p, params).left.depth, D + H, 1e-9);
  EXPECT_NEAR(pave::wireRuts(p, params).ruts.left.depth, D + H, 1e-9);
  params.straightedge = 0.5; // shorter than the 0.9 m between the shoulders' crests
  EXPECT_LT(pave::straightedgeRuts(p, params).left.depth, D + H - 0.001);
}

TEST(Profile, CrownedAndCrossSlopedIntactProfilesHaveNoRut) {
  const double a = 0.02 / 3.6; // a parabolic crown falling at 2 % at the edges, ±1.8 m
  for (const auto& f : std::vector<std::function<double(double)>>{
           [&](double u) { return -a * u * u; }, [](double u) { return 0.02 * u; },
           [&](double u) { return -a * u * u + 0.02 * u; }}) {
    const TransverseProfile p = profileOf(-1.8, 1.8, 0.001, f);
    const pave::WheelPathRuts se = pave::straightedgeRuts(p), wire = pave::wireRuts(p).ruts;
    for (double depth : {se.left.depth, se.right.depth, wire.left.depth, wire.right.depth})
      EXPECT_NEAR(depth, 0.0, 1e-12);
  }
}

TEST(Profile, DishedProfileSagsByTheChordSag) {
  const double a = 0.01, L = 1.8; // z = a u² sags a L²/4 under any chord of length L
  const TransverseProfile p = profileOf(-2, 2, 0.001, [&](double u) { return a * u * u; });
  pave::RutDepthParams params;
  params.straightedge = L + 1e-9; // so that the 1800-step chord, rounded, is within reach
  const pave::WheelPathRuts se = pave::straightedgeRuts(p, params);
  for (const pave::RutDepth& r : {se.left, se.right}) {
    EXPECT_NEAR(r.depth, a * L * L / 4, 1e-9);
    EXPECT_NEAR(r.supportRight - r.supportLeft, L, 1e-9);
    EXPECT_NEAR(r.station, 0.5 * (r.supportLeft + r.supportRight), 1e-9);
  }
  const pave::Wire wire = pave::wireRuts(p);
  EXPECT_NEAR(wire.ruts.left.depth, a * 4, 1e-9); // the wire is the chord from −2 to 2
  EXPECT_NEAR(wire.ruts.left.station, 0, 1e-9);
  ASSERT_EQ(wire.u.size(), 2u);
  EXPECT_EQ(wire.u.front(), -2);
  EXPECT_EQ(wire.u.back(), 2);
}

TEST(Profile, LongGapSplitsTheStraightedgeButNotTheWire) {
  // A V-shaped valley with its bottom 0.2 m unmeasured: each side alone is straight.
  TransverseProfile p = profileOf(0, 2, 0.005, [](double u) { return 0.05 * std::abs(u - 1); });
  for (std::size_t j = 0; j < p.u.size(); ++j)
    if (std::abs(p.u[j] - 1) < 0.0975) p.z[j] = kNaN; // keeps 0.9 and 1.1
  const pave::WheelPathRuts split = pave::straightedgeRuts(p);
  EXPECT_NEAR(split.left.depth, 0, 1e-12);
  EXPECT_NEAR(split.right.depth, 0, 1e-12);
  pave::RutDepthParams bridging;
  bridging.maxGap = 0.5;
  EXPECT_GT(pave::straightedgeRuts(p, bridging).left.depth, 0.03);
  EXPECT_NEAR(pave::wireRuts(p).ruts.left.depth, 0.045, 1e-9); // from z = 0.05 at the ends to 0.005
}

TEST(Profile, ProfilesAcrossARotatedGridRecoverTheRuts) {
  // A sloped plane with two ruts along a lane turned 30° from +y, on a 5 mm grid with a hole.
  const double angle = std::numbers::pi / 6;
  const Eigen::Vector2d along(-std::sin(angle), std::cos(angle)), across(along.y(), -along.x());
  pave::HeightGrid grid(-1.5, -1.5, 0.005, 600, 600);
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.cols; ++c) {
      const Eigen::Vector2d xy = grid.cellCentre(r, c);
      const double q = xy.dot(across);
      grid.at(r, c) = static_cast<float>(0.01 * xy.x() + 0.02 * xy.y() + rut(q, -0.7, 0.6, 0.015) +
                                         rut(q, 0.7, 0.6, 0.008));
    }
  for (int r = 298; r < 302; ++r)
    for (int c = 298; c < 302; ++c) grid.at(r, c) = std::numeric_limits<float>::quiet_NaN();
  pave::ProfileParams params;
  params.origin = Eigen::Vector2d::Zero();
  params.along = along;
  params.spacing = 0.25;
  pave::RutDepthParams ruts;
  ruts.left = StationRange{-1.2, 0};
  ruts.right = StationRange{0, 1.2};
  for (double band : {0.0, 0.02}) {
    params.band = band;
    const std::vector<TransverseProfile> profiles = pave::transverseProfiles(grid, params);
    const std::vector<pave::ProfileRuts> all = pave::profileRuts(profiles, ruts);
    ASSERT_EQ(all.size(), profiles.size());
    int checked = 0;
    for (const TransverseProfile& p : profiles) {
      EXPECT_NEAR(p.position / 0.25, std::round(p.position / 0.25), 1e-9);
      if (p.u.front() > -1.2 || p.u.back() < 1.2) continue;
      ++checked;
      const pave::WheelPathRuts se = pave::straightedgeRuts(p, ruts);
      const pave::WheelPathRuts wire = pave::wireRuts(p, ruts).ruts;
      const pave::ProfileRuts& both = all[static_cast<std::size_t>(&p - profiles.data())];
      EXPECT_EQ(both.position, p.position);
      EXPECT_EQ(both.straightedge.left.depth, se.left.depth);
      EXPECT_EQ(both.wire.right.depth, wire.right.depth);
      for (const pave::WheelPathRuts& r : {se, wire}) {
        EXPECT_NEAR(r.left.depth, 0.015, 1e-4) << p.position;
        EXPECT_NEAR(r.left.station, -0.7, 0.006);
        EXPECT_NEAR(r.right.depth, 0.008, 1e-4) << p.position;
        EXPECT_NEAR(r.right.station, 0.7, 0.006);
      }
    }
    EXPECT_GE(checked, 3);
  }
}

TEST(Profile, DefaultFrameRunsAlongYFromTheGridCorner) {
  pave::HeightGrid grid(10, 20, 0.01, 50, 300); // 3 m across x, 0.5 m along y
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.cols; ++c)
      grid.at(r, c) = static_cast<float>(rut(grid.cellCentre(r, c).x() - 10, 1.0, 0.5, 0.01));
  const std::vector<TransverseProfile> profiles = pave::transverseProfiles(grid);
  ASSERT_EQ(profiles.size(), 4u); // 0.1 … 0.4 m: 0 and 0.5 lie outside the cell centres
  EXPECT_NEAR(profiles.front().position, 0.1, 1e-12);
  EXPECT_NEAR(profiles.front().u.front(), 0.01, 1e-12);
  EXPECT_NEAR(profiles.front().u.back(), 2.99, 1e-12);
  const pave::WheelPathRuts r = pave::straightedgeRuts(profiles.front());
  EXPECT_NEAR(r.left.depth, 0.01, 1e-5); // interpolated halfway between cell centres 5 mm from it
  EXPECT_NEAR(r.left.station, 1.0, 1e-9);
  EXPECT_NEAR(r.right.depth, 0, 1e-12);
}

pave::WheelPathRuts measuredRuts(double left, double right) {
  const auto at = [](double depth) { return pave::RutDepth{depth, 0, 0, 0}; };
  return {at(left), at(right)};
}

TEST(Profile, SummariesAverageEachIntervalAndRateItsSeverity) {
  std::vector<pave::ProfileRuts> ruts;
  // [0, 10): straightedge 4 and 8 mm left (mean 6: low), wire 1 mm more; right unmeasured.
  ruts.push_back({1, measuredRuts(0.004, kNaN), measuredRuts(0.005, kNaN)});
  ruts.push_back({9.9, measuredRuts(0.008, kNaN), measuredRuts(0.009, kNaN)});
  // [20, 30): 30 mm left (high), 13 mm right (low: 13 mm is the top of the low band).
  ruts.push_back({20, measuredRuts(0.030, 0.013), measuredRuts(0.031, 0.020)});
  const std::vector<pave::RutInterval> s = pave::rutSummaries(ruts);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].begin, 0);
  EXPECT_EQ(s[0].end, 10);
  EXPECT_EQ(s[0].profiles, 2u);
  EXPECT_EQ(s[0].left.count, 2u);
  EXPECT_NEAR(s[0].left.meanStraightedge, 0.006, 1e-15);
  EXPECT_EQ(s[0].left.maxStraightedge, 0.008);
  EXPECT_NEAR(s[0].left.meanWire, 0.007, 1e-15);
  EXPECT_EQ(s[0].left.maxWire, 0.009);
  EXPECT_EQ(s[0].left.severity, Severity::Low);
  EXPECT_EQ(s[0].right.count, 0u);
  EXPECT_FALSE(s[0].right.severity.has_value());
  EXPECT_EQ(s[1].begin, 20);
  EXPECT_EQ(s[1].left.severity, Severity::High);
  EXPECT_EQ(s[1].right.severity, Severity::Low);
  pave::RutSummaryParams byWire;
  byWire.severityFrom = pave::RutMethod::Wire;
  EXPECT_EQ(pave::rutSummaries(ruts, byWire)[1].right.severity, Severity::Moderate);
}

TEST(Profile, SeverityBandsFollowAstmD6433) {
  EXPECT_EQ(pave::rutSeverity(0.0059), Severity::None);
  EXPECT_EQ(pave::rutSeverity(0.006), Severity::Low);
  EXPECT_EQ(pave::rutSeverity(0.013), Severity::Low);
  EXPECT_EQ(pave::rutSeverity(0.0131), Severity::Moderate);
  EXPECT_EQ(pave::rutSeverity(0.025), Severity::Moderate);
  EXPECT_EQ(pave::rutSeverity(0.0251), Severity::High);
  EXPECT_EQ(pave::severityName(Severity::Moderate), "moderate");
}

TEST(Profile, BadInputIsAnError) {
  const TransverseProfile good = profileOf(0, 1, 0.01, [](double) { return 0.0; });
  TransverseProfile unsorted = good, mismatched = good, infinite = good;
  std::swap(unsorted.u[3], unsorted.u[4]);
  mismatched.z.pop_back();
  infinite.z[2] = std::numeric_limits<double>::infinity();
  for (const TransverseProfile& p : {unsorted, mismatched, infinite}) {
    EXPECT_THROW(pave::straightedgeRuts(p), pave::Error);
    EXPECT_THROW(pave::wireRuts(p), pave::Error);
  }
  pave::RutDepthParams noEdge, backwards;
  noEdge.straightedge = 0;
  backwards.left = StationRange{1, 0};
  EXPECT_THROW(pave::straightedgeRuts(good, noEdge), pave::Error);
  EXPECT_THROW(pave::straightedgeRuts(good, backwards), pave::Error);
  const pave::HeightGrid grid(0, 0, 0.01, 10, 10);
  pave::ProfileParams still, dense;
  still.along = Eigen::Vector2d::Zero();
  dense.spacing = 0;
  EXPECT_THROW(pave::transverseProfiles(grid, still), pave::Error);
  EXPECT_THROW(pave::transverseProfiles(grid, dense), pave::Error);
  pave::RutSummaryParams none;
  none.interval = 0;
  EXPECT_THROW(pave::rutSummaries({}, none), pave::Error);
}

TEST(Profile, EmptyInputsMeasureNothing) {
  const TransverseProfile missing{0, {0, 1}, {kNaN, kNaN}};
  EXPECT_FALSE(pave::straightedgeRuts(missing).left.measured());
  EXPECT_TRUE(pave::wireRuts(missing).u.empty());
  EXPECT_TRUE(pave::transverseProfiles(pave::HeightGrid{}).empty());
  EXPECT_TRUE(pave::rutSummaries({}).empty());
}

} // namespace
