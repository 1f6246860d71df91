// Invalid points as sensors write them (NaN, inf, (0, 0, 0)) through the command as users script it:
// dropped with one line on stderr, refused with --strict, back at their places in LABELS.ply, paired
// by eval segmentation; and what info says about them, and about the reader's notes.
#include "pave/io.hpp"

#include "cli_run.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <set>

namespace {

using pave::test::CliRun;
using pave::test::pavecloud;

// A level 1.2 × 0.8 m patch of road (z up, 2 mm grid) with a 12 mm deep pothole, small enough to detect
// quickly.
pave::PointCloud roadPatch() {
  std::mt19937_64 rng(8);
  std::normal_distribution<double> noise(0, 0.0002);
  pave::PointCloud c;
  for (double x = 0.001; x < 1.2; x += 0.002)
    for (double y = 0.001; y < 0.8; y += 0.002) {
      const double r = std::hypot(x - 0.6, y - 0.4);
      c.push_back(x, y, (r < 0.08 ? -0.012 * (1 - (r / 0.08) * (r / 0.08)) : 0.0) + noise(rng));
    }
  c.coordinateType = pave::ScalarType::Float32;
  return c;
}

// Every input point of a LABELS.ply as the file holds it (x y z float, int class, int distress),
// parsed here rather than by the reader that drops invalid points.
struct Label {
  Eigen::Vector3f xyz;
  int cls, distress;
};
std::vector<Label> rawLabels(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  const std::string bytes{std::istreambuf_iterator<char>(in), {}};
  const std::size_t start = bytes.find("end_header\n") + 11;
  EXPECT_NE(bytes.find("property float x\nproperty float y\nproperty float z\nproperty int class\n"
                       "property int distress\n"),
            std::string::npos);
  std::vector<Label> out((bytes.size() - start) / 20);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const char* p = bytes.data() + start + 20 * i;
    std::memcpy(out[i].xyz.data(), p, 12);
    std::memcpy(&out[i].cls, p + 12, 4);
    std::memcpy(&out[i].distress, p + 16, 4);
  }
  return out;
}

// The patch as a sensor writes it: NaN pixels, an inf and (0, 0, 0) no-returns interleaved.
struct SensorFile {
  pave::PointCloud cloud; // with the invalid points, as written
  std::set<std::size_t> invalid;
};
SensorFile sensorFile() {
  const pave::PointCloud patch = roadPatch();
  SensorFile f;
  f.cloud.coordinateType = pave::ScalarType::Float32;
  for (std::size_t i = 0; i < patch.size(); ++i) {
    if (i % 101 == 0 || i == 7) {
      f.invalid.insert(f.cloud.size());
      const double nan = std::nan("");
      f.cloud.push_back(i % 2 ? nan : 0.0, i % 2 ? 0.0 : 0.0, i == 7 ? INFINITY : i % 2 ? nan : 0.0);
    }
    f.cloud.push_back(patch.world(i).x(), patch.world(i).y(), patch.world(i).z());
  }
  return f;
}

TEST(InvalidPoints, DetectDropsThemWithOneLineAndLabelsKeepThemAtTheirIndices) {
  pave::test::Scratch dir;
  const SensorFile f = sensorFile();
  const std::string input = (dir / "frame.ply").string();
  pave::writePly(f.cloud, input, {.coordinates = pave::ScalarType::Float32, .nonFiniteCoordinates = true});
  const std::string labels = (dir / "labels.ply").string();
  const CliRun r =
      pavecloud("detect " + input + " -o " + (dir / "r.json").string() + " --labels " + labels, dir);
  ASSERT_EQ(r.status, 0) << r.err;
  std::size_t nan = 0, zero = 0;
  for (std::size_t i : f.invalid) (std::isfinite(f.cloud.x[i] + f.cloud.z[i]) ? zero : nan) += 1;
  const std::size_t kept = f.cloud.size() - f.invalid.size();
  const std::string line = "read: " + input + ": " + std::to_string(f.invalid.size()) +
                           " invalid points dropped (" + std::to_string(nan) + " NaN/inf, " +
                           std::to_string(zero) + " at (0, 0, 0)); " + std::to_string(kept) + " kept\n";
  EXPECT_NE(r.err.find(line), std::string::npos) << r.err;
  const auto report = nlohmann::json::parse(std::ifstream(dir / "r.json"));
  EXPECT_EQ(report["points"], kept);
  EXPECT_EQ(report["dropped"]["zero"], zero);
  ASSERT_GE(report["distresses"].size(), 1u) << report.dump(1);

  const std::vector<Label> all = rawLabels(labels);
  ASSERT_EQ(all.size(), f.cloud.size());
  int found = 0;
  for (std::size_t i = 0; i < all.size(); ++i) {
    const Eigen::Vector3f in = f.cloud.world(i).cast<float>();
    if (f.invalid.count(i)) {
      ASSERT_EQ(all[i].cls, -1) << i;
      ASSERT_EQ(all[i].distress, 0) << i;
      ASSERT_EQ(std::isnan(all[i].xyz.x()), std::isnan(in.x())) << i; // as read: NaN, inf or 0
      if (!std::isnan(in.x())) {
        ASSERT_EQ(all[i].xyz, in) << i;
      }
      continue;
    }
    ASSERT_EQ(all[i].xyz, in) << i; // the kept points in input order
    ASSERT_GE(all[i].cls, 0) << i;
    found += all[i].cls > 0;
  }
  EXPECT_GT(found, 100); // the pothole's points

  // Scored against itself: the invalid points pair up and are not scored.
  const CliRun same = pavecloud("eval segmentation " + labels + " --truth " + labels + " --json", dir);
  ASSERT_EQ(same.status, 0) << same.err;
  EXPECT_EQ(nlohmann::json::parse(same.out)["points"], kept);
  EXPECT_EQ(nlohmann::json::parse(same.out)["accuracy"], 1.0);
  // Against labels without them: not the same points.
  pave::PointCloud valid = pave::readCloud(labels);
  valid.dropped = {};
  pave::writePly(valid, dir / "valid.ply");
  const CliRun other =
      pavecloud("-q eval segmentation " + labels + " --truth " + (dir / "valid.ply").string(), dir);
  EXPECT_NE(other.status, 0);
  EXPECT_NE(other.err.find("valid.ply: point 0: the invalid points differ"), std::string::npos) << other.err;
  EXPECT_EQ(other.err.find('\n'), other.err.size() - 1) << other.err;
}

