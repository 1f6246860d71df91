// What the subcommands share: the log, --strict, reading a cloud or a sweep's frames, and the
// one-line count of distresses.
#include "commands.hpp"

#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include <exception>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <ostream>
#include <streambuf>

namespace pave::cli {

namespace {
struct NullBuffer : std::streambuf {
  int overflow(int c) override { return c; }
};
} // namespace

std::ostream& Globals::log() const {
  static NullBuffer nullBuffer;
  static std::ostream sink(&nullBuffer);
  return verbosity > 0 ? std::cerr : sink;
}

void addStrictFlag(CLI::App& cmd, ReadOptions& options) {
  cmd.add_flag(
      "--strict", options.strict,
      "refuse a cloud holding invalid points (NaN, inf, exactly (0, 0, 0)) instead of dropping them");
}

std::string readLines(const PointCloud& cloud, const std::string& file) {
  std::string out;
  if (const std::string dropped = droppedSummary(cloud, file); !dropped.empty())
    out += "read: " + dropped + '\n';
  for (const std::string& note : cloud.notes) out += "read: " + file + ": " + note + '\n';
  return out;
}

PointCloud readInput(const std::string& file, const ReadOptions& options, const Globals& globals) {
  PointCloud cloud = readCloud(file, options);
  globals.log() << readLines(cloud, file);
  return cloud;
}

void requireFramePoints(const PointCloud& frame, const std::string& file, const std::string& command) {
  if (frame.size() < 100) throw Error(command, file, {}, "a frame needs at least 100 points");
}

std::vector<PointCloud> readFrames(const std::vector<std::string>& files, const ReadOptions& options,
                                   const Globals& globals, const std::string& command,
                                   const std::function<void(std::size_t)>& onFrame) {
  // Side by side (parsing a frame is a third of a cold stitch's reading); the lines and the first
  // error in the frames' order, as one after the other would give them.
  std::vector<PointCloud> frames(files.size());
  std::vector<std::string> lines(files.size());
  std::vector<std::exception_ptr> failed(files.size());
  std::mutex progress;
  tbb::parallel_for(std::size_t{0}, files.size(), [&](std::size_t i) {
    if (onFrame) {
      const std::lock_guard lock(progress);
      onFrame(i);
    }
    try {
      frames[i] = readCloud(files[i], options);
      lines[i] = readLines(frames[i], files[i]);
    } catch (...) {
      failed[i] = std::current_exception();
    }
  });
  for (std::size_t i = 0; i < files.size(); ++i) {
    if (failed[i]) std::rethrow_exception(failed[i]);
    globals.log() << lines[i];
    requireFramePoints(frames[i], files[i], command);
  }
  return frames;
}

std::string notRegisteredLine(const std::string& frame, const std::string& previous,
                              const std::string& reason, const std::string& section) {
  return "pavecloud: stitch: " + frame + ": not registered onto " + previous + ": " + reason +
         "; a new section starts here" + (section.empty() ? "" : " (" + section + ")") + "\n";
}

std::string distressCounts(const std::vector<Distress>& distresses) {
  std::map<DistressClass, int> count;
  for (const Distress& d : distresses) ++count[d.cls];
  return fmt::format("{} rut(s), {} pothole(s), {} crack(s)", count[DistressClass::Rut],
                     count[DistressClass::Pothole], count[DistressClass::Crack]);
}

} // namespace pave::cli
