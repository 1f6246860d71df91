// The report set's files: REPORT.json against its committed schema, the CSV tables, the interval
// summaries, and the all-or-nothing writing of each file.
#include "paths.hpp"
#include "pave/io.hpp"
#include "pave/pipeline.hpp"
#include "pave/report.hpp"

#include "report_patch.hpp"
#include "scratch.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <sstream>

namespace {

using nlohmann::json;

const pave::test::PotholePatch& patch() {
  static const pave::test::PotholePatch p = pave::test::potholePatch();
  return p;
}

const pave::Detection& detection() {
  static const pave::Detection d = pave::detectDistresses(patch().cloud);
  return d;
}

// The part of JSON Schema (2020-12) that docs/report.schema.json uses: type (one or a list), enum,
// required, properties, items, minItems, maxItems, minimum, and "$ref" to "#/$defs/...". Appends
// one line per violation, with its JSON pointer.
void validate(const json& v, const json& schema, const json& root, const std::string& at,
              std::vector<std::string>& errors) {
  if (schema.contains("$ref")) {
    const std::string ref = schema["$ref"];
    return validate(v, root["$defs"][ref.substr(std::string("#/$defs/").size())], root, at, errors);
  }
  if (schema.contains("type")) {
    const auto is = [&](const std::string& t) {
      return (t == "object" && v.is_object()) || (t == "array" && v.is_array()) ||
             (t == "string" && v.is_string()) || (t == "number" && v.is_number()) ||
             (t == "integer" && v.is_number_integer()) || (t == "null" && v.is_null()) ||
             (t == "boolean" && v.is_boolean());
    };
    const json types = schema["type"].is_array() ? schema["type"] : json::array({schema["type"]});
    if (std::none_of(types.begin(), types.end(), [&](const json& t) { return is(t.get<std::string>()); }))
      return errors.push_back(at + ": " + v.dump().substr(0, 40) + " is not " + schema["type"].dump());
  }
  if (schema.contains("enum") &&
      std::find(schema["enum"].begin(), schema["enum"].end(), v) == schema["enum"].end())
    errors.push_back(at + ": " + v.dump() + " is not one of " + schema["enum"].dump());
  if (schema.contains("minimum") && v.is_number() && v.get<double>() < schema["minimum"].get<double>())
    errors.push_back(at + ": " + v.dump() + " is below " + schema["minimum"].dump());
  if (v.is_object()) {
    for (const json& key : schema.value("required", json::array()))
      if (!v.contains(key.get<std::string>())) errors.push_back(at + ": no " + key.get<std::string>());
    const json properties = schema.value("properties", json::object());
    for (const auto& [key, sub] : properties.items())
      if (v.contains(key)) validate(v[key], sub, root, at + "/" + key, errors);
  }
  if (v.is_array()) {
    if (v.size() < schema.value("minItems", 0u)) errors.push_back(at + ": too few items");
    if (schema.contains("maxItems") && v.size() > schema["maxItems"].get<std::size_t>())
      errors.push_back(at + ": too many items");
    if (schema.contains("items"))
      for (std::size_t i = 0; i < v.size(); ++i)
        validate(v[i], schema["items"], root, at + "/" + std::to_string(i), errors);
  }
}

std::vector<std::string> schemaErrors(const json& report) {
  const json schema = json::parse(std::ifstream(std::string(PAVE_SOURCE_DIR) + "/docs/report.schema.json"));
  std::vector<std::string> errors;
  validate(report, schema, schema, "", errors);
  return errors;
}

std::vector<std::vector<std::string>> parseCsv(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells(1);
    for (char c : line)
      if (c == ',')
        cells.emplace_back();
      else
        cells.back().push_back(c);
    rows.push_back(cells);
  }
  return rows;
}

TEST(Report, JsonFollowsTheCommittedSchemaAndCarriesEveryContractField) {
  const json j = json::parse(pave::reportJson(patch().cloud, detection(), "patch.las"));
  EXPECT_EQ(schemaErrors(j), std::vector<std::string>{});
  // CONTRACT.md's fields are required by the schema: a report without one fails.
  const json schema = json::parse(std::ifstream(std::string(PAVE_SOURCE_DIR) + "/docs/report.schema.json"));
  for (const char* key : {"schema", "input", "crs", "method", "distresses", "sections", "timing_s"})
    EXPECT_NE(std::find(schema["required"].begin(), schema["required"].end(), key), schema["required"].end())
        << key;
  const json item = schema["properties"]["distresses"]["items"]["required"];
  for (const char* key : {"id", "class", "centroid", "max_depth_m", "mean_depth_m", "area_m2", "perimeter_m",
                          "length_m", "width_m", "diameter_m", "volume_m3", "severity", "polygon"})
    EXPECT_NE(std::find(item.begin(), item.end(), key), item.end()) << key;
  json broken = j;
  broken["distresses"][0].erase("area_m2");
  broken["distresses"][0]["class"] = "bump";
  broken.erase("crs");
  EXPECT_EQ(schemaErrors(broken).size(), 3u);
  EXPECT_EQ(j["crs"], "EPSG:32633");
}

