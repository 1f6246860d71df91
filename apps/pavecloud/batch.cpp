// pavecloud batch MANIFEST -o DIR: many sweeps and clouds, over MPI ranks under mpirun, restartable.
#include "commands.hpp"

#include "pave/batch.hpp"

#include <fmt/format.h>

#include <memory>

namespace pave::cli {

namespace {

struct BatchOptions {
  std::string manifest, dir;
  BatchParams params;
};

void runBatchCommand(const BatchOptions& opt, const Globals& globals) {
  const Stopwatch start;
  const Manifest manifest = readManifest(opt.manifest);
  const BatchRun run = runBatch(manifest, opt.dir, opt.params,
                                [&](const std::string& line) { globals.log() << line << '\n'; });
  if (!run.root) return;
  globals.log() << fmt::format(
      "batch: {} unit(s): {} done now, {} done before, {} failed; {} rank(s); products "
      "in {} ({:.1f} s)\n",
      run.units, run.done, run.before, run.failed.size(), run.ranks, opt.dir, start.seconds());
  if (!run.failed.empty()) {
    std::string ids;
    for (const JournalEntry& e : run.failed) ids += (ids.empty() ? "" : ", ") + e.id;
    throw Error("batch", opt.manifest, {},
                fmt::format("{} of {} unit(s) failed ({}); their reasons are in {}/journal.jsonl",
                            run.failed.size(), run.units, ids, opt.dir));
  }
}

} // namespace

void addBatch(CLI::App& app, const Globals& globals) {
  auto opt = std::make_shared<BatchOptions>();
  CLI::App* cmd = app.add_subcommand(
      "batch",
      "Run the sweeps and clouds of a MANIFEST (on MPI ranks under mpirun), restartable, with merged "
      "products in DIR");
  cmd->add_option("MANIFEST", opt->manifest, "JSON: {\"units\": [{\"id\", \"frames\" or \"cloud\", ...}]}")
      ->required();
  cmd->add_option("-o,--output", opt->dir,
                  "output directory: a folder per unit, the journal, the merged products")
      ->required();
  cmd->add_option("--interval", opt->params.interval, "m, length of the merged intervals along the chainage")
      ->capture_default_str();
  cmd->add_option(
      "--db", opt->params.database,
      "also write the merged distresses and intervals into PostGIS tables: PG:\"dbname=... host=...\"");
  addChoice(*cmd, "--method", opt->params.unit.sweep.stitch.method, kRegistrationMethods,
            "registration of the sweeps, as pavecloud stitch --method");
  addStrictFlag(*cmd, opt->params.unit.read);
  cmd->callback([opt, &globals] {
    opt->params.unit.sweep.detect.summary.interval = opt->params.interval;
    opt->params.unit.cloud.summary.interval = opt->params.interval;
    runBatchCommand(*opt, globals);
  });
}

} // namespace pave::cli
