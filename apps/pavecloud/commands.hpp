// The pavecloud subcommands: each file apps/pavecloud/<command>.cpp adds one to the app.
// A subcommand's callback does its work and throws pave::Error on failure; main() prints the
// one-line reason on stderr and exits non-zero.
#pragma once

#include <CLI/CLI.hpp>

#include <iosfwd>

namespace pave::cli {

// Options shared by every subcommand.
struct Globals {
  int verbosity = 1;         // 0 with -q, 1 by default, 2 with -v
  std::ostream& log() const; // std::cerr when verbosity > 0, else a sink
};

void addInfo(CLI::App& app, const Globals& globals);
void addSynth(CLI::App& app, const Globals& globals);
void addStitch(CLI::App& app, const Globals& globals);
void addDetect(CLI::App& app, const Globals& globals);
void addDemo(CLI::App& app, const Globals& globals);
void addEval(CLI::App& app, const Globals& globals);

} // namespace pave::cli
