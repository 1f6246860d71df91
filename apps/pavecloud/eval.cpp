// pavecloud eval registration|segmentation|...: scores against ground truth.
//
// `eval` is a parent command; each kind of score is one subcommand added by its own function below
// (registration, segmentation; measurements later), sharing the helpers at the top.
#include "commands.hpp"

#include "pave/eval.hpp"
#include "pave/io.hpp"
#include "pave/pipeline.hpp"
#include "pave/report.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

namespace pave::cli {

namespace {

namespace fs = std::filesystem;

// NaN (no value) as JSON null.
nlohmann::ordered_json number(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json();
}

// `v · scale` right-aligned in `width` characters with 3 decimals, or "-" when it has no value.
std::string field(double v, double scale = 1e3, int width = 9) {
  return std::isfinite(v) ? fmt::format("{:{}.3f}", scale * v, width) : fmt::format("{:>{}}", "-", width);
}

// ---------------------------------------------------------------------------------------------
// eval registration

nlohmann::ordered_json registrationJson(const RegistrationErrors& r, const RegistrationEvalParams& p) {
  nlohmann::ordered_json pairs = nlohmann::ordered_json::array();
  for (const PairError& e : r.pairs)
    pairs.push_back({{"frame", e.frame},
                     {"reference", e.frame - 1},
                     {"registered", e.registered},
                     {"success", e.success},
                     {"points", e.points},
                     {"overlap", e.overlap},
                     {"p_p_mean_m", number(e.pointToPoint)},
                     {"p_p_max_m", number(e.pointToPointMax)},
                     {"p_pl_mean_m", number(e.pointToPlane)},
                     {"p_pl_median_m", number(e.pointToPlaneMedian)},
                     {"p_pl_truth_m", number(e.pointToPlaneTruth)},
                     {"rotation_error_rad", number(e.rotationError)}});
  nlohmann::ordered_json sections = nlohmann::ordered_json::array();
  for (const SectionError& s : r.sections)
    sections.push_back({{"section", s.section},
                        {"frames", s.frames},
                        {"points", s.points},
                        {"mean_m", number(s.mean)},
                        {"max_m", number(s.max)}});
  const RegistrationSummary& s = r.summary;
  return {{"schema", "pavecloud.eval.registration/1"},
          {"params",
           {{"overlap_radius_m", p.overlapRadius},
            {"plane_neighbours", p.planeNeighbours},
            {"max_points", p.maxPoints},
            {"success_distance_m", p.successDistance}}},
          {"pairs", pairs},
          {"sections", sections},
          {"summary",
           {{"pairs", s.pairs},
            {"registered", s.registered},
            {"succeeded", s.succeeded},
            {"registered_fraction", number(s.registeredFraction)},
            {"success_fraction", number(s.successFraction)},
            {"p_p_mean_m", number(s.meanPointToPoint)},
            {"p_pl_mean_m", number(s.meanPointToPlane)},
            {"p_pl_truth_mean_m", number(s.meanPointToPlaneTruth)},
            {"p_p_max_m", number(s.maxPointToPoint)},
            {"worst_pair", s.worstPair >= 0 ? nlohmann::ordered_json(s.worstPair) : nlohmann::ordered_json()},
            {"worst_p_p_mean_m", number(s.worstPointToPoint)},
            {"section_mean_m", number(s.sectionMean)},
            {"section_max_m", number(s.sectionMax)}}}};
}

void printRegistration(std::ostream& out, const RegistrationErrors& r,
                       const std::vector<std::string>& files) {
  out << "pair      registered  overlap   points  P-P mean   P-P max P-Pl mean P-Pl floor   rotation\n"
         "                                              mm        mm        mm         mm       mrad\n";
  for (const PairError& e : r.pairs) {
    out << fmt::format("{:3} → {:<3} {:<11} {:6.1f} % {:7} ", e.frame - 1, e.frame,
                       e.registered ? (e.success ? "yes" : "yes (fail)") : "no", 100 * e.overlap, e.points)
        << field(e.pointToPoint) << ' ' << field(e.pointToPointMax) << ' ' << field(e.pointToPlane) << ' '
        << field(e.pointToPlaneTruth, 1e3, 10) << "  " << field(e.rotationError, 1e3, 10) << '\n';
  }
  for (const SectionError& s : r.sections) {
    out << "section " << s.section << " (frames";
    for (int f : s.frames) out << ' ' << f;
    out << "): aligned to the truth, mean " << field(s.mean, 1e3, 0) << " mm, max " << field(s.max, 1e3, 0)
        << " mm\n";
  }
  const RegistrationSummary& s = r.summary;
  out << fmt::format("{} of {} pairs registered, {} within the success distance ({:.0f} %)\n", s.registered,
                     s.pairs, s.succeeded, s.pairs ? 100 * s.successFraction : 0.0);
  out << "mean P-P " << field(s.meanPointToPoint, 1e3, 0) << " mm, mean P-Pl "
      << field(s.meanPointToPlane, 1e3, 0) << " mm (floor with the true motion "
      << field(s.meanPointToPlaneTruth, 1e3, 0) << " mm), max P-P " << field(s.maxPointToPoint, 1e3, 0)
      << " mm";
  if (s.worstPair >= 0)
    out << "; worst pair " << s.worstPair - 1 << " → " << s.worstPair << " ("
        << files[static_cast<std::size_t>(s.worstPair)] << ", " << field(s.worstPointToPoint, 1e3, 0)
        << " mm)";
  out << '\n';
}

void addRegistration(CLI::App& eval, const Globals& globals) {
  struct Options {
    std::string poses, truth;
    std::vector<std::string> frames;
    bool json = false;
    RegistrationEvalParams params;
    ReadOptions read;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = eval.add_subcommand(
      "registration",
      "Score a stitch's POSES.json against true poses: P-P and P-Pl per adjacent pair "
      "(structured-light paper §3.2), and each section's error after aligning it to the truth");
  cmd->add_option("--poses", opt->poses, "POSES.json of `pavecloud stitch` (raw frame → section)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--truth", opt->truth,
                  "true poses (raw frame → lane): a `pavecloud synth frames` directory or its poses.json")
      ->required()
      ->check(CLI::ExistingPath);
  cmd->add_option("FRAME", opt->frames, "the frames, in sweep order (default: the \"file\"s of POSES.json)");
  cmd->add_flag("--json", opt->json, "print JSON instead of a table");
  addStrictFlag(*cmd, opt->read);
  cmd->add_option("--overlap-radius", opt->params.overlapRadius,
                  "m, a point is in the overlap when the other frame has a point this near (by the truth)")
      ->capture_default_str();
  cmd->add_option("--neighbours", opt->params.planeNeighbours,
                  "points of the reference frame per local plane")
      ->check(CLI::Range(3, 64))
      ->capture_default_str();
  cmd->add_option("--max-points", opt->params.maxPoints, "points of each frame evaluated per pair (0: all)")
      ->capture_default_str();
  cmd->add_option("--success", opt->params.successDistance,
                  "m, a registered pair succeeds at this mean P-P or less")
      ->capture_default_str();
  cmd->callback([opt, &globals] {
    const PosesFile estimated = readPosesFile(opt->poses);
    const fs::path truthFile =
        fs::is_directory(opt->truth) ? fs::path(opt->truth) / "poses.json" : fs::path(opt->truth);
    if (!fs::exists(truthFile)) throw Error("eval", truthFile.string(), {}, "no such file");
    const std::vector<RigidTransform> truth = readPoses(truthFile);
    std::vector<std::string> files = opt->frames.empty() ? estimated.files : opt->frames;
    if (files.size() != estimated.transforms.size())
      throw Error("eval", opt->poses, {},
                  std::to_string(estimated.transforms.size()) + " poses for " + std::to_string(files.size()) +
                      " frames");
    if (truth.size() != files.size())
      throw Error("eval", truthFile.string(), {},
                  std::to_string(truth.size()) + " true poses for " + std::to_string(files.size()) +
                      " frames");
    std::vector<PointCloud> frames;
    for (const std::string& f : files) {
      if (f.empty())
        throw Error("eval", opt->poses, {}, "a frame has no \"file\"; name the frames on the command line");
      frames.push_back(readInput(f, opt->read, globals));
      globals.log() << "eval: read " << f << " (" << frames.back().size() << " points)\n";
    }
    const RegistrationErrors r =
        registrationErrors(frames, {estimated.transforms, estimated.sectionOf}, truth, opt->params);
    if (opt->json)
      std::cout << registrationJson(r, opt->params).dump(2) << '\n';
    else
      printRegistration(std::cout, r, files);
  });
}

// ---------------------------------------------------------------------------------------------
// eval segmentation

std::string className(int cls) {
  if (cls >= -1 && cls <= 3) return std::string(distressClassName(static_cast<DistressClass>(cls)));
  return "class " + std::to_string(cls);
}

nlohmann::ordered_json classJson(const ClassScore& c) {
  return {{"class", c.cls},
          {"name", className(c.cls)},
          {"truth", c.truth},
          {"predicted", c.predicted},
          {"tp", c.truePositives},
          {"fp", c.falsePositives},
          {"fn", c.falseNegatives},
          {"precision", number(c.precision)},
          {"recall", number(c.recall)},
          {"f1", number(c.f1)},
          {"iou", number(c.iou)}};
}

nlohmann::ordered_json segmentationJson(const SegmentationScores& s, const std::string& labels,
                                        const std::string& truth) {
  nlohmann::ordered_json classes = nlohmann::ordered_json::array(), values = nlohmann::ordered_json::array();
  for (const ClassScore& c : s.classes) {
    classes.push_back(classJson(c));
    values.push_back(c.cls);
  }
  return {{"schema", "pavecloud.eval.segmentation/1"},
          {"labels", labels},
          {"truth", truth},
          {"points", s.points},
          {"accuracy", number(s.accuracy)},
          {"macro_f1", number(s.macroF1)},
          {"positive", classJson(s.positive)},
          {"classes", classes},
          {"confusion", {{"classes", values}, {"truth_by_predicted", s.confusion}}}};
}

void printSegmentation(std::ostream& out, const SegmentationScores& s) {
  const auto ratio = [](double v) { return field(v, 1.0, 9); };
  out << "class          truth  predicted         TP         FP         FN precision    recall        F1     "
         "  IoU\n";
  for (const ClassScore& c : s.classes) {
    out << fmt::format("{:<9} {:10} {:10} {:10} {:10} {:10} ", className(c.cls), c.truth, c.predicted,
                       c.truePositives, c.falsePositives, c.falseNegatives)
        << ratio(c.precision) << ' ' << ratio(c.recall) << ' ' << ratio(c.f1) << ' ' << ratio(c.iou) << '\n';
  }
  const ClassScore& p = s.positive;
  out << className(p.cls) << " against the rest (§3.3.1): precision " << field(p.precision, 1.0, 0)
      << ", recall " << field(p.recall, 1.0, 0) << ", F1 " << field(p.f1, 1.0, 0) << "; accuracy "
      << field(s.accuracy, 1.0, 0) << ", macro F1 " << field(s.macroF1, 1.0, 0) << " over " << s.points
      << " points\n";
}

// The two files' invalid points must be the same input points, or the kept points are not paired.
void checkSameDropped(const PointCloud& labels, const PointCloud& truth, const std::string& labelsFile,
                      const std::string& truthFile) {
  const std::vector<std::uint64_t>& a = labels.dropped.index;
  const std::vector<std::uint64_t>& b = truth.dropped.index;
  if (a == b) return;
  const auto [ia, ib] = std::mismatch(a.begin(), a.end(), b.begin(), b.end());
  const std::uint64_t at =
      std::min(ia == a.end() ? labels.inputPoints() : *ia, ib == b.end() ? truth.inputPoints() : *ib);
  throw Error("eval", truthFile, "point " + std::to_string(at),
              "the invalid points differ from " + labelsFile + "'s (" + std::to_string(b.size()) +
                  " against " + std::to_string(a.size()) +
                  " dropped; the first difference here): not the same points");
}

void addSegmentation(CLI::App& eval, const Globals& globals) {
  struct Options {
    std::string labels, truth, attribute = "class", truthAttribute;
    bool json = false, ignoreXyz = false;
    double tolerance = 0.001;
    SegmentationEvalParams params;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = eval.add_subcommand(
      "segmentation",
      "Score a LABELS.ply against true labels point by point: precision, recall and F1 of the rut class "
      "against the rest and of every class (structured-light paper §3.3.1)");
  cmd->add_option("LABELS", opt->labels, "LABELS.ply of `pavecloud detect` (int class per point)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--truth", opt->truth,
                  "the true labels of the same points in the same order (e.g. frame_000_labels.ply of "
                  "`pavecloud synth frames`)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_flag("--json", opt->json, "print JSON instead of a table");
  cmd->add_option("--attribute", opt->attribute, "the class attribute of LABELS")->capture_default_str();
  cmd->add_option("--truth-attribute", opt->truthAttribute,
                  "the class attribute of the truth (default: --attribute)");
  cmd->add_option("--positive", opt->params.positive, "the class scored against the rest (1: rut)")
      ->capture_default_str();
  cmd->add_option("--xyz-tolerance", opt->tolerance,
                  "m, the two files' points must agree this closely (the same points in the same order)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_flag("--ignore-xyz", opt->ignoreXyz,
                "do not compare the coordinates (only the point order counts)");
  cmd->callback([opt, &globals] {
    // Invalid input points (LABELS.ply keeps them, class -1) are dropped from both and not scored;
    // both files must have them at the same places.
    const PointCloud labels = readInput(opt->labels, {}, globals);
    const PointCloud truth = readInput(opt->truth, {}, globals);
    globals.log() << "eval: read " << opt->labels << " (" << labels.size() << " points) and " << opt->truth
                  << " (" << truth.size() << " points)\n";
    checkSameDropped(labels, truth, opt->labels, opt->truth);
    if (labels.size() != truth.size())
      throw Error("eval", opt->truth, {},
                  std::to_string(truth.size()) + " points for the " + std::to_string(labels.size()) + " of " +
                      opt->labels + ": not the same points");
    if (!opt->ignoreXyz)
      for (std::size_t i = 0; i < labels.size(); ++i) {
        const double d = (labels.world(i) - truth.world(i)).norm();
        if (!(d <= opt->tolerance))
          throw Error("eval", opt->truth, "point " + std::to_string(i),
                      "is " + std::to_string(d) + " m from the same point of " + opt->labels +
                          ": not the same points in the same order (--ignore-xyz to compare anyway)");
      }
    const auto read = [](const PointCloud& c, const std::string& file, const std::string& name) {
      try {
        return labelsOf(c, name);
      } catch (const Error& e) {
        throw Error(e.stage(), file, e.place(), e.message());
      }
    };
    const std::vector<int> predicted = read(labels, opt->labels, opt->attribute);
    const std::vector<int> trueLabels =
        read(truth, opt->truth, opt->truthAttribute.empty() ? opt->attribute : opt->truthAttribute);
    const SegmentationScores s = segmentationScores(predicted, trueLabels, opt->params);
    if (opt->json)
      std::cout << segmentationJson(s, opt->labels, opt->truth).dump(2) << '\n';
    else
      printSegmentation(std::cout, s);
  });
}

} // namespace

void addEval(CLI::App& app, const Globals& globals) {
  CLI::App* eval = app.add_subcommand("eval", "Scores against ground truth (see the subcommands)");
  eval->require_subcommand(1);
  addRegistration(*eval, globals);
  addSegmentation(*eval, globals);
  addEvalMeasurements(*eval, globals); // eval_measurements.cpp
}

} // namespace pave::cli
