// pavecloud info CLOUD [--json] [--strict]: point count, invalid points dropped, bounds, properties,
// density, CRS and its units, the reader's notes.
#include "commands.hpp"

#include "pave/io.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <iostream>
#include <memory>

namespace pave::cli {

namespace {

nlohmann::json infoJson(const std::string& file, const PointCloud& cloud, const CloudStats& s) {
  nlohmann::json j;
  j["file"] = file;
  j["points"] = s.points;
  j["dropped"] = {{"non_finite", cloud.dropped.nonFinite}, {"zero", cloud.dropped.zero}};
  j["coordinate_type"] = scalarTypeName(cloud.coordinateType);
  if (!s.bounds.empty()) {
    j["bounds"] = {{"min", {s.bounds.min.x(), s.bounds.min.y(), s.bounds.min.z()}},
                   {"max", {s.bounds.max.x(), s.bounds.max.y(), s.bounds.max.z()}}};
    j["density_per_m2"] = s.density;
    j["spacing_m"] = s.spacing;
    j["occupied_area_m2"] = s.occupiedArea;
  }
  nlohmann::json props = nlohmann::json::array();
  for (const auto& a : cloud.attributes)
    props.push_back({{"name", a.name}, {"type", scalarTypeName(a.type)}});
  j["properties"] = props;
  j["crs"] = cloud.crs.known() ? nlohmann::json{{"epsg", cloud.crs.epsg},
                                                {"wkt", cloud.crs.wkt},
                                                {"horizontal_unit_m", cloud.crs.horizontalUnit},
                                                {"vertical_unit_m", cloud.crs.verticalUnit}}
                               : nlohmann::json();
  j["notes"] = cloud.notes;
  return j;
}

void printInfo(std::ostream& out, const std::string& file, const PointCloud& cloud, const CloudStats& s) {
  const Crs& crs = cloud.crs;
  out << file << '\n';
  out << "  points       " << s.points << " (coordinates " << scalarTypeName(cloud.coordinateType) << ")\n";
  if (const DroppedPoints& d = cloud.dropped; d.count() > 0)
    out << "  dropped      " << d.count() << " invalid of " << cloud.inputPoints() << " in the file ("
        << d.nonFinite << " NaN/inf, " << d.zero << " at (0, 0, 0))\n";
  if (!s.bounds.empty()) {
    for (int axis = 0; axis < 3; ++axis)
      out << fmt::format("  bounds {}     {:.4f} .. {:.4f} m ({:.4f} m)\n", "xyz"[axis], s.bounds.min[axis],
                         s.bounds.max[axis], s.bounds.extent()[axis]);
    out << fmt::format("  density      {:.1f} points/m² on {:.3f} m² of the xy plane (spacing {:.2f} mm)\n",
                       s.density, s.occupiedArea, s.spacing * 1000);
  }
  out << "  properties   x y z";
  for (const auto& a : cloud.attributes) out << ' ' << a.name << ':' << scalarTypeName(a.type);
  out << '\n';
  out << "  crs          ";
  if (!crs.known()) out << "unknown";
  if (crs.epsg != 0) out << "EPSG:" << crs.epsg << ' ';
  if (!crs.wkt.empty()) out << crs.wkt.substr(0, 80) << (crs.wkt.size() > 80 ? "..." : "");
  out << '\n';
  if (crs.known()) {
    out << fmt::format("  crs units    {:.10g} m (x, y), {:.10g} m (z) per coordinate unit\n",
                       crs.horizontalUnit, crs.verticalUnit);
  }
  for (const std::string& note : cloud.notes) out << "  note         " << note << '\n';
}

} // namespace

void addInfo(CLI::App& app, const Globals&) {
  struct Options {
    std::string file;
    bool json = false;
    ReadOptions read;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd =
      app.add_subcommand("info", "Point count, bounds, properties with their types, density and CRS");
  cmd->add_option("CLOUD", opt->file, "point cloud (PLY, LAS, PCD or XYZ/TXT/CSV)")->required();
  cmd->add_flag("--json", opt->json, "print JSON instead of text");
  addStrictFlag(*cmd, opt->read);
  cmd->callback([opt] {
    // The dropped points and the reader's notes are part of what info prints, not said on stderr too.
    const PointCloud cloud = readCloud(opt->file, opt->read);
    const CloudStats stats = cloudStats(cloud);
    if (opt->json)
      std::cout << infoJson(opt->file, cloud, stats).dump(2) << '\n';
    else
      printInfo(std::cout, opt->file, cloud, stats);
  });
}

} // namespace pave::cli
