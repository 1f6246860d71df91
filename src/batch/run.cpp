// The batch run: units handed out one at a time to whichever rank is free; the root (rank 0) keeps
// the journal, runs units itself on a second thread, and writes the merged products.
#include "results.hpp"

#include <fmt/format.h>

#ifdef PAVE_HAVE_MPI
#include <mpi.h>
#endif

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <exception>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

namespace pave {

namespace {

namespace fs = std::filesystem;

// The units left to run and the entries of those ended, shared by the root's two threads.
class Ledger {
public:
  explicit Ledger(std::deque<std::size_t> todo) : todo_(std::move(todo)) {}

  std::optional<std::size_t> next() {
    const std::lock_guard lock(mutex_);
    if (todo_.empty()) return std::nullopt;
    const std::size_t k = todo_.front();
    todo_.pop_front();
    return k;
  }
  void drop() { // a failure of the root: nothing more is handed out
    const std::lock_guard lock(mutex_);
    todo_.clear();
  }
  void ended(JournalEntry e) {
    const std::lock_guard lock(mutex_);
    ended_.push_back(std::move(e));
  }
  std::deque<JournalEntry> take() {
    const std::lock_guard lock(mutex_);
    return std::exchange(ended_, {});
  }

private:
  std::mutex mutex_;
  std::deque<std::size_t> todo_;
  std::deque<JournalEntry> ended_;
};

// One batch at a time writes into a folder: an exclusive lock on DIR/.lock for the run (released
// by the system when the process ends, however it ends).
class FolderLock {
public:
  explicit FolderLock(const fs::path& dir) {
    const fs::path file = dir / ".lock";
    fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0)
      throw Error("batch", file.string(), {}, std::string("cannot open the lock: ") + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw Error("batch", dir.string(), {}, "another pavecloud batch is writing into this folder");
    }
  }
  ~FolderLock() { ::close(fd_); }
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

private:
  int fd_ = -1;
};

// mpirun (Open MPI, MPICH, any PMIx launcher) says so in the environment of the processes it starts.
bool startedByMpirun() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
    if (std::getenv(v)) return true;
  return false;
}

#ifdef PAVE_HAVE_MPI
constexpr int kTagResult = 1, kTagUnit = 2, kTagStop = 3;

// MPI for the duration of a run; finalized whatever ends it.
struct MpiSession {
  int rank = 0, size = 1;
  MpiSession() {
    int provided = 0;
    MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
  }
  ~MpiSession() { MPI_Finalize(); }
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
};

void sendText(const std::string& s, int to, int tag) {
  MPI_Send(s.data(), static_cast<int>(s.size()), MPI_CHAR, to, tag, MPI_COMM_WORLD);
}

