// The batch module (issue 17): many survey units — camera sweeps and road clouds — run as one job,
// spread over MPI ranks when started under mpirun (else in one process), restartable from a journal,
// and merged into one set of products (CONTRACT.md, section Batch). Also the survey of one sweep that
// `pavecloud survey` and a batch's sweep units share.
//
// Units: metres. Frame: each unit's own (its report set's); merged distresses carry their unit's
// chainage (the unit's chainage_m plus their position along its lane).
// Thread-safety: pure functions, except runBatch, which is called once per process (it starts and
// ends MPI when the process was started by mpirun).
#pragma once

#include "pave/io.hpp"
#include "pave/registration.hpp"
#include "pave/report.hpp"

#include <cstddef>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace pave {

// ==== One sweep's survey =========================================================================

struct SurveyParams {
  StitchParams stitch;
  DetectParams detect; // of each stitched section; a section is a z-up lane (ransac-dbscan)
  ReportSetParams report;
  SurveyParams();
};

struct SweepSurvey {
  std::vector<std::string> sectionFiles;         // DIR/section.ply, DIR/section-2.ply ...
  std::vector<std::filesystem::path> reportDirs; // section k's report set: DIR, DIR/section-2 ...
  std::vector<double> sectionLengths;            // m, each section's extent along its lane
  std::vector<PairRegistration> pairs;           // pairs[i]: frame i onto frame i − 1 (as Stitched::pairs)
  std::vector<Distress> distresses;              // of every section
  std::size_t files = 0;                         // written
};

// Stitches the frames (taken: each is dropped once levelled), writes each section's cloud
// (section.ply, section-2.ply ...), POSES.json (poses.json) and each section's report set into `dir`
// (created when missing). `progress(fraction, what)`, when given, is called as the survey goes.
// Throws pave::Error naming the section whose detection failed.
SweepSurvey surveySweep(std::vector<PointCloud>&& frames, const std::vector<std::string>& frameFiles,
                        const std::filesystem::path& dir, const SurveyParams& params = {},
                        const std::function<void(double, const std::string&)>& progress = {});

// ==== Manifest ===================================================================================

struct BatchUnit {
  std::string id;                            // unique; the unit's folder name
  std::vector<std::filesystem::path> frames; // a sweep, in sweep order,
  std::filesystem::path cloud;               // or a cloud (one of the two)
  std::optional<double> chainage;            // m, where the unit starts along its route
  std::string lane;                          // "" when not given
  std::string extra = "{}";                  // the unit's other keys, a JSON object, passed to the outputs
  bool sweep() const { return !frames.empty(); }
};

struct Manifest {
  std::filesystem::path file;
  std::vector<BatchUnit> units; // in manifest order; paths resolved against the manifest's folder
};

// Reads a MANIFEST (CONTRACT.md, Batch). Throws pave::Error naming the file and the JSON place
// (units[3].frames) for malformed JSON, a unit with neither or both of frames and cloud, an id that
// is empty, repeated or no plain folder name.
Manifest readManifest(const std::filesystem::path& file);

// ==== Journal ====================================================================================
// DIR/journal.jsonl: one JSON line per unit done or failed, appended as each ends (one write, then
// fsync), so that a job killed at any point leaves every line before it whole.

struct JournalEntry {
  std::string id;
  bool done = false;                                        // else failed
  std::string reason;                                       // why it failed
  std::vector<std::pair<std::string, std::string>> outputs; // file in the unit's folder, its SHA-256
};

std::string journalLine(const JournalEntry& entry); // one line of JSON, without the newline
JournalEntry journalEntry(const std::string& line); // the reverse; throws pave::Error
// Throws pave::Error naming the file and line for a line that is no journal entry, except a torn
// last line (the job killed while writing it), which is left out.
std::vector<JournalEntry> readJournal(const std::filesystem::path& file);
void appendJournal(const std::filesystem::path& file, const JournalEntry& entry);