TEST(InvalidPoints, StrictRefusesInOneLineNamingTheFileThePlaceAndThePoint) {
  pave::test::Scratch dir;
  const SensorFile f = sensorFile();
  const std::string input = (dir / "frame.ply").string();
  pave::writePly(f.cloud, input, {.coordinates = pave::ScalarType::Float32, .nonFiniteCoordinates = true});
  for (const std::string& command :
       {"detect --strict -o " + (dir / "r.json").string() + " ", std::string("info --strict "),
        "stitch --strict -o " + (dir / "s.ply").string() + " "}) {
    const CliRun r = pavecloud(command + input, dir);
    EXPECT_NE(r.status, 0) << command;
    EXPECT_NE(r.err.find("ply: " + input + ": byte "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(": vertex 0 of " + std::to_string(f.cloud.size()) + " is at (0, 0, 0)"),
              std::string::npos)
        << r.err;
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "r.json"));
}

TEST(InvalidPoints, InfoShowsTheDroppedCountsInTextAndJson) {
  pave::test::Scratch dir;
  const std::string file = (dir / "c.xyz").string();
  std::ofstream(file) << "1 2 3\nnan nan nan\n0 0 0\n4 5 6\n0 0 0\n";
  const CliRun text = pavecloud("info " + file, dir);
  ASSERT_EQ(text.status, 0) << text.err;
  EXPECT_NE(text.out.find("  points       2 "), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("  dropped      3 invalid of 5 in the file (1 NaN/inf, 2 at (0, 0, 0))"),
            std::string::npos)
      << text.out;
  const CliRun json = pavecloud("info --json " + file, dir);
  ASSERT_EQ(json.status, 0) << json.err;
  const auto j = nlohmann::json::parse(json.out);
  EXPECT_EQ(j["dropped"]["non_finite"], 1);
  EXPECT_EQ(j["dropped"]["zero"], 2);
  EXPECT_EQ(j["points"], 2);
}

TEST(InvalidPoints, WrongLasHeaderBoundsAreOneNoteLineOnStderrAndInInfo) {
  pave::test::Scratch dir;
  const pave::PointCloud patch = roadPatch();
  pave::writeLas(patch, dir / "phone.las");
  { // libLAS 1.2 as phone apps use it: the six bounds at byte 179 left zero
    std::fstream f(dir / "phone.las", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(179);
    const std::string zeros(48, '\0');
    f.write(zeros.data(), 48);
  }
  const std::string file = (dir / "phone.las").string();
  const CliRun info = pavecloud("info " + file, dir);
  ASSERT_EQ(info.status, 0) << info.err;
  EXPECT_NE(info.out.find("  note         header bounds (x 0.0000 .. 0.0000"), std::string::npos) << info.out;
  const CliRun detect = pavecloud("detect " + file + " -o " + (dir / "r.json").string(), dir);
  ASSERT_EQ(detect.status, 0) << detect.err;
  EXPECT_NE(detect.err.find("read: " + file + ": header bounds (x 0.0000"), std::string::npos) << detect.err;
}

} // namespace
