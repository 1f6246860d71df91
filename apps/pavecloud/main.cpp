// pavecloud: find and measure pavement distress in 3D point clouds.
#include "commands.hpp"

#include "pave/core.hpp"
#include "pave/io.hpp"

#include <csignal>
#include <iostream>
#include <new>

// Interrupted: the temporary files of the outputs being written go, then the signal does its default.
extern "C" {
static void onInterrupt(int sig) {
  pave::removeTemporaryFiles();
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}
}

int main(int argc, char** argv) {
  pave::retainFreedMemory();
  for (int sig : {SIGINT, SIGTERM})
    if (std::signal(sig, onInterrupt) == SIG_IGN) std::signal(sig, SIG_IGN); // as nohup and `&` left it
  CLI::App app{"pavecloud: find and measure ruts, potholes and cracks in 3D point clouds of roads"};
  app.set_version_flag("--version", "pavecloud " PAVE_VERSION);
  app.require_subcommand(1);
  app.fallthrough();
  pave::cli::Globals globals;
  app.add_flag_callback(
      "-q,--quiet", [&] { globals.verbosity = 0; }, "print only errors");
  app.add_flag_callback(
      "-v,--verbose", [&] { globals.verbosity = 2; }, "print progress details");
  pave::cli::addInfo(app, globals);
  pave::cli::addStitch(app, globals);
  pave::cli::addDetect(app, globals);
  pave::cli::addSurvey(app, globals);
  pave::cli::addBatch(app, globals);
  pave::cli::addSynth(app, globals);
  pave::cli::addDemo(app, globals);
  pave::cli::addEval(app, globals);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const pave::Error& e) {
    std::cerr << "pavecloud: " << e.what() << '\n';
    return 1;
  } catch (const std::bad_alloc&) {
    std::cerr << "pavecloud: out of memory\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "pavecloud: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
