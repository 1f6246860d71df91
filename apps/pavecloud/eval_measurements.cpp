// pavecloud eval measurements REPORT.json --field FIELD.csv [--alpha 0.05] [--json]: the UAV paper's
// accuracy assessment (§4, eqs. 3–4, Tables 6–9) of a report's measurements against field tape.
#include "commands.hpp"

#include "pave/core.hpp"
#include "pave/eval.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace pave::cli {

namespace {

// Field CSV columns → the report's fields.
const std::vector<std::pair<std::string, std::string>> kQuantities = {
    {"perimeter_m", "perimeter_m"}, {"diameter_m", "diameter_m"}, {"length_m", "length_m"},
    {"depth_m", "max_depth_m"},     {"width_m", "width_m"},       {"area_m2", "area_m2"}};

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) {
    while (!cell.empty() && (cell.back() == ' ' || cell.back() == '\r')) cell.pop_back();
    while (!cell.empty() && cell.front() == ' ') cell.erase(cell.begin());
    out.push_back(cell);
  }
  return out;
}

struct FieldRow {
  int id = 0;
  double x = NAN, y = NAN;
  std::map<std::string, double> values; // by CSV column
  int line = 0;
};

std::vector<FieldRow> readField(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw Error("eval", file, {}, "cannot open the field CSV");
  std::string line;
  int lineNo = 0;
  std::vector<std::string> header;
  std::vector<FieldRow> rows;
  while (std::getline(in, line)) {
    ++lineNo;
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> cells = splitCsv(line);
    if (header.empty()) {
      header = cells;
      bool id = false, xy = false, any = false;
      for (const auto& h : header) {
        id = id || h == "id";
        xy = xy || h == "x";
        for (const auto& q : kQuantities) any = any || h == q.first;
      }
      if (!(id || xy))
        throw Error("eval", file, "line " + std::to_string(lineNo), "the header names neither id nor x, y");
      if (!any)
        throw Error(
            "eval", file, "line " + std::to_string(lineNo),
            "the header names no measurement (perimeter_m, diameter_m, length_m, depth_m, width_m, area_m2)");
      continue;
    }
    if (cells.size() != header.size())
      throw Error("eval", file, "line " + std::to_string(lineNo),
                  std::to_string(cells.size()) + " fields, the header has " + std::to_string(header.size()));
    FieldRow r;
    r.line = lineNo;
    for (std::size_t k = 0; k < cells.size(); ++k) {
      if (cells[k].empty()) continue; // not measured
      double v = 0;
      try {
        std::size_t used = 0;
        v = std::stod(cells[k], &used);
        if (used != cells[k].size()) throw std::invalid_argument("trailing");
      } catch (const std::exception&) {
        throw Error("eval", file, "line " + std::to_string(lineNo), "'" + cells[k] + "' is not a number");
      }
      if (header[k] == "id")
        r.id = static_cast<int>(v);
      else if (header[k] == "x")
        r.x = v;
      else if (header[k] == "y")
        r.y = v;
      else
        r.values[header[k]] = v;
    }
    rows.push_back(std::move(r));
  }
  if (rows.empty()) throw Error("eval", file, {}, "no field measurements");
  return rows;
}

struct MeasurementsOptions {
  std::string report, field;
  double alpha = 0.05, matchDistance = 1.0;
  bool json = false;
};

// Each field row's distress in the report (by id, or the nearest centroid within matchDistance) and
// the pairs (report, field) of every quantity both give; rows matching none are counted in unmatched.
std::vector<MeasurementPair> matchField(const std::vector<FieldRow>& rows, const nlohmann::json& distresses,
                                        double matchDistance, int& unmatched) {
  std::vector<MeasurementPair> pairs;
  for (const FieldRow& r : rows) {
    const nlohmann::json* best = nullptr;
    double bestDistance = std::numeric_limits<double>::infinity();
    for (const auto& d : distresses) {
      if (r.id != 0) {
        if (d.value("id", -1) == r.id) best = &d;
        continue;
      }
      const auto& c = d.at("centroid");
      const double dist = std::hypot(c[0].get<double>() - r.x, c[1].get<double>() - r.y);
      if (dist < bestDistance && dist <= matchDistance) bestDistance = dist, best = &d;
    }
    if (!best) {
      ++unmatched;
      continue;
    }
    for (const auto& [column, field] : kQuantities) {
      const auto v = r.values.find(column);
      if (v == r.values.end() || !best->contains(field) || !(*best)[field].is_number()) continue;
      pairs.push_back({column.substr(0, column.rfind('_')), best->value("id", 0),
                       (*best)[field].get<double>(), v->second});
    }
  }
  return pairs;
}