// The SHA-256 of a file's bytes, in hex (FIPS 180-4), with the processor's SHA extensions where it
// has them. Throws pave::Error when it cannot be read.
std::string sha256File(const std::filesystem::path& file);
// Of bytes; `portable`: without the SHA extensions (the same digest).
std::string sha256(std::string_view bytes, bool portable = false);

// ==== One unit ===================================================================================

struct UnitParams {
  SurveyParams sweep;
  DetectParams cloud; // a cloud unit, as `pavecloud detect` (method auto)
  ReadOptions read;
};

// Runs one unit into dir/<id>: a sweep as `pavecloud survey`, a cloud as `pavecloud detect
// --report-dir`, plus unit.json (what the merge reads: the unit's keys and each report set with its
// offset along the unit's lane). Made in a hidden folder beside it (dir/.<id>.partial-<pid>) and
// renamed into place whole, so that a unit's folder is there complete or not at all. Never throws
// for the unit's own failure (a bad input): the entry says failed and why.
JournalEntry runUnit(const BatchUnit& unit, const std::filesystem::path& dir, const UnitParams& params);

// ==== Merged products ============================================================================
// Over every unit done, in manifest order: distresses.geojson and distresses.gpkg (every distress
// with its unit, section, lane, chainage and measures), intervals.csv (interval along the chainage,
// per lane), summary.json (counts, lengths and areas by class and severity; the units and the
// failures) and report.html. Each written atomically; the same journal and unit folders give the
// same files (no times in them).
std::vector<std::filesystem::path> writeMergedProducts(const Manifest& manifest,
                                                       const std::filesystem::path& dir,
                                                       const std::vector<JournalEntry>& journal,
                                                       double interval = 10);

// The same distresses and, per unit, its intervals along the chainage into PostGIS tables
// (pavecloud_distresses keyed by unit, section and id; pavecloud_intervals by unit, lane and begin_m),
// through GDAL's PostgreSQL driver (`connection`: "PG:dbname=... host=..."): the tables made where
// missing, a column added where the manifest has a new key; each unit in one transaction that first
// deletes its rows, so a rerun replaces them and never adds them twice; a unit failed loses its rows.
// Throws pave::Error naming the database (its password left out) when it cannot connect, has no
// PostGIS, or refuses a statement.
void writeDatabase(const Manifest& manifest, const std::filesystem::path& dir,
                   const std::vector<JournalEntry>& journal, double interval, const std::string& connection);

// ==== The run ====================================================================================

struct BatchParams {
  UnitParams unit;
  double interval = 10; // m, along the chainage
  std::string database; // "PG:..." to write the distresses and intervals into PostGIS too ("" none)
};

struct BatchRun {
  int ranks = 1;                    // MPI ranks (1 without mpirun)
  bool root = true;                 // this process wrote the journal and the products (rank 0)
  std::size_t units = 0;            // in the manifest
  std::size_t before = 0;           // done by an earlier run (the journal), not run again
  std::size_t done = 0;             // by this run
  std::vector<JournalEntry> failed; // by this run
};

// Runs every unit of the manifest that the journal in `dir` does not show done (the hidden folders
// of units a killed run was making removed first), handed out one at a time to whichever rank is
// free (rank 0 runs units too, beside handing them out); appends each to the journal as it ends,
// then writes the merged products (and the database, writeDatabase). Started by mpirun (and built
// with MPI), it runs over the job's ranks; else in this process. One run at a time writes into
// `dir` (a lock on dir/.lock). `log(line)` gets a line per unit ended, on the root. Throws
// pave::Error when `dir` cannot be made, another run holds it, or the journal is unreadable.
BatchRun runBatch(const Manifest& manifest, const std::filesystem::path& dir, const BatchParams& params = {},
                  const std::function<void(const std::string&)>& log = {});

// Whether this build can spread a batch over MPI ranks.
bool batchHasMpi();

} // namespace pave
