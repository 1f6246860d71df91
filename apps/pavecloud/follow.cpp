// pavecloud stitch --follow DIR: frames registered as a camera writes them into a directory.
#include "commands.hpp"

#include "pave/io.hpp"

#include <fnmatch.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <deque>
#include <exception>
#include <filesystem>
#include <mutex>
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

// A frame the watcher has read, with the lines its reading logs.
struct Arrival {
  std::string file;
  PointCloud cloud;
  std::string lines;
};

// Watches the directory on a thread of its own and reads each frame once it has settled, up to
// kAhead frames ahead of the stitch: the wait for a frame to settle and its parsing overlap the
// preparation of the frames before, so the frames come as fast as the stitch takes them.
class FrameWatcher {
public:
  FrameWatcher(const FollowOptions& o, const ReadOptions& read)
      : o_(o), read_(read), thread_([this] { watch(); }) {}
  ~FrameWatcher() {
    {
      const std::lock_guard lock(m_);
      stop_ = true;
    }
    changed_.notify_all();
    thread_.join();
  }
  FrameWatcher(const FrameWatcher&) = delete;
  FrameWatcher& operator=(const FrameWatcher&) = delete;

  // The next frame in name order; none once the sweep has ended (idle, or a signal). A frame that
  // does not read rethrows its error here, after the frames before it.
  std::optional<Arrival> next() {
    std::unique_lock lock(m_);
    changed_.wait(lock, [this] { return !ready_.empty() || ended_; });
    if (ready_.empty()) {
      if (error_) std::rethrow_exception(error_);
      return std::nullopt;
    }
    Arrival a = std::move(ready_.front());
    ready_.pop_front();
    changed_.notify_all();
    return a;
  }

private:
  static constexpr std::size_t kAhead = 2;

  void watch() {
    try {
      follow();
    } catch (...) {
      const std::lock_guard lock(m_);
      error_ = std::current_exception();
    }
    {
      const std::lock_guard lock(m_);
      ended_ = true;
    }
    changed_.notify_all();
  }

  // Waits while kAhead frames wait to be taken; false when the watcher is to stop.
  bool roomAhead() {
    std::unique_lock lock(m_);
    const auto poll = std::chrono::milliseconds(5);
    while (ready_.size() >= kAhead && !stop_ && !sweepEnded.load()) changed_.wait_for(lock, poll);
    return !stop_ && !sweepEnded.load();
  }

  void follow() {
    const auto poll = std::chrono::milliseconds(5);
    const auto seconds = [](Clock::duration d) { return std::chrono::duration<double>(d).count(); };
    std::set<fs::path> taken;
    Clock::time_point lastNews = Clock::now();  // a frame taken, or a file that changed
    std::optional<fs::path> pending;            // the frame being waited for
    std::optional<FileState> seen;              // its state when last looked at
    Clock::time_point seenSince = Clock::now(); // since when it has been so
    while (roomAhead()) {
      const Clock::time_point now = Clock::now();
      const std::optional<fs::path> next = nextFrame(o_.dir, o_.pattern, taken);
      if (next != pending) pending = next, seen.reset();
      if (!pending) {
        if (!taken.empty() && seconds(now - lastNews) >= o_.idle) return; // the sweep has ended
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
      if (seconds(now - seenSince) < o_.settle) {
        std::this_thread::sleep_for(poll);
        continue;
      }
      Arrival a{pending->string(), {}, {}};
      try {
        a.cloud = readCloud(a.file, read_);
      } catch (const Error&) {
        // Unchanged but unreadable: a writer that paused mid-file, or a broken frame once idle has passed.
        if (seconds(now - seenSince) >= o_.idle) throw;
        std::this_thread::sleep_for(poll);
        continue;
      }
      a.lines = readLines(a.cloud, a.file);
      taken.insert(*pending);
      pending.reset();
      {
        const std::lock_guard lock(m_);
        ready_.push_back(std::move(a));
      }
      changed_.notify_all();
      lastNews = Clock::now();
    }
  }

  const FollowOptions& o_;
  const ReadOptions& read_;
  std::mutex m_;
  std::condition_variable changed_;
  std::deque<Arrival> ready_;
  bool ended_ = false, stop_ = false;
  std::exception_ptr error_;
  std::thread thread_; // last: it starts once the rest is made
};

} // namespace

Followed followSweep(const FollowOptions& o, const StitchParams& params, const ReadOptions& read,
                     const Globals& globals) {
  if (!fs::is_directory(o.dir)) throw Error("stitch", o.dir, {}, "--follow needs a directory");
  const EndOfSweepOnSignal endOnSignal;
  SweepStitcher stitcher(params);
  Followed out;
  std::size_t reported = 1; // frames whose registration has been reported
  const auto report = [&](std::size_t i, const PairRegistration& pair) {
    if (!pair.registered) std::cerr << notRegisteredLine(out.files[i], out.files[i - 1], pair.reason);
    globals.log() << "stitch: frame " << i + 1 << (pair.registered ? " registered" : " not registered")
                  << '\n';
    reported = i + 1;
  };
  {
    FrameWatcher watcher(o, read);
    while (std::optional<Arrival> a = watcher.next()) {
      globals.log() << a->lines;
      requireFramePoints(a->cloud, a->file, "stitch");
      out.files.push_back(a->file);
      globals.log() << "stitch: frame " << out.files.size() << " " << out.files.back() << '\n';
      for (const auto& [i, pair] : stitcher.add(std::move(a->cloud))) report(i, pair);
    }
  }
  if (out.files.empty()) throw Error("stitch", o.dir, {}, "no frame arrived before the sweep ended");
  out.stitched = stitcher.finish();
  for (std::size_t i = reported; i < out.files.size(); ++i) report(i, out.stitched.pairs[i]);
  return out;
}

} // namespace pave::cli
