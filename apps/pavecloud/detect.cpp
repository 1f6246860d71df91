// pavecloud detect CLOUD -o REPORT.json [--labels LABELS.ply] [--method auto|ransac-dbscan|verticality]
// [--up auto|x|-x|y|-y|z|-z]
#include "commands.hpp"

#include "pave/io.hpp"
#include "pave/pipeline.hpp"
#include "pave/report.hpp"
#include "pave/report_set.hpp"

#include <iostream>
#include <map>
#include <memory>

namespace pave::cli {

void addDetect(CLI::App& app, const Globals& globals) {
  struct Options {
    std::string cloud, output, labels, reportDir;
    ReadOptions read;
    DetectParams params;
    std::optional<double> eps;
    int minPts = 0;
  };
  auto opt = std::make_shared<Options>();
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
  const std::map<std::string, DetectMethod> methods{{"auto", DetectMethod::Auto},
                                                    {"ransac-dbscan", DetectMethod::RansacDbscan},
                                                    {"verticality", DetectMethod::Verticality}};
  cmd->add_option(
         "--method", opt->params.method,
         "ransac-dbscan (RANSAC reference surface + silhouette-tuned DBSCAN + rut filter), verticality "
         "(UAV/SfM surveys: normals, road extraction, distress points, DBSCAN, bisquare depth) or auto "
         "(verticality for a cloud in a projected CRS or a scene with more than road in it)")
      ->transform(choices(methods))
      ->default_str("auto");
  const std::map<std::string, UpAxis> ups{
      {"auto", UpAxis::Auto}, {"x", UpAxis::PlusX}, {"-x", UpAxis::MinusX}, {"y", UpAxis::PlusY},
      {"-y", UpAxis::MinusY}, {"z", UpAxis::PlusZ}, {"-z", UpAxis::MinusZ}};
  cmd->add_option("--up", opt->params.up,
                  "which axis is up: auto (z for a CRS; else from the dominant plane: a camera frame or a "
                  "tilted scan such as a phone's y-up LiDAR is levelled) or the axis")
      ->transform(choices(ups))
      ->default_str("auto");
  const std::map<std::string, SurfaceModel> models{{"auto", SurfaceModel::Auto},
                                                   {"plane", SurfaceModel::Plane},
                                                   {"crowned", SurfaceModel::Crowned},
                                                   {"crown-line", SurfaceModel::CrownLine},
                                                   {"quadratic", SurfaceModel::Quadratic}};
  cmd->add_option("--surface", opt->params.ruts.reference.model,
                  "reference surface model: auto (a quadratic where the road is curved enough to show it, "
                  "else the plane), plane, crowned, crown-line or quadratic")
      ->transform(choices(models))
      ->default_str("auto");
  cmd->add_option("--candidate-depth", opt->params.ruts.reference.candidateDepth,
                  "m, points deeper than this below the reference are candidates")
      ->capture_default_str();
  cmd->add_option("--eps", opt->eps, "m, DBSCAN Eps (default: chosen by the silhouette)");
  cmd->add_option("--min-pts", opt->minPts, "DBSCAN MinPts, with --eps");
  const std::map<std::string, CandidateRule> rules{{"depth", CandidateRule::Depth},
                                                   {"verticality-cdf", CandidateRule::VerticalityCdf}};
  cmd->add_option(
         "--candidates", opt->params.uav.rule,
         "verticality: distress points by depth below the robust local surface, or by the CDF of verticality")
      ->transform(choices(rules))
      ->default_str("depth");
  cmd->add_option(
         "--cdf-probability", opt->params.uav.cdfProbability,
         "verticality-cdf: the cumulative probability of the threshold (the intact share of the road)")
      ->capture_default_str();
  cmd->add_option("--normal-radius", opt->params.uav.normalRadius,
                  "m, verticality: normal radius (default 15 spacings)");
  cmd->add_option("--straightedge", opt->params.rutDepth.straightedge, "m, straightedge length")
      ->capture_default_str();
  cmd->add_option("--interval", opt->params.summary.interval, "m, length of the rut-depth summaries")
      ->capture_default_str();
  cmd->callback([opt, &globals] {
    if (opt->output.empty() && opt->reportDir.empty())
      throw Error("detect", {}, {}, "give -o REPORT.json or --report-dir DIR");
    const PointCloud cloud = readInput(opt->cloud, opt->read, globals);
    opt->params.uav.reference.model = opt->params.ruts.reference.model;
    if (opt->eps) opt->params.ruts.dbscan = DbscanParams{*opt->eps, opt->minPts > 0 ? opt->minPts : 10};
    if (opt->eps) opt->params.uav.dbscan = DbscanParams{*opt->eps, opt->minPts > 0 ? opt->minPts : 50};
    Detection d;
    try {
      d = detectDistresses(cloud, opt->params);
    } catch (const Error& e) {
      throw Error(e.stage(), opt->cloud, e.place(), e.message());
    }
    if (!opt->output.empty()) writeReport(opt->output, cloud, d, opt->cloud);
    if (!opt->reportDir.empty()) {
      ReportSetParams set;
      set.interval = opt->params.summary.interval;
      writeReportSet(opt->reportDir, cloud, d, opt->cloud, set);
    }
    if (!opt->labels.empty()) writeLabels(opt->labels, cloud, d);
    std::map<DistressClass, int> count;
    for (const Distress& x : d.segmentation.distresses) ++count[x.cls];
    globals.log() << "detect: " << d.orientationNote << "\n"
                  << "detect: " << count[DistressClass::Rut] << " rut(s), " << count[DistressClass::Pothole]
                  << " pothole(s), " << count[DistressClass::Crack] << " crack(s) in " << cloud.size()
                  << " points (" << d.timings.total() << " s) → "
                  << (opt->output.empty() ? opt->reportDir : opt->output) << '\n';
  });
}

} // namespace pave::cli
