// pavecloud stitch FRAME... -o SECTION.ply [--poses POSES.json] [--method wavelet|fpfh|icp]
#include "commands.hpp"

#include "pave/io.hpp"
#include "pave/registration.hpp"
#include "pave/report.hpp"

#include <iostream>
#include <memory>

namespace pave::cli {

void addStitch(CLI::App& app, const Globals& globals) {
  struct Options {
    std::vector<std::string> frames;
    std::string output, poses;
    StitchParams params;
    ReadOptions read;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "stitch", "Register overlapping structured-light frames and stitch them into one section");
  cmd->add_option("FRAME", opt->frames, "camera frames in sweep order (z = range toward the road)")
      ->required();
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
    const std::vector<PointCloud> frames = readFrames(opt->frames, opt->read, globals, "stitch");
    const Stitched s = stitchFrames(frames, opt->params);
    std::vector<std::string> sectionFiles;
    for (std::size_t k = 0; k < s.sections.size(); ++k) sectionFiles.push_back(sectionFile(opt->output, k));
    for (std::size_t i = 1; i < frames.size(); ++i)
      if (!s.pairs[i].registered)
        std::cerr << "pavecloud: stitch: " << opt->frames[i] << ": not registered onto " << opt->frames[i - 1]
                  << ": " << s.pairs[i].reason << "; a new section starts here ("
                  << sectionFiles[static_cast<std::size_t>(s.sectionOf[i])] << ")\n";
    for (std::size_t k = 0; k < s.sections.size(); ++k)
      writePly(s.sections[k].cloud, sectionFiles[k], {.coordinates = ScalarType::Float32});
    if (!opt->poses.empty()) writePoses(opt->poses, opt->frames, sectionFiles, s);
    for (const std::string& note : s.notes) globals.log() << "stitch: " << note << '\n';
    globals.log() << "stitch: " << frames.size() << " frames → " << s.sections.size() << " section(s), "
                  << s.sections[0].cloud.size() << " points in " << sectionFiles[0] << " (" << s.times.total()
                  << " s)\n";
  });
}

} // namespace pave::cli
