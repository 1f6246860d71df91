// What a unit done left in its folder, read back (the merged products and the database).
#include "results.hpp"

#include <cmath>
#include <fstream>
#include <set>

namespace pave::batch {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json readJson(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw Error("batch", file.string(), {}, "cannot open it (a unit's folder changed since it was done?)");
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw Error("batch", file.string(), {}, std::string("not JSON: ") + e.what());
  }
}

double number(const json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : std::nan("");
}

DistressClass classNamed(const std::string& name) {
  for (const DistressClass c : {DistressClass::Rut, DistressClass::Pothole, DistressClass::Crack})
    if (distressClassName(c) == name) return c;
  return DistressClass::Intact;
}

Severity severityNamed(const std::string& name) {
  for (const Severity s : {Severity::Low, Severity::Moderate, Severity::High})
    if (severityName(s) == name) return s;
  return Severity::None;
}

RutDepth rutDepthOf(const json& j) { return {number(j, "depth_m"), number(j, "station_m")}; }

ProfileRuts profileOf(const json& p, double shift) {
  ProfileRuts r;
  r.position = p.at("position_m").get<double>() + shift;
  r.straightedge.left = rutDepthOf(p.at("straightedge").at("left"));
  r.straightedge.right = rutDepthOf(p.at("straightedge").at("right"));
  r.wire.left = rutDepthOf(p.at("wire").at("left"));
  r.wire.right = rutDepthOf(p.at("wire").at("right"));
  return r;
}

// Crs of a REPORT.json's "crs": "EPSG:n", a WKT, or null.
Crs crsOf(const json& report) {
  Crs crs;
  if (!report.contains("crs") || !report["crs"].is_string()) return crs;
  const std::string s = report["crs"].get<std::string>();
  if (s.rfind("EPSG:", 0) == 0)
    crs.epsg = std::stoi(s.substr(5));
  else
    crs.wkt = s;
  return crs;
}

constexpr const char* kMeasures[] = {"max_depth_m", "mean_depth_m", "area_m2",   "perimeter_m", "length_m",
                                     "width_m",     "diameter_m",   "volume_m3", "rut_depth_m"};
constexpr const char* kCentroid[] = {"centroid_x", "centroid_y", "centroid_z"};

} // namespace

std::vector<std::string> extraKeys(const Manifest& manifest) {
  std::set<std::string> keys;
  for (const BatchUnit& u : manifest.units) {
    const json extra = json::parse(u.extra);
    for (const auto& [key, value] : extra.items()) keys.insert(key);
  }
  return {keys.begin(), keys.end()};
}

std::vector<FeatureTable::Column> distressColumns(const std::vector<std::string>& extras) {
  using T = FeatureTable::Type;
  std::vector<FeatureTable::Column> c = {
      {"unit", T::String},     {"section", T::Integer}, {"id", T::Integer},      {"class", T::String},
      {"severity", T::String}, {"lane", T::String},     {"chainage_m", T::Real}, {"position_m", T::Real}};
  for (const char* m : kMeasures) c.push_back({m, T::Real});
  for (const char* x : kCentroid) c.push_back({x, T::Real});
  c.push_back({"truncated", T::Boolean});
  c.push_back({"points", T::Integer64});
  for (const std::string& e : extras) c.push_back({e, T::String});
  return c;
}

UnitResults readUnitResults(const BatchUnit& unit, const fs::path& dir,
                            const std::vector<std::string>& extras) {
  const fs::path folder = dir / unit.id;
  const json index = readJson(folder / "unit.json");
  const json extra = index.value("extra", json::object());
  const double start = index.contains("chainage_m") && index["chainage_m"].is_number()
                           ? index["chainage_m"].get<double>()
                           : 0.0;
  UnitResults u;
  u.kind = index.value("kind", "");
  u.inputs = index.value("inputs", json::array()).size();
  u.notes = index.value("notes", json::array());
  const json& sections = index.at("sections");
  u.sections = sections.size();
  for (std::size_t k = 0; k < sections.size(); ++k) {
    const json& section = sections[k];
    const json report = readJson(folder / section.at("report").get<std::string>());
    u.crs.push_back(crsOf(report));
    const double shift = start + section.at("offset_m").get<double>();
    for (const json& p : report.at("profiles")) u.profiles.push_back(profileOf(p, shift));
    for (const json& x : report.at("distresses")) {
      const double position = number(x, "position_m");
      const std::string cls = x.at("class").get<std::string>(),
                        severity = x.at("severity").get<std::string>();
      u.distresses.push_back({position + shift, classNamed(cls), number(x, "area_m2"), number(x, "length_m"),
                              severityNamed(severity)});
      FeatureTable::Row& row = u.rows.emplace_back();
      row.values = {unit.id,  static_cast<long long>(k + 1), x.at("id").get<long long>(), cls, severity,
                    unit.lane};
      row.values.emplace_back(position + shift);
      row.values.emplace_back(position);
      for (const char* key : kMeasures) {
        const double v = number(x, key);
        row.values.push_back(std::isfinite(v) ? FeatureTable::Value(v) : FeatureTable::Value());
      }
      for (std::size_t c = 0; c < std::size(kCentroid); ++c)
        row.values.emplace_back(x.at("centroid")[c].get<double>());
      row.values.emplace_back(x.value("truncated", false) ? 1LL : 0LL);
      row.values.emplace_back(x.value("points", 0LL));
      for (const std::string& e : extras) {
        if (!extra.contains(e))
          row.values.emplace_back();
        else
          row.values.emplace_back(extra[e].is_string() ? extra[e].get<std::string>() : extra[e].dump());
      }
      for (const json& q : x.at("polygon")) row.outline.emplace_back(q[0].get<double>(), q[1].get<double>());
    }
  }
  return u;
}

std::map<std::string, const JournalEntry*> latestLines(const std::vector<JournalEntry>& journal) {
  std::map<std::string, const JournalEntry*> latest;
  for (const JournalEntry& e : journal) latest[e.id] = &e;
  return latest;
}

BatchResults readBatchResults(const Manifest& manifest, const fs::path& dir,
                              const std::vector<JournalEntry>& journal) {
  BatchResults out;
  out.extras = extraKeys(manifest);
  const std::map<std::string, const JournalEntry*> latest = latestLines(journal);
  std::vector<Crs> all;
  for (const BatchUnit& u : manifest.units) {
    UnitState& state = out.units.emplace_back();
    state.unit = &u;
    if (const auto it = latest.find(u.id); it != latest.end()) state.latest = it->second;
    if (!state.latest || !state.latest->done) continue;
    state.results = readUnitResults(u, dir, out.extras);
    all.insert(all.end(), state.results->crs.begin(), state.results->crs.end());
  }
  if (!all.empty()) out.crs = all.front();
  for (const Crs& c : all)
    if (c.epsg != all.front().epsg || c.wkt != all.front().wkt) {
      out.notes.push_back("the units' CRSs differ: the merged GIS files carry none");
      out.crs = {};
      break;
    }
  return out;
}

} // namespace pave::batch
