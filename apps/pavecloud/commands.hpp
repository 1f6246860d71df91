// The pavecloud subcommands: each file apps/pavecloud/<command>.cpp adds one to the app.
// A subcommand's callback does its work and throws pave::Error on failure; main() prints the
// one-line reason on stderr and exits non-zero.
#pragma once

#include "pave/io.hpp"
#include "pave/measure.hpp"
#include "pave/registration.hpp"

#include <CLI/CLI.hpp>

#include <functional>
#include <iosfwd>
#include <map>
#include <string>
#include <vector>

namespace pave::cli {

// Options shared by every subcommand.
struct Globals {
  int verbosity = 1;         // 0 with -q, 1 by default, 2 with -v
  std::ostream& log() const; // std::cerr when verbosity > 0, else a sink
};

// Adds --strict: refuse a cloud with invalid points instead of dropping them.
void addStrictFlag(CLI::App& cmd, ReadOptions& options);

// Reads a cloud as every command does: invalid points dropped (refused with --strict), saying on the
// log how many in one line ("read: FILE: 12 invalid points dropped (...); 9988 kept"), and the reader's
// notes one a line ("read: FILE: header bounds ...").
PointCloud readInput(const std::string& file, const ReadOptions& options, const Globals& globals);
// The reader's lines about a cloud read from `file` (what readInput logs): its dropped points and its
// notes.
std::string readLines(const PointCloud& cloud, const std::string& file);

// Refuses a camera frame of fewer than 100 points (pave::Error of `command`, naming the frame).
void requireFramePoints(const PointCloud& frame, const std::string& file, const std::string& command);

// A sweep's frames, each read as readInput (side by side, their lines and the first error in order);
// a frame of fewer than 100 points is refused (requireFramePoints).
// onFrame(i), when given, is called as frame i starts to be read (one call at a time, not in order).
std::vector<PointCloud> readFrames(const std::vector<std::string>& files, const ReadOptions& options,
                                   const Globals& globals, const std::string& command,
                                   const std::function<void(std::size_t)>& onFrame = {});

// `stitch --follow DIR`: frames taken from DIR as a camera writes them, in the order of their names
// (files matching `pattern`, hidden ones, a writer's temporaries, left out), each once its size and
// time of writing have held for `settle` seconds and it reads whole (a frame half written is waited
// for, and refused once it has not changed for `idle` seconds); each is registered as it comes. The
// sweep ends `idle` seconds after the last frame, or on SIGINT or SIGTERM, and is then merged.
struct FollowOptions {
  std::string dir, pattern = "*";
  double idle = 2.0, settle = 0.02; // s
};

struct Followed {
  std::vector<std::string> files; // the frames taken, in sweep order
  Stitched stitched;
};

Followed followSweep(const FollowOptions& options, const StitchParams& params, const ReadOptions& read,
                     const Globals& globals);

// The line on stderr of a pair that was not registered: "pavecloud: stitch: FRAME: not registered onto
// PREVIOUS: REASON; a new section starts here", with " (SECTION)" when its file is known.
std::string notRegisteredLine(const std::string& frame, const std::string& previous,
                              const std::string& reason, const std::string& section = {});

// "2 rut(s), 1 pothole(s), 0 crack(s)".
std::string distressCounts(const std::vector<Distress>& distresses);

// An option's names for an enum, case-insensitive: the help lists the names ({a, b, c}), not the
// enum's values (CLI11 prints a std::uint8_t enum's as raw bytes).
template <class E> CLI::Validator choices(const std::map<std::string, E>& names) {
  std::string list;
  for (const auto& [name, value] : names) list += (list.empty() ? "{" : ", ") + name;
  return CLI::CheckedTransformer(names, CLI::ignore_case).description(list + "}");
}

// An enum option: its names in the help, case-insensitive, and as its default the name of the value
// the field holds when the option is added (the Params default, so it is declared once).
template <class E>
CLI::Option* addChoice(CLI::App& cmd, const std::string& name, E& field,
                       const std::map<std::string, E>& names, const std::string& help) {
  std::string current;
  for (const auto& [n, value] : names)
    if (value == field) current = n;
  return cmd.add_option(name, field, help)->transform(choices(names))->default_str(current);
}

// The names of --method of `stitch` and `survey`.
inline const std::map<std::string, RegistrationMethod> kRegistrationMethods{
    {"wavelet", RegistrationMethod::Wavelet},
    {"icp", RegistrationMethod::Icp},
    {"fpfh", RegistrationMethod::Fpfh}};

void addInfo(CLI::App& app, const Globals& globals);
void addSynth(CLI::App& app, const Globals& globals);
void addStitch(CLI::App& app, const Globals& globals);
void addDetect(CLI::App& app, const Globals& globals);
void addSurvey(CLI::App& app, const Globals& globals);
void addBatch(CLI::App& app, const Globals& globals);
void addDemo(CLI::App& app, const Globals& globals);
void addEval(CLI::App& app, const Globals& globals);
void addEvalMeasurements(CLI::App& eval, const Globals& globals); // `eval measurements`, under addEval

} // namespace pave::cli
