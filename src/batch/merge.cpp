// The merged products of a batch: every unit done, read back from its folder, in manifest order.
#include "pave/batch.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace pave {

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

std::string csvCell(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (const char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

constexpr const char* kMeasures[] = {"max_depth_m", "mean_depth_m", "area_m2",   "perimeter_m", "length_m",
                                     "width_m",     "diameter_m",   "volume_m3", "rut_depth_m"};
constexpr const char* kCentroid[] = {"centroid_x", "centroid_y", "centroid_z"};

struct Merged {
  FeatureTable table;
  std::map<std::string, std::pair<std::vector<ProfileRuts>, std::vector<DistressAlong>>> lanes;
  std::vector<Crs> crs; // of each report read
  RunSetPage page;
  json units = json::array();
  std::map<std::pair<std::string, std::string>, RunSetPage::Tally> tallies; // by class, severity
};

void addColumns(FeatureTable& t, const std::vector<std::string>& extras) {
  using T = FeatureTable::Type;
  t.columns = {{"unit", T::String},     {"section", T::Integer}, {"id", T::Integer},
               {"class", T::String},    {"severity", T::String}, {"lane", T::String},
               {"chainage_m", T::Real}, {"position_m", T::Real}};
  for (const char* m : kMeasures) t.columns.push_back({m, T::Real});
  for (const char* c : kCentroid) t.columns.push_back({c, T::Real});
  t.columns.push_back({"truncated", T::Boolean});
  t.columns.push_back({"points", T::Integer64});
  for (const std::string& e : extras) t.columns.push_back({e, T::String});
}

// One unit done: its unit.json, then each section's report.json.
void mergeUnit(const BatchUnit& unit, const fs::path& dir, const std::vector<std::string>& extras,
               Merged& m) {
  const fs::path folder = dir / unit.id;
  const json index = readJson(folder / "unit.json");
  const json extra = index.value("extra", json::object());
  const double start = index.contains("chainage_m") && index["chainage_m"].is_number()
                           ? index["chainage_m"].get<double>()
                           : 0.0;
  std::size_t count = 0;
  auto& lane = m.lanes[unit.lane];
  const json& sections = index.at("sections");
  for (std::size_t k = 0; k < sections.size(); ++k) {
    const json& section = sections[k];
    const json report = readJson(folder / section.at("report").get<std::string>());
    m.crs.push_back(crsOf(report));
    const double shift = start + section.at("offset_m").get<double>();
    for (const json& p : report.at("profiles")) lane.first.push_back(profileOf(p, shift));
    for (const json& x : report.at("distresses")) {
      const double position = number(x, "position_m");
      const std::string cls = x.at("class").get<std::string>(),
                        severity = x.at("severity").get<std::string>();
      lane.second.push_back({position + shift, classNamed(cls), number(x, "area_m2"), number(x, "length_m"),
                             severityNamed(severity)});
      RunSetPage::Tally& t = m.tallies[{cls, severity}];
      t.cls = cls;
      t.severity = severity;
      ++t.count;
      t.length += std::isfinite(number(x, "length_m")) ? number(x, "length_m") : 0;
      t.area += std::isfinite(number(x, "area_m2")) ? number(x, "area_m2") : 0;
      FeatureTable::Row& row = m.table.rows.emplace_back();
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
      ++count;
    }
  }
  m.units.push_back({{"id", unit.id},
                     {"status", "done"},
                     {"sections", sections.size()},
                     {"distresses", count},
                     {"notes", index.value("notes", json::array())}});
  m.page.runs.push_back({unit.id, "done",
                         fmt::format("{} {}, {} section(s), {} distress(es)", index.value("kind", ""),
                                     index.value("inputs", json::array()).size(), sections.size(), count),
                         unit.id + "/report.html"});
}

// The CRS every report has; none (with a note) where they differ.
Crs commonCrs(const std::vector<Crs>& all, json& notes) {
  if (all.empty()) return {};
  for (const Crs& c : all)
    if (c.epsg != all.front().epsg || c.wkt != all.front().wkt) {
      notes.push_back("the units' CRSs differ: the merged GIS files carry none");
      return {};
    }
  return all.front();
}

void writeFile(const fs::path& file, const std::string& bytes, std::vector<fs::path>& written) {
  writeAtomically(
      file, [&](std::ostream& out) { out.write(bytes.data(), static_cast<std::streamsize>(bytes.size())); });
  written.push_back(file);
}

} // namespace

std::vector<fs::path> writeMergedProducts(const Manifest& manifest, const fs::path& dir,
                                          const std::vector<JournalEntry>& journal, double interval) {
  std::map<std::string, const JournalEntry*> last; // the latest line of each unit
  for (const JournalEntry& e : journal) last[e.id] = &e;
  std::set<std::string> extraKeys;
  for (const BatchUnit& u : manifest.units) {
    const json extra = json::parse(u.extra);
    for (const auto& [key, value] : extra.items()) extraKeys.insert(key);
  }
  const std::vector<std::string> extras(extraKeys.begin(), extraKeys.end());
  Merged m;
  addColumns(m.table, extras);
  json failed = json::array();
  std::size_t done = 0, pending = 0;
  for (const BatchUnit& u : manifest.units) {
    const auto it = last.find(u.id);
    if (it == last.end()) {
      ++pending;
      m.units.push_back({{"id", u.id}, {"status", "not run"}});
      m.page.runs.push_back({u.id, "not run", "", ""});
    } else if (it->second->done) {
      ++done;
      mergeUnit(u, dir, extras, m);
    } else {
      failed.push_back({{"id", u.id}, {"reason", it->second->reason}});
      m.units.push_back({{"id", u.id}, {"status", "failed"}, {"reason", it->second->reason}});
      m.page.runs.push_back({u.id, "failed", it->second->reason, ""});
    }
  }
  json notes = json::array();
  const Crs crs = commonCrs(m.crs, notes);

  std::string intervals = "lane," + intervalsCsv({}); // the header, then each lane's rows
  for (auto& [lane, data] : m.lanes) {
    const std::vector<IntervalSummary> rows = intervalSummaries(data.first, data.second, interval);
    std::istringstream lines(intervalsCsv(rows));
    std::string line;
    std::getline(lines, line); // its header
    while (std::getline(lines, line)) intervals += csvCell(lane) + "," + line + "\n";
    m.page.lanes.emplace_back(lane, rows);
  }

  json byClass = json::object();
  json tallies = json::array();
  for (const auto& [key, t] : m.tallies) {
    tallies.push_back({{"class", t.cls},
                       {"severity", t.severity},
                       {"count", t.count},
                       {"length_m", t.length},
                       {"area_m2", t.area}});
    json& c = byClass[t.cls];
    if (c.is_null()) c = {{"count", 0}, {"length_m", 0.0}, {"area_m2", 0.0}};
    c["count"] = c.value("count", 0) + t.count;
    c["length_m"] = c.value("length_m", 0.0) + t.length;
    c["area_m2"] = c.value("area_m2", 0.0) + t.area;
    m.page.tallies.push_back(t);
  }
  json summary;
  summary["schema"] = "pavecloud.batch/1";
  summary["manifest"] = manifest.file.string();
  summary["units"] = {
      {"total", manifest.units.size()}, {"done", done}, {"failed", failed.size()}, {"not_run", pending}};
  summary["failed"] = failed;
  summary["interval_m"] = interval;
  summary["distresses"] = {
      {"total", m.table.rows.size()}, {"by_class", byClass}, {"by_class_and_severity", tallies}};
  summary["crs"] =
      crs.known() ? json(crs.epsg ? "EPSG:" + std::to_string(crs.epsg) : crs.wkt) : json(nullptr);
  summary["notes"] = notes;
  summary["unit_list"] = m.units;

  m.page.title = "pavecloud batch: " + manifest.file.filename().string();
  m.page.meta = {{"manifest", manifest.file.string()},
                 {"units", fmt::format("{} done, {} failed, {} not run, of {}", done, failed.size(), pending,
                                       manifest.units.size())},
                 {"distresses", std::to_string(m.table.rows.size())},
                 {"interval", fmt::format("{} m along the chainage", interval)}};
  for (const json& n : notes) m.page.meta.emplace_back("note", n.get<std::string>());

  std::vector<fs::path> written;
  writeFile(dir / "distresses.geojson", featuresGeoJson(m.table, crs), written);
  writeFile(dir / "distresses.gpkg", featuresGeoPackage(m.table, crs), written);
  writeFile(dir / "intervals.csv", intervals, written);
  writeFile(dir / "summary.json", summary.dump(2) + "\n", written);
  writeFile(dir / "report.html", runSetHtml(m.page), written);
  return written;
}

} // namespace pave
