// pavecloud survey FRAME... -o DIR: stitch, detect and the whole report set in one go.
#include "commands.hpp"
#include "progress.hpp"

#include "pave/io.hpp"
#include "pave/report.hpp"
#include "pave/report_set.hpp"
#include "pave/stitch.hpp"

#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>

namespace pave::cli {

namespace {
DetectParams sectionDetect() { // a stitched section is a z-up lane of road
  DetectParams p;
  p.method = DetectMethod::RansacDbscan;
  return p;
}
} // namespace

void addSurvey(CLI::App& app, const Globals& globals) {
  struct Options {
    std::vector<std::string> frames;
    std::string dir;
    StitchParams stitch;
    DetectParams detect = sectionDetect();
    ReadOptions read;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "survey", "Stitch camera frames, detect and measure the distresses, and write every report into DIR");
  cmd->add_option("FRAME", opt->frames, "camera frames in sweep order (z = range toward the road)")
      ->required();
  cmd->add_option("-o,--output", opt->dir, "output directory (created when missing)")->required();
  cmd->add_option("--method", opt->stitch.method, "registration, as pavecloud stitch --method")
      ->transform(choices(kRegistrationMethods))
      ->default_str("wavelet");
  cmd->add_option("--interval", opt->detect.summary.interval, "m, length of the per-interval summaries")
      ->capture_default_str();
  addStrictFlag(*cmd, opt->read);
  cmd->callback([opt, &globals] {
    namespace fs = std::filesystem;
    const Stopwatch start;
    const fs::path dir(opt->dir);
    ProgressBar bar("survey", globals.verbosity > 0);
    std::vector<PointCloud> frames;
    for (std::size_t i = 0; i < opt->frames.size(); ++i) {
      bar.show(0.1 * static_cast<double>(i) / static_cast<double>(opt->frames.size()),
               std::string("reading ").append(fs::path(opt->frames[i]).filename().string()));
      frames.push_back(readInput(opt->frames[i], opt->read, globals));
      if (frames.back().size() < 100)
        throw Error("survey", opt->frames[i], {}, "a frame needs at least 100 points");
    }
    bar.show(0.1, std::string("stitching ").append(std::to_string(frames.size())).append(" frames"));
    const Stitched s = stitchFrames(frames, opt->stitch);
    frames.clear();
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw Error("survey", dir.string(), {}, "cannot create the directory: " + ec.message());
    // Section k (from 0) goes to section.ply and DIR, or section-(k+1).ply and DIR/section-(k+1)/.
    const auto name = [](std::size_t k) {
      return k == 0 ? std::string("section") : "section-" + std::to_string(k + 1);
    };
    std::vector<std::string> sectionFiles;
    for (std::size_t k = 0; k < s.sections.size(); ++k)
      sectionFiles.push_back((dir / (name(k) + ".ply")).string());
    bar.show(0.5, "writing the section");
    for (std::size_t k = 0; k < s.sections.size(); ++k)
      writePly(s.sections[k].cloud, sectionFiles[k], {.coordinates = ScalarType::Float32});
    writePoses(dir / "poses.json", opt->frames, sectionFiles, s);
    std::map<DistressClass, int> count;
    std::size_t files = s.sections.size() + 1;
    const double share = 0.45 / static_cast<double>(s.sections.size());
    for (std::size_t k = 0; k < s.sections.size(); ++k) {
      const double base = 0.55 + share * static_cast<double>(k);
      bar.show(base, "detecting in " + name(k));
      Detection d;
      try {
        d = detectDistresses(s.sections[k].cloud, opt->detect);
      } catch (const Error& e) {
        throw Error(e.stage(), sectionFiles[k], e.place(), e.message());
      }
      for (const Distress& x : d.segmentation.distresses) ++count[x.cls];
      bar.show(base + 0.4 * share, "making the reports");
      ReportSetParams params;
      params.interval = opt->detect.summary.interval;
      files += writeReportSet(k == 0 ? dir : dir / name(k), s.sections[k].cloud, d, sectionFiles[k], params,
                              [&](std::size_t done, std::size_t total) {
                                bar.show(base + share * (0.5 + 0.5 * double(done) / double(total)),
                                         "writing reports");
                              })
                   .size();
    }
    bar.clear();
    for (std::size_t i = 1; i < s.pairs.size(); ++i)
      if (!s.pairs[i].registered)
        globals.log() << "survey: " << opt->frames[i] << ": not registered onto " << opt->frames[i - 1]
                      << ": " << s.pairs[i].reason << "; a new section starts here\n";
    globals.log() << "survey: " << opt->frames.size() << " frames → " << s.sections.size() << " section(s); "
                  << count[DistressClass::Rut] << " rut(s), " << count[DistressClass::Pothole]
                  << " pothole(s), " << count[DistressClass::Crack] << " crack(s); " << files << " files in "
                  << dir.string() << " (" << std::fixed << std::setprecision(1) << start.seconds()
                  << std::defaultfloat << " s)\n";
  });
}

} // namespace pave::cli
