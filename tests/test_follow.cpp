// `pavecloud stitch --follow DIR` (issue 16): frames written into a directory one by one by another
// process (this one), as a camera writes them, registered as they come; a frame that arrives half
// written is waited for, not read in part; SIGINT ends the sweep and the section is written whole.
// Oracle: `pavecloud stitch` of the same frames named on the command line.
#include "cli_run.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <thread>

extern char** environ;

namespace {

namespace fs = std::filesystem;
using pave::test::pavecloud;
using namespace std::chrono_literals;

// pavecloud started in the background, its stdout and stderr into `log`.
class Background {
public:
  Background(const std::vector<std::string>& args, const fs::path& log) : log_(log) {
    std::vector<std::string> argv{PAVE_CLI};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<char*> cargv;
    for (std::string& a : argv) cargv.push_back(a.data());
    cargv.push_back(nullptr);
    posix_spawn_file_actions_t io;
    posix_spawn_file_actions_init(&io);
    posix_spawn_file_actions_addopen(&io, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&io, 1, 2);
    if (posix_spawn(&pid_, PAVE_CLI, &io, nullptr, cargv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&io);
  }
  ~Background() {
    if (pid_ > 0 && !waited_) {
      ::kill(pid_, SIGKILL);
      wait();
    }
  }
  Background(const Background&) = delete;
  Background& operator=(const Background&) = delete;

  bool started() const { return pid_ > 0; }
  void signal(int sig) const { ::kill(pid_, sig); }
  // The exit status (−1: killed by a signal).
  int wait() {
    int st = 0;
    ::waitpid(pid_, &st, 0);
    waited_ = true;
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  }
  std::string log() const {
    std::ifstream in(log_);
    return {std::istreambuf_iterator<char>(in), {}};
  }
  // Waits up to `limit` for `text` in the log.
  bool waitForLog(const std::string& text, std::chrono::seconds limit) const {
    for (auto end = std::chrono::steady_clock::now() + limit; std::chrono::steady_clock::now() < end;) {
      if (log().find(text) != std::string::npos) return true;
      std::this_thread::sleep_for(20ms);
    }
    return false;
  }

private:
  fs::path log_;
  pid_t pid_ = -1;
  bool waited_ = false;
};

std::string bytesOf(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void writeBytes(const fs::path& file, const std::string& bytes, std::ios::openmode mode = std::ios::trunc) {
  std::ofstream out(file, std::ios::binary | mode);
  out << bytes;
}

nlohmann::json readJson(const fs::path& file) {
  std::ifstream in(file);
  return nlohmann::json::parse(in);
}

// Three frames of a synthetic sweep, and their stitch from the command line (the oracle).
struct Sweep {
  pave::test::Scratch dir;
  fs::path frames[3];
  nlohmann::json batchPoses;
  Sweep() {
    const std::string sw = (dir / "sweep").string();
    EXPECT_EQ(pavecloud("synth frames -q -o " + sw + " --frames 3 --seed 3", dir).status, 0);
    std::ostringstream cmd;
    cmd << "stitch -q";
    for (int i = 0; i < 3; ++i) {
      frames[i] = fs::path(sw) / ("frame_00" + std::to_string(i) + ".ply");
      cmd << ' ' << frames[i].string();
    }
    const std::string poses = (dir / "batch.json").string();
    cmd << " -o " << (dir / "batch.ply").string() << " --poses " << poses;
    EXPECT_EQ(pavecloud(cmd.str(), dir).status, 0);
    batchPoses = readJson(poses);
  }
};

// The same motions as the command-line stitch (ICP's sums may differ in the last bit).
void expectSamePoses(const nlohmann::json& a, const nlohmann::json& b, std::size_t frames) {
  ASSERT_EQ(a["frames"].size(), frames);
  for (std::size_t i = 0; i < frames; ++i) {
    EXPECT_EQ(a["frames"][i].value("registered", i == 0), b["frames"][i].value("registered", i == 0)) << i;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c)
        EXPECT_NEAR(a["frames"][i]["transform"][r][c].get<double>(),
                    b["frames"][i]["transform"][r][c].get<double>(), 1e-6)
            << "frame " << i;
  }
}

fs::path madeDirectory(const fs::path& dir) {
  fs::create_directories(dir);
  return dir;
}

// A sweep, and `stitch --follow` of an empty camera directory beside it, started in the background.
struct Following {
  Sweep sweep;
  fs::path camera, out, poses;
  Background run;
  explicit Following(const std::string& idle)
      : camera(madeDirectory(sweep.dir / "camera")), out(sweep.dir / "follow.ply"),
        poses(sweep.dir / "follow.json"), run({"stitch", "--follow", camera.string(), "--idle", idle, "-o",
                                               out.string(), "--poses", poses.string()},
                                              sweep.dir / "follow.log") {}
  // The camera writes frame i, whole.
  void put(int i) const { fs::copy_file(sweep.frames[i], camera / sweep.frames[i].filename()); }
};

TEST(StitchFollow, RegistersFramesAsTheyAreWrittenAndWaitsForOneHalfWritten) {
  Following f("2");
  auto& [s, camera, out, poses, run] = f;
  ASSERT_TRUE(run.started());
  f.put(0);
  ASSERT_TRUE(run.waitForLog("frame 1 ", 30s)) << run.log();
  // Frame 1 in two parts, 0.5 s apart: pavecloud finds it unreadable meanwhile and waits.
  const std::string bytes = bytesOf(s.frames[1]);
  writeBytes(camera / "frame_001.ply", bytes.substr(0, bytes.size() / 2));
  std::this_thread::sleep_for(500ms);
  EXPECT_EQ(run.log().find("frame 2 "), std::string::npos) << run.log();
  writeBytes(camera / "frame_001.ply", bytes.substr(bytes.size() / 2), std::ios::app);
  ASSERT_TRUE(run.waitForLog("frame 2 ", 30s)) << run.log();
  f.put(2);
  EXPECT_EQ(run.wait(), 0) << run.log(); // the sweep ends 2 s after its last frame
  ASSERT_TRUE(fs::exists(out)) << run.log();
  const nlohmann::json followed = readJson(poses);
  expectSamePoses(followed, s.batchPoses, 3);
  EXPECT_EQ(followed["frames"][1]["file"], (camera / "frame_001.ply").string());
  EXPECT_EQ(fs::file_size(out), fs::file_size(s.dir / "batch.ply"));
}

TEST(StitchFollow, SigintEndsTheSweepAndItsSectionIsWrittenWhole) {
  Following f("600");
  auto& [s, camera, out, poses, run] = f;
  ASSERT_TRUE(run.started());
  f.put(0);
  f.put(1);
  ASSERT_TRUE(run.waitForLog("frame 2 ", 30s)) << run.log();
  run.signal(SIGINT);
  EXPECT_EQ(run.wait(), 0) << run.log();
  expectSamePoses(
      readJson(poses),
      [&] {
        nlohmann::json two = s.batchPoses;
        two["frames"].erase(2);
        return two;
      }(),
      2);
  for (const fs::directory_entry& e : fs::directory_iterator(s.dir.path()))
    EXPECT_NE(e.path().filename().string()[0], '.') << "a temporary left: " << e.path();
}

// Frames that are all there when the sweep starts are read ahead of the stitch, in name order; a bad
// one after them ends the sweep after them, by name, and nothing is written: the frame is refused
// while the watcher that read it ahead may be waiting for the next, which it must not outlive.
TEST(StitchFollow, FramesReadAheadComeInNameOrderAndABadOneAfterThemEndsTheSweepByName) {
  Sweep s;
  const fs::path camera = madeDirectory(s.dir / "camera"), out = s.dir / "follow.ply";
  for (int i = 2; i >= 0; --i) fs::copy_file(s.frames[i], camera / s.frames[i].filename());
  writeBytes(camera / "frame_003.ply",
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
             "property float y\nproperty float z\nend_header\n0 0 1\n1 0 1\n0 1 1\n");
  const pave::test::CliRun r =
      pavecloud("stitch --follow " + camera.string() + " --idle 0.5 -o " + out.string(), s.dir);
  EXPECT_NE(r.status, 0);
  std::size_t at = 0;
  for (int i = 0; i < 3; ++i) {
    const std::string taken =
        "frame " + std::to_string(i + 1) + " " + (camera / s.frames[i].filename()).string();
    const std::size_t found = r.err.find(taken, at);
    ASSERT_NE(found, std::string::npos) << taken << " after " << at << " in\n" << r.err;
    at = found;
  }
  const std::string last = r.err.substr(r.err.rfind('\n', r.err.size() - 2) + 1);
  EXPECT_NE(last.find("frame_003.ply"), std::string::npos) << r.err;
  EXPECT_NE(last.find("at least 100 points"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

// A frame that reads but cannot be levelled (its points on a line) fails in its preparation, which
// runs beside the next frame's: the error still ends the command, once, and nothing is written.
TEST(StitchFollow, AFrameThatCannotBeLevelledEndsTheSweepAndNothingIsWritten) {
  Sweep s;
  const fs::path camera = madeDirectory(s.dir / "camera"), out = s.dir / "follow.ply";
  fs::copy_file(s.frames[0], camera / "a0.ply");
  std::string line = "ply\nformat ascii 1.0\nelement vertex 150\nproperty float x\nproperty float y\n"
                     "property float z\nend_header\n";
  for (int i = 0; i < 150; ++i) line += std::to_string(0.01 * i) + " 0 1\n";
  writeBytes(camera / "a1.ply", line);
  fs::copy_file(s.frames[1], camera / "a2.ply");
  const pave::test::CliRun r =
      pavecloud("stitch -q --follow " + camera.string() + " --idle 0.5 -o " + out.string(), s.dir);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("do not span a plane"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(StitchFollow, AFrameThatNeverReadsWholeIsRefusedByNameAndNothingIsWritten) {
  pave::test::Scratch dir;
  const fs::path camera = dir / "camera", out = dir / "follow.ply";
  fs::create_directories(camera);
  writeBytes(camera / "frame_000.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1000\n"
                                       "property float x\nproperty float y\nproperty float z\nend_header\n");
  const pave::test::CliRun r =
      pavecloud("stitch --follow " + camera.string() + " --idle 0.5 -o " + out.string(), dir);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("frame_000.ply"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(out));
  // Not a directory; neither frames nor --follow.
  EXPECT_NE(
      pavecloud("stitch --follow " + (camera / "frame_000.ply").string() + " -o " + out.string(), dir).status,
      0);
  EXPECT_NE(pavecloud("stitch -o " + out.string(), dir).status, 0);
}

} // namespace
