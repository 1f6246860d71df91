// One unit of a batch, into its own folder, whole or not at all.
#include "pave/batch.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <unistd.h>

namespace pave {

namespace {

namespace fs = std::filesystem;

struct SectionIndex {
  std::string report;            // its report.json, relative to the unit's folder
  double offset = 0, length = 0; // m, along the unit's lane
};

// The files of a folder, relative to it, in name order.
std::vector<std::string> filesUnder(const fs::path& dir) {
  std::vector<std::string> out;
  for (const fs::directory_entry& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out.push_back(e.path().lexically_relative(dir).generic_string());
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<SectionIndex> runSweep(const BatchUnit& unit, const fs::path& dir, const UnitParams& params,
                                   nlohmann::json& notes) {
  std::vector<PointCloud> frames;
  std::vector<std::string> names;
  for (const fs::path& f : unit.frames) {
    frames.push_back(readCloud(f, params.read));
    names.push_back(f.string());
    const std::string dropped = droppedSummary(frames.back(), f.string());
    if (!dropped.empty()) notes.push_back(dropped);
  }
  const SweepSurvey s = surveySweep(std::move(frames), names, dir, params.sweep);
  for (std::size_t i = 1; i < s.pairs.size(); ++i)
    if (!s.pairs[i].registered)
      notes.push_back(names[i] + ": not registered onto " + names[i - 1] + ": " + s.pairs[i].reason +
                      "; a new section starts here");
  std::vector<SectionIndex> sections;
  double offset = 0; // a split sweep's gaps are unknown: each section starts where the last ended
  for (std::size_t k = 0; k < s.reportDirs.size(); ++k) {
    sections.push_back({(s.reportDirs[k] / "report.json").lexically_relative(dir).generic_string(), offset,
                        s.sectionLengths[k]});
    offset += s.sectionLengths[k];
  }
  return sections;
}

std::vector<SectionIndex> runCloud(const BatchUnit& unit, const fs::path& dir, const UnitParams& params,
                                   nlohmann::json& notes) {
  ReadOptions read = params.read;
  read.attributes = false; // as `detect`: x, y, z alone
  const PointCloud cloud = readCloud(unit.cloud, read);
  const std::string dropped = droppedSummary(cloud, unit.cloud.string());
  if (!dropped.empty()) notes.push_back(dropped);
  Detection d;
  try {
    d = detectDistresses(cloud, params.cloud);
  } catch (const Error& e) {
    throw Error(e.stage(), unit.cloud.string(), e.place(), e.message());
  }
  ReportSetParams report;
  report.interval = params.cloud.summary.interval;
  writeReportSet(dir, cloud, d, unit.cloud.string(), report);
  return {{"report.json", 0, laneLength(d)}};
}

void writeUnitIndex(const BatchUnit& unit, const fs::path& dir, const std::vector<SectionIndex>& sections,
                    const nlohmann::json& notes) {
  nlohmann::json j;
  j["schema"] = "pavecloud.unit/1";
  j["id"] = unit.id;
  j["kind"] = unit.sweep() ? "sweep" : "cloud";
  nlohmann::json inputs = nlohmann::json::array();
  for (const fs::path& f : unit.sweep() ? unit.frames : std::vector<fs::path>{unit.cloud})
    inputs.push_back(f.string());
  j["inputs"] = inputs;
  j["chainage_m"] = unit.chainage ? nlohmann::json(*unit.chainage) : nlohmann::json(nullptr);
  j["lane"] = unit.lane;
  j["extra"] = nlohmann::json::parse(unit.extra);
  nlohmann::json list = nlohmann::json::array();
  for (const SectionIndex& s : sections)
    list.push_back({{"report", s.report}, {"offset_m", s.offset}, {"length_m", s.length}});
  j["sections"] = list;
  j["notes"] = notes;
  const std::string text = j.dump(2) + "\n";
  writeAtomically(dir / "unit.json", [&](std::ostream& out) { out << text; });
}

} // namespace

JournalEntry runUnit(const BatchUnit& unit, const fs::path& dir, const UnitParams& params) {
  JournalEntry entry;
  entry.id = unit.id;
  const fs::path target = dir / unit.id;
  std::error_code ec;
  const fs::path partial = dir / ("." + unit.id + ".partial-" + std::to_string(::getpid()));
  fs::remove_all(partial, ec); // a process of this pid before (runBatch removes every other)
  try {
    fs::create_directories(partial);
    nlohmann::json notes = nlohmann::json::array();
    const std::vector<SectionIndex> sections =
        unit.sweep() ? runSweep(unit, partial, params, notes) : runCloud(unit, partial, params, notes);
    writeUnitIndex(unit, partial, sections, notes);
    for (const std::string& f : filesUnder(partial)) entry.outputs.emplace_back(f, sha256File(partial / f));
    fs::remove_all(target); // a folder no journal line shows done: an earlier run's, killed before its line
    fs::rename(partial, target);
    entry.done = true;
  } catch (const std::exception& e) {
    fs::remove_all(partial, ec);
    entry.done = false;
    entry.outputs.clear();
    entry.reason = e.what();
  }
  return entry;
}

} // namespace pave
