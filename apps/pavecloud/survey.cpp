// pavecloud survey FRAME... -o DIR: stitch, detect and the whole report set in one go.
#include "commands.hpp"
#include "progress.hpp"

#include "pave/batch.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <memory>

namespace pave::cli {

namespace {

struct SurveyOptions {
  std::vector<std::string> frames;
  std::string dir;
  SurveyParams params;
  ReadOptions read;
};

void runSurvey(const SurveyOptions& opt, const Globals& globals) {
  namespace fs = std::filesystem;
  const Stopwatch start;
  ProgressBar bar("survey", globals.verbosity > 0);
  std::vector<PointCloud> frames = readFrames(opt.frames, opt.read, globals, "survey", [&](std::size_t i) {
    bar.show(0.1 * static_cast<double>(i) / static_cast<double>(opt.frames.size()),
             std::string("reading ").append(fs::path(opt.frames[i]).filename().string()));
  });
  const SweepSurvey s = surveySweep(std::move(frames), opt.frames, opt.dir, opt.params,
                                    [&](double f, const std::string& what) { bar.show(f, what); });
  bar.clear();
  for (std::size_t i = 1; i < s.pairs.size(); ++i)
    if (!s.pairs[i].registered)
      globals.log() << "survey: " << opt.frames[i] << ": not registered onto " << opt.frames[i - 1] << ": "
                    << s.pairs[i].reason << "; a new section starts here\n";
  globals.log() << fmt::format("survey: {} frames → {} section(s); {}; {} files in {} ({:.1f} s)\n",
                               opt.frames.size(), s.sectionFiles.size(), distressCounts(s.distresses),
                               s.files, opt.dir, start.seconds());
}

} // namespace

void addSurvey(CLI::App& app, const Globals& globals) {
  auto opt = std::make_shared<SurveyOptions>();
  CLI::App* cmd = app.add_subcommand(
      "survey", "Stitch camera frames, detect and measure the distresses, and write every report into DIR");
  cmd->add_option("FRAME", opt->frames, "camera frames in sweep order (z = range toward the road)")
      ->required();
  cmd->add_option("-o,--output", opt->dir, "output directory (created when missing)")->required();
  addChoice(*cmd, "--method", opt->params.stitch.method, kRegistrationMethods,
            "registration, as pavecloud stitch --method");
  cmd->add_option("--interval", opt->params.detect.summary.interval,
                  "m, length of the per-interval summaries")
      ->capture_default_str();
  addStrictFlag(*cmd, opt->read);
  cmd->callback([opt, &globals] { runSurvey(*opt, globals); });
}

} // namespace pave::cli
