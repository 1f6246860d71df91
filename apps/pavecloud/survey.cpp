// pavecloud survey FRAME... -o DIR: stitch, detect and the whole report set in one go.
#include "commands.hpp"
#include "progress.hpp"

#include "pave/io.hpp"
#include "pave/registration.hpp"
#include "pave/report.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <memory>

namespace pave::cli {

namespace {

DetectParams sectionDetect() { // a stitched section is a z-up lane of road
  DetectParams p;
  p.method = DetectMethod::RansacDbscan;
  return p;
}

struct SurveyOptions {
  std::vector<std::string> frames;
  std::string dir;
  StitchParams stitch;
  DetectParams detect = sectionDetect();
  ReadOptions read;
};

// Section k (from 0) goes to DIR/section.ply with its reports in DIR, or to DIR/section-(k+1).ply
// with its reports in DIR/section-(k+1)/.
std::filesystem::path reportDir(const std::filesystem::path& dir, std::size_t k) {
  return k == 0 ? dir : dir / std::filesystem::path(sectionFile("section", k));
}

// Detects in every section and writes its report set; returns the files written and adds each
// section's distresses to `found`.
std::size_t detectSections(const SurveyOptions& opt, const Stitched& s,
                           const std::vector<std::string>& sectionFiles, ProgressBar& bar,
                           std::vector<Distress>& found) {
  std::size_t files = 0;
  const double share = 0.45 / static_cast<double>(s.sections.size());
  for (std::size_t k = 0; k < s.sections.size(); ++k) {
    const double base = 0.55 + share * static_cast<double>(k);
    bar.show(base, "detecting in " + std::filesystem::path(sectionFiles[k]).stem().string());
    Detection d;
    try {
      d = detectDistresses(s.sections[k].cloud, opt.detect);
    } catch (const Error& e) {
      throw Error(e.stage(), sectionFiles[k], e.place(), e.message());
    }
    found.insert(found.end(), d.segmentation.distresses.begin(), d.segmentation.distresses.end());
    bar.show(base + 0.4 * share, "making the reports");
    ReportSetParams params;
    params.interval = opt.detect.summary.interval;
    files += writeReportSet(reportDir(opt.dir, k), s.sections[k].cloud, d, sectionFiles[k], params,
                            [&](std::size_t done, std::size_t total) {
                              bar.show(base + share * (0.5 + 0.5 * double(done) / double(total)),
                                       "writing reports");
                            })
                 .size();
  }
  return files;
}

void runSurvey(const SurveyOptions& opt, const Globals& globals) {
  namespace fs = std::filesystem;
  const Stopwatch start;
  const fs::path dir(opt.dir);
  ProgressBar bar("survey", globals.verbosity > 0);
  std::vector<PointCloud> frames = readFrames(opt.frames, opt.read, globals, "survey", [&](std::size_t i) {
    bar.show(0.1 * static_cast<double>(i) / static_cast<double>(opt.frames.size()),
             std::string("reading ").append(fs::path(opt.frames[i]).filename().string()));
  });
  bar.show(0.1, std::string("stitching ").append(std::to_string(frames.size())).append(" frames"));
  const Stitched s = stitchFrames(std::move(frames), opt.stitch);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error("survey", dir.string(), {}, "cannot create the directory: " + ec.message());
  std::vector<std::string> sectionFiles;
  for (std::size_t k = 0; k < s.sections.size(); ++k)
    sectionFiles.push_back(sectionFile((dir / "section.ply").string(), k));
  bar.show(0.5, "writing the section");
  for (std::size_t k = 0; k < s.sections.size(); ++k)
    writePly(s.sections[k].cloud, sectionFiles[k], {.coordinates = ScalarType::Float32});
  writePoses(dir / "poses.json", opt.frames, sectionFiles, s);
  std::vector<Distress> found;
  const std::size_t files = s.sections.size() + 1 + detectSections(opt, s, sectionFiles, bar, found);
  bar.clear();
  for (std::size_t i = 1; i < s.pairs.size(); ++i)
    if (!s.pairs[i].registered)
      globals.log() << "survey: " << opt.frames[i] << ": not registered onto " << opt.frames[i - 1] << ": "
                    << s.pairs[i].reason << "; a new section starts here\n";
  globals.log() << fmt::format("survey: {} frames → {} section(s); {}; {} files in {} ({:.1f} s)\n",
                               opt.frames.size(), s.sections.size(), distressCounts(found), files,
                               dir.string(), start.seconds());
}

} // namespace

void addSurvey(CLI::App& app, const Globals& globals) {
  auto opt = std::make_shared<SurveyOptions>();
  CLI::App* cmd = app.add_subcommand(
      "survey", "Stitch camera frames, detect and measure the distresses, and write every report into DIR");
  cmd->add_option("FRAME", opt->frames, "camera frames in sweep order (z = range toward the road)")
      ->required();
  cmd->add_option("-o,--output", opt->dir, "output directory (created when missing)")->required();
  addChoice(*cmd, "--method", opt->stitch.method, kRegistrationMethods,
            "registration, as pavecloud stitch --method");
  cmd->add_option("--interval", opt->detect.summary.interval, "m, length of the per-interval summaries")
      ->capture_default_str();
  addStrictFlag(*cmd, opt->read);
  cmd->callback([opt, &globals] { runSurvey(*opt, globals); });
}

} // namespace pave::cli
