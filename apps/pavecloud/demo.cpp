// pavecloud demo [-o DIR]: the embedded example survey, end to end — a synthetic structured-light
// frame sweep with its truth, stitched into a section, its distresses detected and measured, and a
// synthetic UAV road cloud in UTM.
#include "commands.hpp"

#include "pave/io.hpp"
#include "pave/pipeline.hpp"
#include "pave/registration.hpp"
#include "pave/report.hpp"
#include "pave/synth.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>

namespace pave::cli {

namespace {

// One step's line: what it made, and its time in a column.
void line(const std::string& what, double seconds) { fmt::print("  {:<72} {:6.2f} s\n", what, seconds); }

} // namespace

void addDemo(CLI::App& app, const Globals&) {
  auto dir = std::make_shared<std::string>("pavecloud-demo");
  CLI::App* cmd =
      app.add_subcommand("demo", "Run the embedded example survey end to end and write its outputs");
  cmd->add_option("-o,--output", *dir, "output directory")->capture_default_str();
  cmd->callback([dir] {
    namespace fs = std::filesystem;
    const fs::path out(*dir);
    fs::create_directories(out);
    const Stopwatch start;
    fmt::print("pavecloud demo → {}\n", out.string());

    // 1. A structured-light sweep across a lane with ruts, a pothole and a crack.
    Stopwatch t;
    synth::FrameSweepParams sweepParams;
    sweepParams.seed = 1;
    const synth::FrameSweep sweep = synth::makeFrameSweep(sweepParams);
    synth::writeFrameSweep(sweep, out / "frames");
    std::size_t points = 0;
    for (const auto& f : sweep.frames) points += f.cloud.size();
    line(fmt::format("synthetic sweep: {} frames of 640×512, {} points (frames/)", sweep.frames.size(),
                     points),
         t.seconds());

    // 2. Stitched into one levelled section.
    t.restart();
    std::vector<PointCloud> frames;
    std::vector<std::string> files;
    for (std::size_t i = 0; i < sweep.frames.size(); ++i) {
      files.push_back((out / "frames" / fmt::format("frame_{:03}.ply", i)).string());
      frames.push_back(readCloud(files.back()));
    }
    const Stitched stitched = stitchFrames(std::move(frames));
    std::vector<std::string> sectionFiles;
    for (std::size_t k = 0; k < stitched.sections.size(); ++k) {
      sectionFiles.push_back(sectionFile((out / "section.ply").string(), k));
      writePly(stitched.sections[k].cloud, sectionFiles.back(), {.coordinates = ScalarType::Float32});
    }
    writePoses(out / "poses.json", files, sectionFiles, stitched);
    std::size_t registered = 0;
    double worstRms = 0;
    for (std::size_t i = 1; i < stitched.pairs.size(); ++i) {
      registered += stitched.pairs[i].registered;
      worstRms = std::max(worstRms, stitched.pairs[i].icpRms);
    }
    line(fmt::format("stitched: {} of {} adjacent pairs registered, worst ICP RMS {:.3f} mm (section.ply)",
                     registered, stitched.pairs.size() - 1, worstRms * 1e3),
         t.seconds());

    // 3. Ruts, potholes and cracks in the section: RANSAC–DBSCAN, rut depth by straightedge and wire.
    t.restart();
    const PointCloud& section = stitched.sections[0].cloud;
    const Detection detection = detectDistresses(section);
    writeReportSet(out, section, detection, sectionFiles[0]);
    double deepest = 0;
    for (const Distress& d : detection.segmentation.distresses)
      if (d.cls == DistressClass::Rut) deepest = std::max(deepest, d.maxDepth);
    line(fmt::format(
             "detected: {} distresses, deepest rut {:.1f} mm (report.html, report.json, maps: report set)",
             detection.segmentation.distresses.size(), deepest * 1e3),
         t.seconds());

    // 4. A UAV photogrammetry road segment in UTM zone 37N.
    t.restart();
    synth::RoadParams roadParams;
    roadParams.length = 10.0;
    const synth::RoadSurvey road = synth::makeRoad(roadParams);
    synth::writeRoad(road, out / "road");
    const PointCloud back = readCloud(out / "road" / "road.las");
    const CloudStats s = cloudStats(back);
    line(fmt::format("synthetic UAV road: {} points, {:.0f} points/m² (road/road.las, EPSG:32637)", s.points,
                     s.density),
         t.seconds());
    fmt::print("  {} true distresses in the sweep, {} on the road (truth.json beside each)\n",
               sweep.distresses.size(), road.distresses.size());
    fmt::print("demo finished in {:.1f} s\n", start.seconds());
  });
}

} // namespace pave::cli
