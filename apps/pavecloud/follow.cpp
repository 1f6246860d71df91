// pavecloud stitch --follow DIR: frames registered as a camera writes them into a directory.
#include "commands.hpp"

#include "pave/io.hpp"

#include <fnmatch.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <set>
#include <thread>

namespace pave::cli {

namespace fs = std::filesystem;

namespace {

std::atomic<bool> sweepEnded{false};

extern "C" void onEndOfSweep(int) { sweepEnded.store(true); }

// While alive, SIGINT and SIGTERM end the sweep instead of the process; the handlers before come
// back after (a second signal, during the merge and the writes, interrupts as any command).
class EndOfSweepOnSignal {
public:
  EndOfSweepOnSignal() {
    sweepEnded.store(false);
    for (int k = 0; k < 2; ++k) previous_[k] = std::signal(kSignals[k], onEndOfSweep);
  }
  ~EndOfSweepOnSignal() {
    for (int k = 0; k < 2; ++k) std::signal(kSignals[k], previous_[k]);
  }
  EndOfSweepOnSignal(const EndOfSweepOnSignal&) = delete;
  EndOfSweepOnSignal& operator=(const EndOfSweepOnSignal&) = delete;

private:
  static constexpr int kSignals[2] = {SIGINT, SIGTERM};
  void (*previous_[2])(int) = {};
};

using Clock = std::chrono::steady_clock;

// The next frame: the first file by name matching the pattern, not hidden (a writer's temporary),
// not yet taken.
std::optional<fs::path> nextFrame(const fs::path& dir, const std::string& pattern,
                                  const std::set<fs::path>& taken) {
  std::error_code ec;
  std::optional<fs::path> first;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.empty() || name[0] == '.' || !e.is_regular_file(ec) || taken.count(e.path())) continue;
    if (fnmatch(pattern.c_str(), name.c_str(), 0) != 0) continue;
    if (!first || e.path() < *first) first = e.path();
  }
  return first;
}

// A file's size and time of last change: a frame is read once they have held for `settle`.
struct FileState {
  std::uintmax_t size = 0;
  fs::file_time_type written;
  bool operator==(const FileState&) const = default;
};

std::optional<FileState> stateOf(const fs::path& file) {
  std::error_code ec;
  FileState s;
  s.size = fs::file_size(file, ec);
  if (ec) return std::nullopt;
  s.written = fs::last_write_time(file, ec);
  if (ec) return std::nullopt;
  return s;
}

} // namespace

Followed followSweep(const FollowOptions& o, const StitchParams& params, const ReadOptions& read,
                     const Globals& globals) {
  if (!fs::is_directory(o.dir)) throw Error("stitch", o.dir, {}, "--follow needs a directory");
  const EndOfSweepOnSignal endOnSignal;
  SweepStitcher stitcher(params);
  Followed out;
  std::set<fs::path> taken;
  const auto poll = std::chrono::milliseconds(5);
  Clock::time_point lastNews = Clock::now();  // a frame taken, or a file that changed
  std::optional<fs::path> pending;            // the frame being waited for
  std::optional<FileState> seen;              // its state when last looked at
  Clock::time_point seenSince = Clock::now(); // since when it has been so
  const auto seconds = [](Clock::duration d) { return std::chrono::duration<double>(d).count(); };
  std::size_t reported = 1; // frames whose registration has been reported
  const auto report = [&](std::size_t i, const PairRegistration& pair) {
    if (!pair.registered) std::cerr << notRegisteredLine(out.files[i], out.files[i - 1], pair.reason);
    globals.log() << "stitch: frame " << i + 1 << (pair.registered ? " registered" : " not registered")
                  << '\n';
    reported = i + 1;
  };
  while (!sweepEnded.load()) {
    const Clock::time_point now = Clock::now();
    const std::optional<fs::path> next = nextFrame(o.dir, o.pattern, taken);
    if (next != pending) pending = next, seen.reset();
    if (!pending) {
      if (!out.files.empty() && seconds(now - lastNews) >= o.idle) break; // the sweep has ended
      std::this_thread::sleep_for(poll);
      continue;
    }
    const std::optional<FileState> state = stateOf(*pending);
    if (state != seen) { // new, or still being written
      seen = state;
      seenSince = lastNews = now;
      std::this_thread::sleep_for(poll);
      continue;
    }
    if (seconds(now - seenSince) < o.settle) {
      std::this_thread::sleep_for(poll);
      continue;
    }
    PointCloud frame;
    try {
      frame = readInput(pending->string(), read, globals);
    } catch (const Error&) {
      // Unchanged but unreadable: a writer that paused mid-file, or a broken frame once idle has passed.
      if (seconds(now - seenSince) >= o.idle) throw;
      std::this_thread::sleep_for(poll);
      continue;
    }
    if (frame.size() < 100) throw Error("stitch", pending->string(), {}, "a frame needs at least 100 points");
    out.files.push_back(pending->string());
    taken.insert(*pending);
    globals.log() << "stitch: frame " << out.files.size() << " " << out.files.back() << '\n';
    for (const auto& [i, pair] : stitcher.add(frame)) report(i, pair);
    pending.reset();
    lastNews = Clock::now();
  }
  if (out.files.empty()) throw Error("stitch", o.dir, {}, "no frame arrived before the sweep ended");
  out.stitched = stitcher.finish();
  for (std::size_t i = reported; i < out.files.size(); ++i) report(i, out.stitched.pairs[i]);
  return out;
}

} // namespace pave::cli