std::string receiveText(const MPI_Status& probed) {
  int n = 0;
  MPI_Get_count(&probed, MPI_CHAR, &n);
  std::string s(static_cast<std::size_t>(n), '\0');
  MPI_Recv(s.data(), n, MPI_CHAR, probed.MPI_SOURCE, probed.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  return s;
}

// A rank other than the root: asks for a unit, runs it, sends its journal line back with the next ask.
void serve(const Manifest& manifest, const fs::path& dir, const UnitParams& params) {
  sendText({}, 0, kTagResult);
  for (;;) {
    MPI_Status status;
    MPI_Probe(0, MPI_ANY_TAG, MPI_COMM_WORLD, &status);
    if (status.MPI_TAG == kTagStop) {
      MPI_Recv(nullptr, 0, MPI_CHAR, 0, kTagStop, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      return;
    }
    unsigned long long k = 0;
    MPI_Recv(&k, 1, MPI_UNSIGNED_LONG_LONG, 0, kTagUnit, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    sendText(journalLine(runUnit(manifest.units.at(k), dir, params)), 0, kTagResult);
  }
}
#endif

} // namespace

bool batchHasMpi() {
#ifdef PAVE_HAVE_MPI
  return true;
#else
  return false;
#endif
}

BatchRun runBatch(const Manifest& manifest, const fs::path& dir, const BatchParams& params,
                  const std::function<void(const std::string&)>& log) {
  BatchRun run;
  run.units = manifest.units.size();
  int remote = 0; // ranks other than this one, each asking for units
#ifdef PAVE_HAVE_MPI
  std::optional<MpiSession> mpi;
  if (startedByMpirun()) {
    mpi.emplace();
    run.ranks = mpi->size;
    run.root = mpi->rank == 0;
    remote = mpi->size - 1;
    if (!run.root) {
      serve(manifest, dir, params.unit);
      return run;
    }
  }
#else
  if (startedByMpirun() && log) log("batch: this build has no MPI: every unit runs in this process");
#endif
  std::exception_ptr failure;
  std::optional<FolderLock> lock;
  std::vector<JournalEntry> journal;
  const fs::path journalFile = dir / "journal.jsonl";
  std::deque<std::size_t> todo;
  try {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw Error("batch", dir.string(), {}, "cannot create the directory: " + ec.message());
    lock.emplace(dir);
    journal = readJournal(journalFile);
    // What a run that was killed left of the units it was running (no unit runs yet).
    for (const fs::directory_entry& e : fs::directory_iterator(dir))
      if (const std::string name = e.path().filename().string();
          name.front() == '.' && name.find(".partial-") != std::string::npos)
        fs::remove_all(e.path(), ec);
    const std::map<std::string, const JournalEntry*> latest = batch::latestLines(journal);
    for (std::size_t k = 0; k < manifest.units.size(); ++k) {
      const auto it = latest.find(manifest.units[k].id);
      if (it != latest.end() && it->second->done)
        ++run.before;
      else
        todo.push_back(k);
    }
  } catch (...) {
    failure = std::current_exception(); // the ranks are still stopped below
  }
  Ledger ledger(std::move(todo));
  const std::size_t toRun = run.units - run.before;
  const auto record = [&](JournalEntry e) {
    try {
      appendJournal(journalFile, e);
    } catch (...) {
      if (!failure) failure = std::current_exception();
      ledger.drop();
      return;
    }
    const std::size_t ended = run.done + run.failed.size() + 1;
    if (log)
      log(e.done ? fmt::format("batch: {} done ({} of {})", e.id, ended, toRun)
                 : fmt::format("batch: {} failed ({} of {}): {}", e.id, ended, toRun, e.reason));
    journal.push_back(e);
    if (e.done)
      ++run.done;
    else
      run.failed.push_back(std::move(e));
  };
  std::atomic<bool> localDone{false};
  std::thread local([&] {
    while (const std::optional<std::size_t> k = ledger.next())
      ledger.ended(runUnit(manifest.units[*k], dir, params.unit));
    localDone = true;
  });
  while (remote > 0 || !localDone) {
    bool quiet = true;
#ifdef PAVE_HAVE_MPI
    if (remote > 0) {
      int flag = 0;
      MPI_Status status;
      MPI_Iprobe(MPI_ANY_SOURCE, kTagResult, MPI_COMM_WORLD, &flag, &status);
      if (flag) {
        quiet = false;
        const std::string line = receiveText(status);
        if (!line.empty()) {
          try {
            record(journalEntry(line));
          } catch (...) {
            if (!failure) failure = std::current_exception();
            ledger.drop();
          }
        }
        if (const std::optional<std::size_t> k = ledger.next()) {
          const unsigned long long unit = *k;
          MPI_Send(&unit, 1, MPI_UNSIGNED_LONG_LONG, status.MPI_SOURCE, kTagUnit, MPI_COMM_WORLD);
        } else {
          MPI_Send(nullptr, 0, MPI_CHAR, status.MPI_SOURCE, kTagStop, MPI_COMM_WORLD);
          --remote;
        }
      }
    }
#endif
    for (JournalEntry& e : ledger.take()) {
      quiet = false;
      record(std::move(e));
    }
    if (quiet) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  local.join();
  for (JournalEntry& e : ledger.take()) record(std::move(e));
  if (failure) std::rethrow_exception(failure);
  // Every unit's results read once, for the products and the database.
  const batch::BatchResults results = batch::readBatchResults(manifest, dir, journal);
  batch::writeMergedProducts(manifest, dir, results, params.interval);
  if (!params.database.empty()) batch::writeDatabase(results, params.interval, params.database);
  return run;
}

} // namespace pave
