// The merged products of a batch: every unit done, read back from its folder, in manifest order.
#include "results.hpp"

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

std::string csvCell(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (const char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

void writeFile(const fs::path& file, const std::string& bytes, std::vector<fs::path>& written) {
  writeAtomically(
      file, [&](std::ostream& out) { out.write(bytes.data(), static_cast<std::streamsize>(bytes.size())); });
  written.push_back(file);
}

} // namespace

std::vector<fs::path> writeMergedProducts(const Manifest& manifest, const fs::path& dir,
                                          const std::vector<JournalEntry>& journal, double interval) {
  return batch::writeMergedProducts(manifest, dir, batch::readBatchResults(manifest, dir, journal), interval);
}

std::vector<fs::path> batch::writeMergedProducts(const Manifest& manifest, const fs::path& dir,
                                                 const BatchResults& results, double interval) {
  FeatureTable table;
  table.columns = distressColumns(results.extras);
  std::map<std::string, std::pair<std::vector<ProfileRuts>, std::vector<DistressAlong>>> lanes;
  std::map<std::pair<std::string, std::string>, RunSetPage::Tally> tallies; // by class, severity
  RunSetPage page;
  json units = json::array(), failed = json::array();
  std::size_t done = 0, pending = 0;
  for (const UnitState& state : results.units) {
    const BatchUnit& u = *state.unit;
    if (!state.latest) {
      ++pending;
      units.push_back({{"id", u.id}, {"status", "not run"}});
      page.runs.push_back({u.id, "not run", "", ""});
      continue;
    }
    if (!state.latest->done) {
      failed.push_back({{"id", u.id}, {"reason", state.latest->reason}});
      units.push_back({{"id", u.id}, {"status", "failed"}, {"reason", state.latest->reason}});
      page.runs.push_back({u.id, "failed", state.latest->reason, ""});
      continue;
    }
    ++done;
    const UnitResults& r = *state.results;
    auto& lane = lanes[u.lane];
    lane.first.insert(lane.first.end(), r.profiles.begin(), r.profiles.end());
    lane.second.insert(lane.second.end(), r.distresses.begin(), r.distresses.end());
    for (const DistressAlong& x : r.distresses) {
      const std::string cls(distressClassName(x.cls)), severity(severityName(x.severity));
      RunSetPage::Tally& t = tallies[{cls, severity}];
      t.cls = cls;
      t.severity = severity;
      ++t.count;
      t.length += std::isfinite(x.length) ? x.length : 0;
      t.area += std::isfinite(x.area) ? x.area : 0;
    }
    units.push_back({{"id", u.id},
                     {"status", "done"},
                     {"sections", r.sections},
                     {"distresses", r.rows.size()},
                     {"notes", r.notes}});
    page.runs.push_back({u.id, "done",
                         fmt::format("{} of {} file(s), {} section(s), {} distress(es)", r.kind, r.inputs,
                                     r.sections, r.rows.size()),
                         u.id + "/report.html"});
    table.rows.insert(table.rows.end(), r.rows.begin(), r.rows.end());
  }
  const json& notes = results.notes;
  const Crs& crs = results.crs;

  std::string intervals = "lane," + intervalsCsv({}); // the header, then each lane's rows
  for (auto& [lane, data] : lanes) {
    const std::vector<IntervalSummary> rows = intervalSummaries(data.first, data.second, interval);
    std::istringstream lines(intervalsCsv(rows));
    std::string line;
    std::getline(lines, line); // its header
    while (std::getline(lines, line)) intervals += csvCell(lane) + "," + line + "\n";
    page.lanes.emplace_back(lane, rows);
  }

  json byClass = json::object(), bySeverity = json::array();
  for (const auto& [key, t] : tallies) {
    bySeverity.push_back({{"class", t.cls},
                          {"severity", t.severity},
                          {"count", t.count},
                          {"length_m", t.length},
                          {"area_m2", t.area}});
    json& c = byClass[t.cls];
    if (c.is_null()) c = {{"count", 0}, {"length_m", 0.0}, {"area_m2", 0.0}};
    c["count"] = c["count"].get<std::size_t>() + t.count;
    c["length_m"] = c["length_m"].get<double>() + t.length;
    c["area_m2"] = c["area_m2"].get<double>() + t.area;
    page.tallies.push_back(t);
  }
  json summary;
  summary["schema"] = "pavecloud.batch/1";
  summary["manifest"] = manifest.file.string();
  summary["units"] = {
      {"total", manifest.units.size()}, {"done", done}, {"failed", failed.size()}, {"not_run", pending}};
  summary["failed"] = failed;
  summary["interval_m"] = interval;
  summary["distresses"] = {
      {"total", table.rows.size()}, {"by_class", byClass}, {"by_class_and_severity", bySeverity}};
  summary["crs"] =
      crs.known() ? json(crs.epsg ? "EPSG:" + std::to_string(crs.epsg) : crs.wkt) : json(nullptr);
  summary["notes"] = notes;
  summary["unit_list"] = units;

  page.title = "pavecloud batch: " + manifest.file.filename().string();
  page.meta = {{"manifest", manifest.file.string()},
               {"units", fmt::format("{} done, {} failed, {} not run, of {}", done, failed.size(), pending,
                                     manifest.units.size())},
               {"distresses", std::to_string(table.rows.size())},
               {"interval", fmt::format("{} m along the chainage", interval)}};
  for (const json& n : notes) page.meta.emplace_back("note", n.get<std::string>());

  std::vector<fs::path> written;
  writeFile(dir / "distresses.geojson", featuresGeoJson(table, crs), written);
  writeFile(dir / "distresses.gpkg", featuresGeoPackage(table, crs), written);
  writeFile(dir / "intervals.csv", intervals, written);
  writeFile(dir / "summary.json", summary.dump(2) + "\n", written);
  writeFile(dir / "report.html", runSetHtml(page), written);
  return written;
}

} // namespace pave