void printAccuracyJson(const MeasurementsOptions& opt, std::size_t rows, int unmatched,
                       const std::vector<MeasurementAccuracy>& acc) {
  nlohmann::ordered_json o;
  o["report"] = opt.report;
  o["field"] = opt.field;
  o["alpha"] = opt.alpha;
  o["matched_rows"] = rows - static_cast<std::size_t>(unmatched);
  o["unmatched_rows"] = unmatched;
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  const auto num = [](double v) {
    return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json();
  };
  for (const auto& a : acc)
    list.push_back({{"quantity", a.quantity},
                    {"n", a.n},
                    {"rmse", num(a.rmse)},
                    {"mean_absolute_error", num(a.meanAbsolute)},
                    {"mean_difference", num(a.test.meanDifference)},
                    {"t", num(a.test.t)},
                    {"dof", num(a.test.dof)},
                    {"p_value", num(a.test.pValue)},
                    {"t_critical", num(a.test.critical)},
                    {"reject_h0", a.test.reject}});
  o["quantities"] = list;
  std::cout << o.dump(2) << '\n';
}

void printAccuracyTable(const std::vector<MeasurementAccuracy>& acc) {
  fmt::print("{:<10} {:>4} {:>12} {:>12} {:>12} {:>8} {:>8} {:>8} {}\n", "quantity", "n", "RMSE", "mean |E|",
             "mean diff", "t", "t crit", "p", "H0 (mean diff = 0)");
  for (const auto& a : acc)
    fmt::print("{:<10} {:4} {:12.5f} {:12.5f} {:12.5f} {:8.3f} {:8.3f} {:8.4f} {}\n", a.quantity, a.n, a.rmse,
               a.meanAbsolute, a.test.meanDifference, a.test.t, a.test.critical, a.test.pValue,
               a.test.n < 2    ? "- (fewer than 2 pairs)"
               : a.test.reject ? "1 rejected"
                               : "0 not rejected");
}

void runEvalMeasurements(const MeasurementsOptions& opt, const Globals& globals) {
  std::ifstream in(opt.report);
  if (!in) throw Error("eval", opt.report, {}, "cannot open the report");
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.contains("distresses") || !j["distresses"].is_array())
    throw Error("eval", opt.report, {}, "not a pavecloud report (no \"distresses\" array)");
  const std::vector<FieldRow> rows = readField(opt.field);
  int unmatched = 0;
  const std::vector<MeasurementPair> pairs = matchField(rows, j["distresses"], opt.matchDistance, unmatched);
  const std::vector<MeasurementAccuracy> acc = measurementAccuracy(pairs, opt.alpha);
  if (opt.json) return printAccuracyJson(opt, rows.size(), unmatched, acc);
  printAccuracyTable(acc);
  globals.log() << "eval: " << rows.size() - static_cast<std::size_t>(unmatched) << " of " << rows.size()
                << " field rows matched a distress of the report (α = " << opt.alpha << ")\n";
}

} // namespace

void addEvalMeasurements(CLI::App& eval, const Globals& globals) {
  auto opt = std::make_shared<MeasurementsOptions>();
  CLI::App* cmd = eval.add_subcommand(
      "measurements", "Measurements of a REPORT.json against field data: RMSE (eq. 4) and the paired t-test");
  cmd->add_option("REPORT", opt->report, "REPORT.json of `pavecloud detect`")->required();
  cmd->add_option(
         "--field", opt->field,
         "CSV with a header: id (the report's) or x, y (matched to the nearest centroid), and any of "
         "perimeter_m, diameter_m, length_m, depth_m, width_m, area_m2")
      ->required();
  cmd->add_option("--alpha", opt->alpha, "significance level of the t-test")->capture_default_str();
  cmd->add_option("--match-distance", opt->matchDistance, "m, farthest centroid matched to an x, y row")
      ->capture_default_str();
  cmd->add_flag("--json", opt->json, "print JSON instead of a table");
  cmd->callback([opt, &globals] { runEvalMeasurements(*opt, globals); });
}

} // namespace pave::cli
