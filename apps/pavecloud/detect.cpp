// pavecloud detect CLOUD -o REPORT.json [--labels LABELS.ply] [--method auto|ransac-dbscan|verticality]
// [--up auto|x|-x|y|-y|z|-z]
#include "commands.hpp"

#include "pave/io.hpp"
#include "pave/pipeline.hpp"
#include "pave/report.hpp"

#include <fmt/format.h>

#include <iostream>
#include <map>
#include <memory>

namespace pave::cli {

namespace {

struct DetectOptions {
  std::string cloud, output, labels, reportDir;
  ReadOptions read;
  DetectParams params;
  std::optional<double> eps;
  int minPts = 0;
};

const std::map<std::string, DetectMethod> kMethods{{"auto", DetectMethod::Auto},
                                                   {"ransac-dbscan", DetectMethod::RansacDbscan},
                                                   {"verticality", DetectMethod::Verticality}};
const std::map<std::string, UpAxis> kUpAxes{
    {"auto", UpAxis::Auto}, {"x", UpAxis::PlusX}, {"-x", UpAxis::MinusX}, {"y", UpAxis::PlusY},
    {"-y", UpAxis::MinusY}, {"z", UpAxis::PlusZ}, {"-z", UpAxis::MinusZ}};
const std::map<std::string, SurfaceModel> kSurfaceModels{{"auto", SurfaceModel::Auto},
                                                         {"plane", SurfaceModel::Plane},
                                                         {"crowned", SurfaceModel::Crowned},
                                                         {"crown-line", SurfaceModel::CrownLine},
                                                         {"quadratic", SurfaceModel::Quadratic}};
const std::map<std::string, CandidateRule> kCandidateRules{
    {"depth", CandidateRule::Depth}, {"verticality-cdf", CandidateRule::VerticalityCdf}};

// The options of the method and of its steps; each default is its Params field's.
void addMethodOptions(CLI::App& cmd, DetectOptions& opt) {
  DetectParams& p = opt.params;
  addChoice(cmd, "--method", p.method, kMethods,
            "ransac-dbscan (RANSAC reference surface + silhouette-tuned DBSCAN + rut filter), verticality "
            "(UAV/SfM surveys: normals, road extraction, distress points, DBSCAN, bisquare depth) or auto "
            "(verticality for a cloud in a projected CRS or a scene with more than road in it)");
  addChoice(cmd, "--up", p.up, kUpAxes,
            "which axis is up: auto (z for a CRS; else from the dominant plane: a camera frame or a "
            "tilted scan such as a phone's y-up LiDAR is levelled) or the axis");
  addChoice(cmd, "--surface", p.ruts.reference.model, kSurfaceModels,
            "reference surface model: auto (a quadratic where the road is curved enough to show it, "
            "else the plane), plane, crowned, crown-line or quadratic");
  cmd.add_option("--candidate-depth", p.ruts.reference.candidateDepth,
                 "m, points deeper than this below the reference are candidates")
      ->capture_default_str();
  cmd.add_option("--eps", opt.eps, "m, DBSCAN Eps (default: chosen by the silhouette)");
  cmd.add_option("--min-pts", opt.minPts, "DBSCAN MinPts, with --eps");
  addChoice(
      cmd, "--candidates", p.uav.rule, kCandidateRules,
      "verticality: distress points by depth below the robust local surface, or by the CDF of verticality");
  cmd.add_option(
         "--cdf-probability", p.uav.cdfProbability,
         "verticality-cdf: the cumulative probability of the threshold (the intact share of the road)")
      ->capture_default_str();
  cmd.add_option(
      "--normal-radius", p.uav.normalRadius,
      fmt::format("m, verticality: normal radius (default {} spacings)", p.uav.normalRadiusSpacings));
  cmd.add_option("--straightedge", p.rutDepth.straightedge, "m, straightedge length")->capture_default_str();
  cmd.add_option("--interval", p.summary.interval, "m, length of the rut-depth summaries")
      ->capture_default_str();
}

void runDetect(DetectOptions& opt, const Globals& globals) {
  if (opt.output.empty() && opt.reportDir.empty())
    throw Error("detect", {}, {}, "give -o REPORT.json or --report-dir DIR");
  opt.read.attributes = false; // detection reads x, y, z alone, and LABELS.ply writes no others
  const PointCloud cloud = readInput(opt.cloud, opt.read, globals);
  DetectParams& p = opt.params;
  p.uav.reference.model = p.ruts.reference.model;
  if (opt.eps) { // --min-pts, else each path's own default MinPts
    p.ruts.dbscan = DbscanParams{*opt.eps, opt.minPts > 0 ? opt.minPts : p.ruts.fallbackMinPts};
    p.uav.dbscan = DbscanParams{*opt.eps, opt.minPts > 0 ? opt.minPts : DbscanParams{}.minPts};
  }
  Detection d;
  try {
    d = detectDistresses(cloud, p);
  } catch (const Error& e) {
    throw Error(e.stage(), opt.cloud, e.place(), e.message());
  }
  if (!opt.output.empty()) writeReport(opt.output, cloud, d, opt.cloud);
  if (!opt.reportDir.empty()) {
    ReportSetParams set;
    set.interval = p.summary.interval;
    writeReportSet(opt.reportDir, cloud, d, opt.cloud, set);
  }
  if (!opt.labels.empty()) writeLabels(opt.labels, cloud, d);
  globals.log() << "detect: " << d.orientationNote << "\n"
                << "detect: " << distressCounts(d.segmentation.distresses) << " in " << cloud.size()
                << " points (" << d.timings.total() << " s) → "
                << (opt.output.empty() ? opt.reportDir : opt.output) << '\n';
}

} // namespace

void addDetect(CLI::App& app, const Globals& globals) {
  auto opt = std::make_shared<DetectOptions>();
  CLI::App* cmd = app.add_subcommand("detect", "Find and measure ruts, potholes and cracks in a road cloud");
  cmd->add_option(
         "CLOUD", opt->cloud,
         "PLY, LAS, PCD or XYZ: a z-up section or survey, a camera frame, or a scan with another axis up")
      ->required();
  cmd->add_option("-o,--output", opt->output,
                  "REPORT.json: distresses, rut depths, timings (or --report-dir)");
  cmd->add_option(
      "--report-dir", opt->reportDir,
      "write the whole report set into DIR: report.json, labels.ply, CSV tables, GeoJSON, GeoPackage, "
      "GeoTIFF grids, PNG pictures, report.html");
  cmd->add_option("--labels", opt->labels,
                  "LABELS.ply: every input point with int class and int distress (invalid points: class -1)");
  addStrictFlag(*cmd, opt->read);
  addMethodOptions(*cmd, *opt);
  cmd->callback([opt, &globals] { runDetect(*opt, globals); });
}

} // namespace pave::cli
