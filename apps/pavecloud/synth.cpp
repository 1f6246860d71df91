// pavecloud synth frames|road|patch|section: synthetic pavements with exact ground truth (issue 3,
// docs/synth.md).
#include "commands.hpp"

#include "pave/synth.hpp"

#include <memory>
#include <optional>
#include <ostream>
#include <string>

namespace pave::cli {

namespace {

struct FramesOptions {
  synth::FrameSweepParams params;
  std::string output, scenario = std::string(synth::scenarioName(params.lane.scenario)), texture;
  bool variety = false;
};

struct RoadOptions {
  synth::RoadParams params;
  std::string output, format = "las", texture = std::string(synth::texturePresetName(params.texture)),
                      units = "m";
  bool variety = false;
};

// "smooth | dense | ... | worn", for the --texture options' help.
const std::string kTextures = [] {
  std::string s;
  for (const std::string& n : synth::texturePresetNames()) s += (s.empty() ? "" : " | ") + n;
  return s;
}();

struct PatchOptions {
  synth::PatchParams params;
  std::string output, sensor = std::string(synth::patchSensorName(params.sensor)), texture;
  std::optional<double> spacing, noise;
};

struct SectionOptions {
  synth::SectionParams params;
  std::string output, texture;
  std::optional<double> noise, dropout;
};

void addFrames(CLI::App& synthCmd, const Globals& globals) {
  auto o = std::make_shared<FramesOptions>();
  synth::FrameSweepParams& p = o->params;
  CLI::App* c = synthCmd.add_subcommand(
      "frames", "a hand-held structured-light sweep across a lane: frame_NNN.ply (camera frame, z = range), "
                "frame_NNN_labels.ply, poses.json, truth.json");
  c->add_option("-o,--output", o->output, "output directory (created)")->required();
  c->add_option("--seed", p.seed, "random seed; the same seed gives the same bytes")->capture_default_str();
  c->add_option("--scenario", o->scenario,
                "smooth | manhole | marking (the first paper's three scenes) | grating (a gully grating)")
      ->check(CLI::IsMember({"smooth", "manhole", "marking", "grating"}))
      ->capture_default_str();
  c->add_option("--texture", o->texture, kTextures + " (default: smooth for the smooth scenario, else dense)")
      ->check(CLI::IsMember(synth::texturePresetNames()));
  c->add_option("--texture-cell", p.lane.textureCell, "texture raster cell (m)")->capture_default_str();
  c->add_option("--lane-width", p.lane.width, "lane width (m)")->capture_default_str();
  c->add_option("--lane-length", p.lane.length, "lane length measured by the truth (m)")
      ->capture_default_str();
  c->add_option("--cross-slope", p.lane.crossSlope, "cross slope (m/m)")->capture_default_str();
  c->add_option("--grade", p.lane.grade, "longitudinal grade (m/m)")->capture_default_str();
  c->add_option("--ruts", p.lane.ruts, "rutted wheel paths (0, 1 or 2)")
      ->capture_default_str()
      ->check(CLI::Range(0, 2));
  c->add_option("--potholes", p.lane.potholes, "potholes (count)")->capture_default_str();
  c->add_option("--cracks", p.lane.cracks, "cracks (count)")->capture_default_str();
  c->add_option("--rut-depth-min", p.lane.ranges.rutDepthMin, "smallest rut depth drawn (m)")
      ->capture_default_str();
  c->add_option("--rut-depth-max", p.lane.ranges.rutDepthMax, "largest rut depth drawn (m)")
      ->capture_default_str();
  c->add_option("--rut-width-min", p.lane.ranges.rutWidthMin, "smallest rut width drawn (m)")
      ->capture_default_str();
  c->add_option("--rut-width-max", p.lane.ranges.rutWidthMax, "largest rut width drawn (m)")
      ->capture_default_str();
  c->add_option("--heave-chance", p.lane.ranges.heaveChance, "probability a rut has heave (0–1)")
      ->capture_default_str();
  c->add_option("--frames", p.sweep.frames, "frames in the sweep (count)")->capture_default_str();
  c->add_option("--overlap", p.sweep.overlap, "overlap of adjacent frames (fraction of a frame's width)")
      ->capture_default_str();
  c->add_option("--position-jitter", p.sweep.positionJitter, "σ of the camera position (m)")
      ->capture_default_str();
  c->add_option("--height-jitter", p.sweep.heightJitter, "σ of the working distance (m)")
      ->capture_default_str();
  c->add_option("--tilt-jitter", p.sweep.tiltJitter, "σ of roll and pitch (rad)")->capture_default_str();
  c->add_option("--yaw-jitter", p.sweep.yawJitter, "σ of yaw (rad)")->capture_default_str();
  c->add_option("--columns", p.camera.columns, "image columns (pixels)")->capture_default_str();
  c->add_option("--rows", p.camera.rows, "image rows (pixels)")->capture_default_str();
  c->add_option("--fov-x", p.camera.fovX, "horizontal field of view (rad)")->capture_default_str();
  c->add_option("--fov-y", p.camera.fovY, "vertical field of view (rad)")->capture_default_str();
  c->add_option("--distance", p.camera.workingDistance, "working distance above the road (m)")
      ->capture_default_str();
  c->add_option("--range-noise", p.camera.rangeNoise, "σ of the range (m)")->capture_default_str();
  c->add_option("--dropout", p.camera.dropout, "pixels lost at random (fraction)")->capture_default_str();
  c->add_option("--outliers", p.camera.outliers, "pixels returned as spikes (fraction)")
      ->capture_default_str();
  c->add_flag("--variety", o->variety,
              "draw the sweep from the seed: scenario, texture, slopes, the cover, grating or markings, the "
              "camera's tilt (up to 6°) and height (±50 mm), the overlap (25–60 %) and the frames that span "
              "the lane (options given explicitly still win)");
  c->callback([o, c, &globals] {
    const Stopwatch start;
    synth::FrameSweepParams params = o->params;
    if (o->variety) { // every drawn value, except where an option was given
      synth::FrameSweepParams drawn = synth::drawFrameSweep(params);
      if (c->count("--frames") > 0) drawn.sweep.frames = params.sweep.frames;
      if (c->count("--overlap") > 0) drawn.sweep.overlap = params.sweep.overlap;
      if (c->count("--distance") > 0) drawn.camera.workingDistance = params.camera.workingDistance;
      if (c->count("--cross-slope") > 0) drawn.lane.crossSlope = params.lane.crossSlope;
      if (c->count("--grade") > 0) drawn.lane.grade = params.lane.grade;
      params = drawn;
    }
    if (!o->variety || c->count("--scenario") > 0) params.lane.scenario = synth::parseScenario(o->scenario);
    if (!o->texture.empty()) params.lane.texture = synth::parseTexturePreset(o->texture);
    const synth::FrameSweep sweep = synth::makeFrameSweep(params);
    synth::writeFrameSweep(sweep, o->output);
    std::size_t points = 0;
    for (const auto& f : sweep.frames) points += f.cloud.size();
    globals.log() << "synth frames: " << sweep.frames.size() << " frames, " << points << " points, "
                  << sweep.distresses.size() << " distresses (" << synth::scenarioName(params.lane.scenario)
                  << ") -> " << o->output << " in " << start.seconds() << " s\n";
  });
}

void addRoad(CLI::App& synthCmd, const Globals& globals) {
  auto o = std::make_shared<RoadOptions>();
  synth::RoadParams& p = o->params;
  CLI::App* c = synthCmd.add_subcommand("road", "a UAV/SfM road cloud in WGS 84 / UTM or a US state plane in "
                                                "feet: road.las (or .ply), road_labels.ply, "
                                                "truth.json");
  c->add_option("-o,--output", o->output, "output directory (created)")->required();
  c->add_option("--seed", p.seed, "random seed; the same seed gives the same bytes")->capture_default_str();
  c->add_option("--format", o->format, "las | ply")
      ->check(CLI::IsMember({"las", "ply"}))
      ->capture_default_str();
  c->add_option("--spacing", p.spacing, "mean point spacing (m, the paper: 0.005–0.02)")
      ->capture_default_str();
  c->add_option("--length", p.length, "road length (m)")->capture_default_str();
  c->add_option("--width", p.width, "carriageway width (m)")->capture_default_str();
  c->add_option("--noise", p.noise, "σ of each coordinate (m, SfM: 0.002–0.005)")->capture_default_str();
  c->add_option("--grade", p.grade, "grade at the start (m/m)")->capture_default_str();
  c->add_option("--grade-end", p.gradeEnd, "grade at the end (m/m)")->capture_default_str();
  c->add_option("--superelevation", p.superelevation, "one-sided cross slope (m/m)")->capture_default_str();
  c->add_option("--texture", o->texture, kTextures)
      ->check(CLI::IsMember(synth::texturePresetNames()))
      ->capture_default_str();
  c->add_option("--texture-cell", p.textureCell, "texture raster cell (m)")->capture_default_str();
  c->add_option("--potholes-per-100m", p.potholesPer100m, "potholes per 100 m of road (count)")
      ->capture_default_str();
  c->add_option("--ruts-per-100m", p.rutsPer100m, "ruts per 100 m (count)")->capture_default_str();
  c->add_option("--cracks-per-100m", p.cracksPer100m, "cracks per 100 m (count)")->capture_default_str();
  c->add_option("--easting", p.easting, "easting of the road start (m)")->capture_default_str();
  c->add_option("--northing", p.northing, "northing of the road start (m)")->capture_default_str();
  c->add_option("--elevation", p.elevation, "elevation of the road start (m)")->capture_default_str();
  c->add_option("--azimuth", p.azimuth, "road direction, clockwise from grid north (rad)")
      ->capture_default_str();
  c->add_option("--utm-zone", p.utmZone, "WGS 84 / UTM zone, north (EPSG 32600 + zone)")
      ->capture_default_str()
      ->check(CLI::Range(1, 60));
  c->add_option(
       "--units", o->units,
       "m (WGS 84 / UTM) | ft (EPSG 2994, Oregon, international feet) | us-ft (EPSG 2903, New Mexico, US "
       "survey feet): the unit of x, y and z; measures stay in metres")
      ->check(CLI::IsMember({"m", "ft", "us-ft"}))
      ->capture_default_str();
  c->add_flag(
      "--variety", o->variety,
      "draw the road from the seed: grades, superelevation, noise, spacing, texture, kerbs, wall, verge, "
      "distress counts (options given explicitly still win)");
  c->callback([o, c, &globals] {
    const Stopwatch start;
    synth::RoadParams params = o->params;
    params.units = synth::parseLengthUnit(o->units);
    if (params.units != synth::LengthUnit::Metre) { // the state plane's start unless one is given
      const synth::RoadParams plane = synth::statePlaneRoad(params.units);
      if (c->count("--easting") == 0) params.easting = plane.easting;
      if (c->count("--northing") == 0) params.northing = plane.northing;
      if (c->count("--elevation") == 0) params.elevation = plane.elevation;
    }
    params.texture = synth::parseTexturePreset(o->texture);
    if (o->variety) { // every drawn value, except where an option was given
      synth::RoadParams drawn = synth::drawRoad(params);
      auto given = [&](const char* option, auto member) {
        if (c->count(option) > 0) drawn.*member = params.*member;
      };
      given("--spacing", &synth::RoadParams::spacing);
      given("--noise", &synth::RoadParams::noise);
      given("--grade", &synth::RoadParams::grade);
      given("--grade-end", &synth::RoadParams::gradeEnd);
      given("--superelevation", &synth::RoadParams::superelevation);
      given("--potholes-per-100m", &synth::RoadParams::potholesPer100m);
      given("--ruts-per-100m", &synth::RoadParams::rutsPer100m);
      given("--cracks-per-100m", &synth::RoadParams::cracksPer100m);
      given("--azimuth", &synth::RoadParams::azimuth);
      given("--texture", &synth::RoadParams::texture);
      params = drawn;
    }
    const synth::RoadSurvey road = synth::makeRoad(params);
    synth::writeRoad(road, o->output, o->format == "ply" ? synth::RoadFormat::Ply : synth::RoadFormat::Las);
    globals.log() << "synth road: " << road.cloud.size() << " points, " << road.distresses.size()
                  << " distresses, EPSG:" << road.cloud.crs.epsg << " -> " << o->output << " in "
                  << start.seconds() << " s\n";
  });
}

void addPatch(CLI::App& synthCmd, const Globals& globals) {
  auto o = std::make_shared<PatchOptions>();
  synth::PatchParams& p = o->params;
  CLI::App* c = synthCmd.add_subcommand(
      "patch",
      "one small scan of a patch of road as a real sensor writes it: patch.ply (or patch.las), truth.ply, "
      "truth.json");
  c->add_option("-o,--output", o->output, "output directory (created)")->required();
  c->add_option("--seed", p.seed, "random seed: draws everything; the same seed gives the same bytes")
      ->capture_default_str();
  c->add_option(
       "--sensor", o->sensor,
       "stereo (z-up height map) | depth-camera (camera frame, invalid (0, 0, 0)) | phone-lidar (y up, "
       "LAS 1.2) | organised (camera frame, row-major, invalid NaN)")
      ->check(CLI::IsMember({"stereo", "depth-camera", "phone-lidar", "organised"}))
      ->capture_default_str();
  c->add_option("--texture", o->texture, kTextures + " (default: drawn)")
      ->check(CLI::IsMember(synth::texturePresetNames()));
  c->add_option("--spacing", o->spacing, "sample spacing on the road (m; default: drawn for the sensor)");
  c->add_option("--noise", o->noise, "σ of the noise (m; default: drawn for the sensor)");
  c->add_option("--truth-cell", p.truth.cell, "truth integration cell (m)")->capture_default_str();
  c->callback([o, &globals] {
    const Stopwatch start;
    synth::PatchParams params = o->params;
    params.sensor = synth::parsePatchSensor(o->sensor);
    if (!o->texture.empty()) params.texture = synth::parseTexturePreset(o->texture);
    if (o->spacing) params.spacing = *o->spacing;
    if (o->noise) params.noise = *o->noise;
    const synth::Patch patch = synth::makePatch(params);
    synth::writePatch(patch, o->output);
    std::size_t truncated = 0;
    for (const auto& t : patch.distresses) truncated += t.truncated;
    globals.log() << "synth patch: " << o->sensor << ", " << patch.cloud.size() << " points, "
                  << patch.distresses.size() << " distresses (" << truncated << " cut by the border), "
                  << synth::texturePresetName(patch.draw.texture) << " -> " << o->output << " in "
                  << start.seconds() << " s\n";
  });
}

void addSection(CLI::App& synthCmd, const Globals& globals) {
  auto o = std::make_shared<SectionOptions>();
  synth::SectionParams& p = o->params;
  CLI::App* c = synthCmd.add_subcommand(
      "section",
      "a stitched-section-like z-up lane cloud at ~1 mm: section.ply, section_labels.ply, truth.json");
  c->add_option("-o,--output", o->output, "output directory (created)")->required();
  c->add_option("--seed", p.seed, "random seed; the same seed gives the same bytes")->capture_default_str();
  c->add_flag(
      "--variety", p.variety,
      "draw everything from the seed: texture, cross fall or crown, sag, swell, ruts, potholes, cracks, "
      "a manhole, a marking, noise, dropouts");
  c->add_option("--texture", o->texture, kTextures + " (default: dense, or drawn with --variety)")
      ->check(CLI::IsMember(synth::texturePresetNames()));
  c->add_option("--width", p.width, "lane width, across (m)")->capture_default_str();
  c->add_option("--length", p.length, "section length, along (m)")->capture_default_str();
  c->add_option("--spacing", p.spacing, "spacing of the jittered grid (m)")->capture_default_str();
  c->add_option("--noise", o->noise, "σ of z (m; default 0.0002, drawn 0.0001–0.0003 with --variety)");
  c->add_option("--dropout", o->dropout,
                "fraction of points lost (default 0.02, drawn 0.005–0.05 with --variety)");
  c->add_option("--texture-cell", p.textureCell, "texture raster cell (m)")->capture_default_str();
  c->callback([o, &globals] {
    const Stopwatch start;
    synth::SectionParams params = o->params;
    if (!o->texture.empty()) params.texture = synth::parseTexturePreset(o->texture);
    if (o->noise) params.noise = *o->noise;
    if (o->dropout) params.dropout = *o->dropout;
    const synth::Section section = synth::makeSection(params);
    synth::writeSection(section, o->output);
    globals.log() << "synth section: " << section.cloud.size() << " points, " << section.distresses.size()
                  << " distresses, " << synth::texturePresetName(section.draw.texture) << " -> " << o->output
                  << " in " << start.seconds() << " s\n";
  });
}

} // namespace

void addSynth(CLI::App& app, const Globals& globals) {
  CLI::App* s = app.add_subcommand(
      "synth", "make synthetic pavements and sensor scans with exact ground truth (docs/synth.md)");
  s->require_subcommand(1);
  addFrames(*s, globals);
  addRoad(*s, globals);
  addPatch(*s, globals);
  addSection(*s, globals);
}

} // namespace pave::cli
