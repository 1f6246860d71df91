// `pavecloud batch` (issue 17): throughput of UAV road clouds in one process and on two MPI ranks,
// side by side in one run (wall time, points a second, the ratio, the peak memory of a process), and
// the scheduling overhead per unit, from ≥ 10 000 units that end at once (a cloud that is not there):
// the run's wall time over its units, less what runUnit itself takes for such a unit in this process.
//   PAVE_BENCH_UNITS=N      road clouds (default 6), each `synth road --seed k --length 30`
//   PAVE_BENCH_TINY=N       tiny units (default 10000)
//   PAVE_BENCH_RUNS=N       runs of each, in turn (default 2)
// Needs mpirun (Open MPI) for the two-rank figures; without it they are left out.
#include "bench_common.hpp"

#include "pave/batch.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace {

namespace fs = std::filesystem;

const std::string kMpirun = "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "
                            "OMPI_MCA_rmaps_base_oversubscribe=1 " PAVE_MPIEXEC " -n 2 ";

struct Timed {
  double seconds = 0;
  double peakMiB = 0; // the largest process of the run (every rank's, mpirun's)
  int status = 0;
};

// Runs `cmd` in a shell: its wall time and the peak resident memory of the largest process it started
// (each rank's, mpirun's). A child of its own runs it and reports the high-water mark of its
// descendants, so that each run's figure is its own.
Timed timed(const std::string& cmd) {
  int report[2];
  if (pipe(report) != 0) throw pave::Error("pipe failed");
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    close(report[0]);
    const int status = std::system(cmd.c_str());
    rusage children{};
    getrusage(RUSAGE_CHILDREN, &children);
    const long result[2] = {children.ru_maxrss, WIFEXITED(status) ? WEXITSTATUS(status) : -1};
    if (write(report[1], result, sizeof result) != static_cast<ssize_t>(sizeof result)) _exit(2);
    _exit(0);
  }
  close(report[1]);
  long result[2] = {0, -1};
  const bool got = read(report[0], result, sizeof result) == static_cast<ssize_t>(sizeof result);
  close(report[0]);
  waitpid(pid, nullptr, 0);
  Timed t;
  t.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  t.status = got ? static_cast<int>(result[1]) : -1;
  t.peakMiB = static_cast<double>(result[0]) / 1024.0;
  return t;
}

void writeManifest(const fs::path& file, const nlohmann::json& units) {
  std::ofstream(file) << nlohmann::json{{"units", units}}.dump(1);
}

bool haveMpirun() {
  return std::string(PAVE_MPIEXEC).size() > 0 && pave::batchHasMpi() && fs::exists(PAVE_MPIEXEC);
}

