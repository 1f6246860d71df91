// The tables of the report set: distresses, transverse profiles, interval summaries (CSV).
#include "frame.hpp"
#include "pave/report.hpp"

#include <fmt/format.h>

#include <cmath>

namespace pave {

namespace {

// A value with `digits` decimals; empty when not measured (NaN).
std::string cell(double v, int digits) {
  if (!std::isfinite(v)) return {};
  return fmt::format("{:.{}f}", v, digits);
}

std::string join(std::initializer_list<std::string> cells) {
  std::string out;
  for (const std::string& c : cells) {
    if (!out.empty()) out += ',';
    out += c;
  }
  return out;
}

std::string row(std::initializer_list<std::string> cells) { return join(cells) + '\n'; }

std::string rutDepthCells(const RutDepth& r) { return cell(r.depth, 5) + ',' + cell(r.station, 4); }

std::string wheelPathCells(const WheelPathSummary& w) {
  return join({std::to_string(w.count), cell(w.meanStraightedge, 5), cell(w.maxStraightedge, 5),
               cell(w.meanWire, 5), cell(w.maxWire, 5),
               w.severity ? std::string(severityName(*w.severity)) : std::string()});
}

} // namespace

std::string distressesCsv(const Detection& d) {
  std::string out =
      "id,class,severity,centroid_x,centroid_y,centroid_z,position_m,max_depth_m,mean_depth_m,"
      "area_m2,perimeter_m,length_m,width_m,diameter_m,volume_m3,rut_depth_m,truncated,points\n";
  const std::vector<Distress>& list = d.segmentation.distresses;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const Distress& x = list[k];
    const Eigen::Vector3d c = report::toInput(d, x.centroid);
    out += row({std::to_string(x.id), std::string(distressClassName(x.cls)),
                std::string(severityName(report::severityOf(d, k))), cell(c.x(), 4), cell(c.y(), 4),
                cell(c.z(), 4), cell(lanePosition(d, x), 3), cell(x.maxDepth, 5), cell(x.meanDepth, 5),
                cell(x.area, 6), cell(x.perimeter, 4), cell(x.length, 4), cell(x.width, 4),
                cell(x.diameter, 4), cell(x.volume, 8), cell(x.rutDepth, 5), x.truncated ? "true" : "false",
                std::to_string(x.points)});
  }
  return out;
}

std::string profilesCsv(const Detection& d) {
  std::string out = "position_m,straightedge_left_m,straightedge_left_station_m,straightedge_right_m,"
                    "straightedge_right_station_m,wire_left_m,wire_left_station_m,wire_right_m,"
                    "wire_right_station_m\n";
  for (const ProfileRuts& p : d.profiles)
    out += row({cell(p.position, 3), rutDepthCells(p.straightedge.left), rutDepthCells(p.straightedge.right),
                rutDepthCells(p.wire.left), rutDepthCells(p.wire.right)});
  return out;
}

std::string intervalsCsv(std::span<const IntervalSummary> intervals) {
  std::string out = "begin_m,end_m,profiles";
  for (const char* side : {"left", "right"})
    for (const char* f : {"profiles", "mean_straightedge_m", "max_straightedge_m", "mean_wire_m",
                          "max_wire_m", "rut_severity"})
      out += std::string(",") + side + "_" + f;
  out += ",ruts,potholes,pothole_area_m2,cracks,crack_length_m,low,moderate,high\n";
  for (const IntervalSummary& s : intervals) {
    out += row({cell(s.rutDepth.begin, 3), cell(s.rutDepth.end, 3), std::to_string(s.rutDepth.profiles),
                wheelPathCells(s.rutDepth.left), wheelPathCells(s.rutDepth.right), std::to_string(s.ruts),
                std::to_string(s.potholes), cell(s.potholeArea, 6), std::to_string(s.cracks),
                cell(s.crackLength, 4), std::to_string(s.low), std::to_string(s.moderate),
                std::to_string(s.high)});
  }
  return out;
}

} // namespace pave
