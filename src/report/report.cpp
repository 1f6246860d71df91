// REPORT.json and LABELS.ply (CONTRACT.md).
#include "pave/report.hpp"
#include "frame.hpp"
#include "pave/io.hpp"

#include <nlohmann/json.hpp>

#include <cmath>

namespace pave {

namespace {

// NaN and infinities are not JSON: null.
nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json wheelPath(const WheelPathSummary& w) {
  return {{"profiles", w.count},
          {"mean_straightedge_m", number(w.meanStraightedge)},
          {"max_straightedge_m", number(w.maxStraightedge)},
          {"mean_wire_m", number(w.meanWire)},
          {"max_wire_m", number(w.maxWire)},
          {"severity", w.severity ? nlohmann::json(severityName(*w.severity)) : nlohmann::json(nullptr)}};
}

nlohmann::json rutDepth(const RutDepth& r) {
  return {{"depth_m", number(r.depth)}, {"station_m", number(r.station)}};
}

// Each distress in the input's coordinates, its outline on the reference surface.
nlohmann::json distressList(const Detection& d) {
  const RutSegmentation& s = d.segmentation;
  nlohmann::json list = nlohmann::json::array();
  for (std::size_t k = 0; k < s.distresses.size(); ++k) {
    const Distress& x = s.distresses[k];
    const Eigen::Vector3d c = report::toInput(d, x.centroid);
    nlohmann::json polygon = nlohmann::json::array();
    for (const Eigen::Vector3d& w : report::outlineInInput(d, x)) polygon.push_back({w.x(), w.y()});
    list.push_back({{"id", x.id},
                    {"class", distressClassName(x.cls)},
                    {"centroid", {c.x(), c.y(), c.z()}},
                    {"max_depth_m", x.maxDepth},
                    {"mean_depth_m", x.meanDepth},
                    {"area_m2", x.area},
                    {"perimeter_m", x.perimeter},
                    {"length_m", x.length},
                    {"width_m", x.width},
                    {"diameter_m", x.diameter},
                    {"volume_m3", x.volume},
                    {"rut_depth_m", x.rutDepth},
                    {"position_m", lanePosition(d, x)},
                    {"points", x.points},
                    {"severity", severityName(d.severity[k])},
                    {"truncated", x.truncated},
                    {"polygon", polygon}});
  }
  return list;
}

// Each transverse profile's rut depths, under the straightedge and the wire.
nlohmann::json profileList(const Detection& d) {
  nlohmann::json profiles = nlohmann::json::array();
  for (const ProfileRuts& p : d.profiles)
    profiles.push_back(
        {{"position_m", p.position},
         {"straightedge",
          {{"left", rutDepth(p.straightedge.left)}, {"right", rutDepth(p.straightedge.right)}}},
         {"wire", {{"left", rutDepth(p.wire.left)}, {"right", rutDepth(p.wire.right)}}}});
  return profiles;
}

} // namespace

std::string reportJson(const PointCloud& input, const Detection& d, const std::string& inputName) {
  const RutSegmentation& s = d.segmentation;
  nlohmann::json j;
  j["schema"] = "pavecloud.report/1";
  j["input"] = inputName;
  j["crs"] = input.crs.known()
                 ? nlohmann::json(input.crs.epsg ? "EPSG:" + std::to_string(input.crs.epsg) : input.crs.wkt)
                 : nlohmann::json(nullptr);
  j["method"] = std::string(detectMethodName(d.method));
  j["points"] = input.size();
  j["dropped"] = {{"non_finite", input.dropped.nonFinite}, {"zero", input.dropped.zero}};
  j["orientation"] = {{"kind", orientationName(d.orientation)}, {"note", d.orientationNote}};
  // Input world → the frame the results were found in (row-major 4 × 4); positions below are mapped back.
  nlohmann::json m = nlohmann::json::array();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m.push_back(d.toLevelled.matrix()(r, c));
  j["orientation"]["to_levelled"] = m;
  j["reference"] = {{"model", surfaceModelName(s.reference.model)},
                    {"inlier_fraction", s.reference.inlierFraction},
                    {"residual_rms_m", s.reference.residualRms},
                    {"candidates", s.candidates}};
  const SurfaceNoise& noise = s.noise;
  j["noise_m"] = noise.cellSigma;
  j["noise"] = {{"cell_sigma_m", noise.cellSigma},
                {"mean_sigma_m", noise.meanSigma},
                {"point_sigma_m", noise.pointSigma},
                {"texture_depth_m", noise.textureDepth},
                {"intact_cells", noise.intactCells}};
  j["thresholds"] = {{"candidate_depth_m", s.candidateDepth}, {"strong_depth_m", s.strongDepth}};
  j["dbscan"] = {{"eps_m", s.dbscan.eps},
                 {"min_pts", s.dbscan.minPts},
                 {"silhouette", number(s.silhouette)},
                 {"clusters", s.clusters}};
  j["distresses"] = distressList(d);
  nlohmann::json sections = nlohmann::json::array();
  for (const RutInterval& r : d.intervals)
    sections.push_back({{"begin_m", r.begin},
                        {"end_m", r.end},
                        {"profiles", r.profiles},
                        {"left", wheelPath(r.left)},
                        {"right", wheelPath(r.right)}});
  j["sections"] = sections;
  j["profiles"] = profileList(d);
  const RutTimings& t = s.timings;
  j["timing_s"] = {
      {"orient", d.timings.orient},     {"reference", t.reference},  {"candidates", t.candidates},
      {"dbscan_choice", t.choice},      {"dbscan", t.dbscan},        {"measure", t.measure},
      {"profiles", d.timings.profiles}, {"total", d.timings.total()}};
  return j.dump(2) + "\n";
}

void writeReport(const std::filesystem::path& file, const PointCloud& input, const Detection& d,
                 const std::string& inputName) {
  const std::string text = reportJson(input, d, inputName);
  writeAtomically(file, [&](std::ostream& out) { out << text; });
}

void writeLabels(const std::filesystem::path& file, const PointCloud& input, const Detection& d) {
  // Every input point in input order: the reader's dropped points go back at their indices, as read
  // (NaN or 0), not road and no distress; the detection's results are per kept point.
  const RutSegmentation& s = d.segmentation;
  const DroppedPoints& dropped = input.dropped;
  const auto total = static_cast<std::size_t>(input.inputPoints());
  if (s.pointClass.size() != input.size() || s.pointDistress.size() != input.size())
    throw Error("labels", file.string(), {}, "the detection's labels are not one per point of the cloud");
  PointCloud labels;
  labels.origin = input.origin;
  labels.crs = input.crs;
  labels.resize(total);
  Attribute cls{"class", ScalarType::Int32, std::vector<double>(total)};
  Attribute distress{"distress", ScalarType::Int32, std::vector<double>(total)};
  std::size_t kept = 0, next = 0;
  for (std::size_t i = 0; i < total; ++i) {
    if (next < dropped.index.size() && dropped.index[next] == i) {
      const Eigen::Vector3d local = dropped.xyz[next++] - input.origin;
      labels.x[i] = local.x();
      labels.y[i] = local.y();
      labels.z[i] = local.z();
      cls.values[i] = static_cast<double>(static_cast<int>(DistressClass::NotRoad));
      continue;
    }
    if (kept == input.size())
      throw Error("labels", file.string(), {},
                  "the cloud's dropped point indices are not ascending in the input");
    labels.x[i] = input.x[kept];
    labels.y[i] = input.y[kept];
    labels.z[i] = input.z[kept];
    cls.values[i] = static_cast<double>(static_cast<int>(s.pointClass[kept]));
    distress.values[i] = s.pointDistress[kept++];
  }
  labels.attributes = {std::move(cls), std::move(distress)};
  const ScalarType coordinates =
      input.coordinateType == ScalarType::Float32 ? ScalarType::Float32 : ScalarType::Float64;
  writePly(labels, file, {.coordinates = coordinates, .nonFiniteCoordinates = true});
}

} // namespace pave
