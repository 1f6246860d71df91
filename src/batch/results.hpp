// What a unit done left in its folder, read back for the merged products and the database.
#pragma once

#include "pave/batch.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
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

// The CRS every one of `all` has; none (and a note) where they differ.
Crs commonCrs(const std::vector<Crs>& all, nlohmann::json& notes);

} // namespace pave::batch