int run() {
  const int units = bench::intFromEnvironment("PAVE_BENCH_UNITS", 6, 1);
  const int tiny = bench::intFromEnvironment("PAVE_BENCH_TINY", 10000, 1);
  const int runs = bench::intFromEnvironment("PAVE_BENCH_RUNS", 2, 1);
  const fs::path work = fs::temp_directory_path() / "pavecloud-bench-batch";
  fs::remove_all(work);
  fs::create_directories(work);
  const std::string cli = PAVE_CLI;
  const bool mpi = haveMpirun();
  if (!mpi) std::printf("no mpirun (or pavecloud built without MPI): the two-rank figures are left out\n");

  // Throughput: road clouds of 30 m × 7 m at 10 mm.
  nlohmann::json list = nlohmann::json::array();
  std::size_t points = 0;
  for (int k = 0; k < units; ++k) {
    const fs::path dir = work / fmt::format("road{}", k);
    if (timed(cli + fmt::format(" -q synth road --seed {} -o {}", k + 1, dir.string())).status != 0)
      throw pave::Error("synth road failed");
    points += pave::readCloud(dir / "road.las").size();
    list.push_back({{"id", fmt::format("road{}", k)},
                    {"cloud", (dir / "road.las").string()},
                    {"chainage_m", 30.0 * k},
                    {"lane", "L1"}});
  }
  writeManifest(work / "roads.json", list);
  std::printf("throughput: %d road clouds, %.1f M points\n", units, 1e-6 * static_cast<double>(points));
  std::printf("%-28s %10s %12s %10s\n", "run", "wall s", "M points/s", "peak MiB");
  double best1 = 1e300, best2 = 1e300;
  for (int r = 0; r < runs; ++r) {
    for (int ranks : {1, 2}) {
      if (ranks == 2 && !mpi) continue;
      const fs::path out = work / "out";
      fs::remove_all(out);
      const std::string cmd = (ranks == 2 ? kMpirun : std::string()) + cli + " -q batch " +
                              (work / "roads.json").string() + " -o " + out.string();
      const Timed t = timed(cmd);
      if (t.status != 0) throw pave::Error("batch failed: " + cmd);
      (ranks == 1 ? best1 : best2) = std::min(ranks == 1 ? best1 : best2, t.seconds);
      std::printf("%-28s %10.2f %12.2f %10.0f\n", fmt::format("{} rank(s), run {}", ranks, r + 1).c_str(),
                  t.seconds, 1e-6 * static_cast<double>(points) / t.seconds, t.peakMiB);
    }
  }
  if (mpi)
    std::printf("two ranks against one (best of %d each): %.2f times the throughput\n", runs, best1 / best2);

  // Scheduling: units that end at once, in two runs of `tiny` / 10 and `tiny` units: the slope between
  // them is the cost of one more unit (the job's start and end, and mpirun's pause after a job whose
  // status is not 0, are the intercept).
  const auto tinyManifest = [&](int n) {
    nlohmann::json none = nlohmann::json::array();
    for (int k = 0; k < n; ++k)
      none.push_back({{"id", fmt::format("u{}", k)}, {"cloud", (work / "absent.las").string()}});
    const fs::path file = work / fmt::format("tiny{}.json", n);
    writeManifest(file, none);
    return file;
  };
  const int few = std::max(1, tiny / 10);
  const fs::path small = tinyManifest(few), large = tinyManifest(tiny);
  const pave::Manifest manifest = pave::readManifest(large);
  fs::create_directories(work / "inproc");
  const auto start = std::chrono::steady_clock::now();
  for (const pave::BatchUnit& u : manifest.units) (void)pave::runUnit(u, work / "inproc", {});
  const double unitCost =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / tiny;
  std::printf(
      "\nscheduling: %d and %d units that end at once (a cloud that is not there); runUnit alone %.3f ms a "
      "unit\n",
      few, tiny, 1e3 * unitCost);
  std::printf("%-14s %12s %12s %18s %14s\n", "run", "wall s few", "wall s all", "overhead ms/unit",
              "fixed s");
  for (int ranks : {1, 2}) {
    if (ranks == 2 && !mpi) continue;
    double wall[2] = {0, 0};
    for (int k = 0; k < 2; ++k) {
      const fs::path out = work / "tiny-out";
      fs::remove_all(out);
      const Timed t = timed((ranks == 2 ? kMpirun : std::string()) + cli + " -q batch " +
                            (k == 0 ? small : large).string() + " -o " + out.string() + " 2>/dev/null");
      // Every unit fails (the status is 1); the journal must hold a line for each.
      if (pave::readJournal(out / "journal.jsonl").size() != static_cast<std::size_t>(k == 0 ? few : tiny))
        throw pave::Error("the journal does not hold every tiny unit");
      wall[k] = t.seconds;
    }
    const double slope = (wall[1] - wall[0]) / (tiny - few);
    std::printf("%-14s %12.2f %12.2f %18.3f %14.2f\n", fmt::format("{} rank(s)", ranks).c_str(), wall[0],
                wall[1], 1e3 * (slope - unitCost), wall[0] - slope * few);
  }
  fs::remove_all(work);
  return 0;
}

} // namespace

int main() { return bench::mainOf("pavecloud-bench-batch", run); }
