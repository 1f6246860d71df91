// What a unit done left in its folder, read back for the merged products and the database.
#pragma once

#include "pave/batch.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace pave::batch {

struct UnitResults {
  std::string kind;                      // "sweep" or "cloud"
  std::size_t inputs = 0, sections = 0;  // files read, report sets made
  std::vector<FeatureTable::Row> rows;   // its distresses, in distressColumns' order
  std::vector<ProfileRuts> profiles;     // at their chainage
  std::vector<DistressAlong> distresses; // at their chainage
  std::vector<Crs> crs;                  // of each section's report
  nlohmann::json notes = nlohmann::json::array();
};

// The keys beyond CONTRACT.md's of every unit of the manifest, in name order.
std::vector<std::string> extraKeys(const Manifest& manifest);

// The columns of a merged distress: unit, section, id, class, severity, lane, chainage_m, position_m,
// the measures, the centroid, truncated, points, then the extra keys.
std::vector<FeatureTable::Column> distressColumns(const std::vector<std::string>& extras);

// Reads dir/<id>/unit.json, then each of its sections' report.json. Throws pave::Error naming the file
// that is missing or malformed.
UnitResults readUnitResults(const BatchUnit& unit, const std::filesystem::path& dir,
                            const std::vector<std::string>& extras);

// Each unit's latest line of the journal (a unit run again has several), by id.
std::map<std::string, const JournalEntry*> latestLines(const std::vector<JournalEntry>& journal);

// A unit of the manifest with its latest journal line (nullptr: never run) and, where that line
// says done, what its folder holds.
struct UnitState {
  const BatchUnit* unit = nullptr;
  const JournalEntry* latest = nullptr;
  std::optional<UnitResults> results;
};

// What the merged products and the database are made from, read once: every unit in manifest
// order, the extra keys, and the CRS every report has (none, and a note, where they differ).
struct BatchResults {
  std::vector<std::string> extras;
  std::vector<UnitState> units;
  Crs crs;
  nlohmann::json notes = nlohmann::json::array();
};

// Reads them; `journal` must outlive the result. Throws pave::Error as readUnitResults.
BatchResults readBatchResults(const Manifest& manifest, const std::filesystem::path& dir,
                              const std::vector<JournalEntry>& journal);

// pave::writeMergedProducts and pave::writeDatabase of results already read.
std::vector<std::filesystem::path> writeMergedProducts(const Manifest& manifest,
                                                       const std::filesystem::path& dir,
                                                       const BatchResults& results, double interval);
void writeDatabase(const BatchResults& results, double interval, const std::string& connection);

} // namespace pave::batch
