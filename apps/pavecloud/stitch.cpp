// pavecloud stitch FRAME... | --follow DIR -o SECTION.ply [--poses POSES.json] [--method wavelet|fpfh|icp]
#include "commands.hpp"

#include "pave/io.hpp"
#include "pave/registration.hpp"
#include "pave/report.hpp"

#include <iostream>
#include <memory>

namespace pave::cli {

namespace {

// The sections, their refusals on stderr, POSES.json and the summary line.
void writeStitched(const Stitched& s, const std::vector<std::string>& frameFiles, const std::string& output,
                   const std::string& poses, const Globals& globals, bool refusalsSaid) {
  std::vector<std::string> sectionFiles;
  for (std::size_t k = 0; k < s.sections.size(); ++k) sectionFiles.push_back(sectionFile(output, k));
  for (std::size_t i = 1; i < frameFiles.size() && !refusalsSaid; ++i)
    if (!s.pairs[i].registered)
      std::cerr << notRegisteredLine(frameFiles[i], frameFiles[i - 1], s.pairs[i].reason,
                                     sectionFiles[static_cast<std::size_t>(s.sectionOf[i])]);
  for (std::size_t k = 0; k < s.sections.size(); ++k)
    writePly(s.sections[k].cloud, sectionFiles[k], {.coordinates = ScalarType::Float32});
  if (!poses.empty()) writePoses(poses, frameFiles, sectionFiles, s);
  for (const std::string& note : s.notes) globals.log() << "stitch: " << note << '\n';
  globals.log() << "stitch: " << frameFiles.size() << " frames → " << s.sections.size() << " section(s), "
                << s.sections[0].cloud.size() << " points in " << sectionFiles[0] << " (" << s.times.total()
                << " s)\n";
}

} // namespace

void addStitch(CLI::App& app, const Globals& globals) {
  struct Options {
    std::vector<std::string> frames;
    std::string output, poses;
    StitchParams params;
    ReadOptions read;
    FollowOptions follow;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "stitch", "Register overlapping structured-light frames and stitch them into one section");
  CLI::Option* frames =
      cmd->add_option("FRAME", opt->frames, "camera frames in sweep order (z = range toward the road)");
  CLI::Option* follow =
      cmd->add_option("--follow", opt->follow.dir,
                      "take the frames from DIR as a camera writes them (in name order), registering each "
                      "as it comes; the sweep ends --idle seconds after the last frame, or on Ctrl-C")
          ->excludes(frames)
          ->type_name("DIR");
  frames->excludes(follow);
  cmd->add_option("--pattern", opt->follow.pattern, "--follow: the frames' file names (a glob)")
      ->capture_default_str()
      ->type_name("GLOB");
  cmd->add_option("--idle", opt->follow.idle,
                  "--follow: seconds without a new frame that end the sweep (and after which a frame "
                  "that does not read whole is refused)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber)
      ->type_name("SECONDS");
  cmd->add_option("-o,--output", opt->output, "the stitched, levelled section (PLY, z up, metres)")
      ->required();
  cmd->add_option("--poses", opt->poses, "write POSES.json: each frame's raw → section transform");
  addChoice(*cmd, "--method", opt->params.method, kRegistrationMethods,
            "registration: wavelet (texture features + SVD + ICP; pavecloud), fpfh (FPFH + RANSAC + ICP, as "
            "Open3D) or icp (ICP from the identity)");
  cmd->add_option("--cell", opt->params.raster.cell, "raster cell, m")->capture_default_str();
  addStrictFlag(*cmd, opt->read);
  cmd->add_option(
         "--fpfh-iterations", opt->params.fpfh.ransac.iterations,
         "RANSAC samples of --method fpfh (Open3D's tutorial value; 10 000 000 registers more pairs)")
      ->capture_default_str();
  cmd->callback([opt, &globals] {
    if (!opt->follow.dir.empty()) {
      const Followed f = followSweep(opt->follow, opt->params, opt->read, globals);
      writeStitched(f.stitched, f.files, opt->output, opt->poses, globals, true);
      return;
    }
    if (opt->frames.empty()) throw Error("stitch", {}, {}, "no frames: name them, or --follow DIR");
    writeStitched(stitchFrames(readFrames(opt->frames, opt->read, globals, "stitch"), opt->params),
                  opt->frames, opt->output, opt->poses, globals, false);
  });
}

} // namespace pave::cli
