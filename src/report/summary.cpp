// Per-interval summaries along the lane: rut depths of the profiles and the distresses by centroid.
#include "pave/report.hpp"

#include <algorithm>
#include <cmath>
#include <map>

namespace pave {

namespace {

// The lane frame's origin: as the profiles were taken, else (a method without profiles) the corner of
// the distresses' centroids, so that positions start near 0 rather than at a UTM northing.
Eigen::Vector2d laneOrigin(const Detection& d) {
  if (d.lane.origin) return *d.lane.origin;
  if (!d.grid.empty()) return {d.grid.x0, d.grid.y0};
  Eigen::Vector2d corner = Eigen::Vector2d::Constant(INFINITY);
  for (const Distress& x : d.segmentation.distresses) corner = corner.cwiseMin(x.centroid.head<2>());
  return d.origin.head<2>() + (corner.allFinite() ? corner : Eigen::Vector2d::Zero());
}

} // namespace

double lanePosition(const Detection& d, const Distress& x) {
  return lanePosition(d, Eigen::Vector2d(d.origin.head<2>() + x.centroid.head<2>()));
}

double lanePosition(const Detection& d, const Eigen::Vector2d& world) {
  return (world - laneOrigin(d)).dot(d.lane.along.normalized());
}

double laneLength(const Detection& d) {
  const HeightGrid& g = d.grid;
  if (g.empty()) return 0;
  double length = 0;
  for (const double x : {g.x0, g.x0 + g.cols * g.cell})
    for (const double y : {g.y0, g.y0 + g.rows * g.cell})
      length = std::max(length, lanePosition(d, Eigen::Vector2d(x, y)));
  return length;
}

std::vector<IntervalSummary> intervalSummaries(const Detection& d, double interval) {
  std::vector<DistressAlong> along;
  const std::vector<Distress>& list = d.segmentation.distresses;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const Distress& x = list[k];
    along.push_back({lanePosition(d, x), x.cls, x.area, x.length,
                     k < d.severity.size() ? d.severity[k] : Severity::None});
  }
  return intervalSummaries(d.profiles, along, interval);
}

std::vector<IntervalSummary> intervalSummaries(std::span<const ProfileRuts> profiles,
                                               std::span<const DistressAlong> distresses, double interval) {
  if (!(interval > 0) || !std::isfinite(interval))
    throw Error("report", {}, {}, "the summary interval must be positive");
  std::map<long long, IntervalSummary> byIndex;
  const auto slot = [&](double position) -> IntervalSummary& {
    const long long k = static_cast<long long>(std::floor(position / interval));
    IntervalSummary& s = byIndex[k];
    s.rutDepth.begin = static_cast<double>(k) * interval;
    s.rutDepth.end = static_cast<double>(k + 1) * interval;
    return s;
  };
  RutSummaryParams summary;
  summary.interval = interval;
  for (const RutInterval& r : rutSummaries(profiles, summary)) slot(0.5 * (r.begin + r.end)).rutDepth = r;
  for (const DistressAlong& x : distresses) {
    IntervalSummary& s = slot(x.position);
    if (x.cls == DistressClass::Rut) ++s.ruts;
    if (x.cls == DistressClass::Pothole) {
      ++s.potholes;
      s.potholeArea += x.area;
    }
    if (x.cls == DistressClass::Crack) {
      ++s.cracks;
      s.crackLength += x.length;
    }
    s.low += x.severity == Severity::Low;
    s.moderate += x.severity == Severity::Moderate;
    s.high += x.severity == Severity::High;
  }
  std::vector<IntervalSummary> out;
  for (auto& [k, s] : byIndex) out.push_back(s);
  return out;
}

} // namespace pave