TEST(Report, DistressAndProfileTablesHaveOneRowEachAndEveryColumn) {
  const pave::Detection& d = detection();
  ASSERT_EQ(d.segmentation.distresses.size(), 1u);
  const auto distresses = parseCsv(pave::distressesCsv(d));
  ASSERT_EQ(distresses.size(), 2u);
  EXPECT_EQ(distresses[1].size(), distresses[0].size());
  EXPECT_EQ(distresses[1][1], "pothole");
  // Centroid in the input's own (UTM) coordinates, not the local offset.
  EXPECT_NEAR(std::stod(distresses[1][3]), patch().centre.x(), 0.02);
  EXPECT_NEAR(std::stod(distresses[1][4]), patch().centre.y(), 0.02);
  EXPECT_NEAR(std::stod(distresses[1][7]), patch().depth, 0.004);
  const auto profiles = parseCsv(pave::profilesCsv(d));
  EXPECT_EQ(profiles.size(), d.profiles.size() + 1);
  for (const auto& row : profiles) EXPECT_EQ(row.size(), 9u);
}

TEST(Report, IntervalSummariesCountTheDistressesWhereTheirCentroidLies) {
  const pave::Detection& d = detection();
  // The pothole's centre is 0.9 m along the lane (north) from the patch's south edge.
  const std::vector<pave::IntervalSummary> s = pave::intervalSummaries(d, 0.5);
  ASSERT_EQ(s.size(), 4u); // profiles from 0 to 1.6 m
  std::size_t profiles = 0;
  for (const pave::IntervalSummary& i : s) {
    profiles += i.rutDepth.profiles;
    EXPECT_EQ(i.potholes, i.rutDepth.begin == 0.5 ? 1 : 0) << i.rutDepth.begin;
  }
  EXPECT_EQ(profiles, d.profiles.size());
  EXPECT_NEAR(s[1].potholeArea, d.segmentation.distresses[0].area, 1e-12);
  EXPECT_EQ(s[1].low + s[1].moderate + s[1].high, 1);
  const auto rows = parseCsv(pave::intervalsCsv(s));
  ASSERT_EQ(rows.size(), 5u);
  for (const auto& row : rows) EXPECT_EQ(row.size(), rows[0].size());
  EXPECT_THROW(pave::intervalSummaries(d, 0), pave::Error);
}

TEST(Report, SetFailingMidwayLeavesEarlierFilesWholeAndNoneOfTheRest) {
  pave::test::Scratch dir;
  const std::vector<std::string> names = pave::reportSetFiles({});
  // height.tif cannot be renamed into place: a directory (not empty) holds its name.
  std::filesystem::create_directories(dir / "height.tif" / "blocker");
  EXPECT_THROW(pave::writeReportSet(dir.path(), patch().cloud, detection(), "patch"), pave::Error);
  const auto failed = std::find(names.begin(), names.end(), "height.tif");
  ASSERT_NE(failed, names.end());
  for (auto it = names.begin(); it != failed; ++it)
    EXPECT_TRUE(std::filesystem::is_regular_file(dir / *it)) << *it;
  for (auto it = failed + 1; it != names.end(); ++it) EXPECT_FALSE(std::filesystem::exists(dir / *it)) << *it;
  EXPECT_NO_THROW(json::parse(std::ifstream(dir / "report.json")));
  for (const auto& e : std::filesystem::directory_iterator(dir.path()))
    EXPECT_NE(e.path().filename().string().front(), '.') << "temporary file left: " << e.path();
}

TEST(Report, WriterFailingMidFileLeavesNoFileOfThatName) {
  pave::test::Scratch dir;
  const std::string html = "<html>" + std::string(100000, 'x');
  EXPECT_THROW(pave::writeAtomically(dir / "report.html",
                                     [&](std::ostream& out) {
                                       out.write(html.data(), 50000);
                                       throw pave::Error("report", "report.html", {}, "interrupted");
                                     }),
               pave::Error);
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

} // namespace
