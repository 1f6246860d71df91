// Synthetic sensor scans (synth patch): each sensor's geometry and file as the real one writes it,
// the truth consistent with the surface, and the same seed giving the same bytes.
#include "paths.hpp"
#include "pave/io.hpp"
#include "pave/synth.hpp"

#include "dir_bytes.hpp"
#include "scratch.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <set>

namespace fs = std::filesystem;
using namespace pave;
using namespace pave::synth;

namespace {

constexpr PatchSensor kSensors[] = {PatchSensor::Stereo, PatchSensor::DepthCamera, PatchSensor::PhoneLidar,
                                    PatchSensor::Organised};

using test::dirBytes;
using test::readBytes;

// A patch kept small for the tests: a coarse spacing where the sensor allows it.
Patch smallPatch(PatchSensor sensor, std::uint64_t seed) {
  PatchParams p;
  p.sensor = sensor;
  p.seed = seed;
  p.spacing = sensor == PatchSensor::PhoneLidar ? 0.006 : 0.004;
  return makePatch(p);
}

bool valid(const Patch& patch, std::size_t i) { return patch.cls[i] != PointClass::NotRoad; }

// The unit normal of the least-squares plane through the valid points (PCA).
Eigen::Vector3d planeNormal(const Patch& patch) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  for (std::size_t i = 0; i < patch.cloud.size(); ++i)
    if (valid(patch, i)) {
      mean += patch.cloud.local(i);
      ++n;
    }
  mean /= static_cast<double>(n);
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < patch.cloud.size(); ++i)
    if (valid(patch, i)) {
      const Eigen::Vector3d d = patch.cloud.local(i) - mean;
      c += d * d.transpose();
    }
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(c).eigenvectors().col(0);
}

} // namespace

TEST(SynthPatch, SameSeedSameBytesForEverySensor) {
  test::Scratch dir;
  for (PatchSensor s : kSensors) {
    const std::string name(patchSensorName(s));
    writePatch(smallPatch(s, 5), dir / (name + "-a"));
    writePatch(smallPatch(s, 5), dir / (name + "-b"));
    writePatch(smallPatch(s, 6), dir / (name + "-c"));
    const auto a = dirBytes(dir / (name + "-a")), b = dirBytes(dir / (name + "-b")),
               c = dirBytes(dir / (name + "-c"));
    ASSERT_EQ(a.size(), 3u) << name;
    EXPECT_EQ(a.count(s == PatchSensor::PhoneLidar ? "patch.las" : "patch.ply"), 1u) << name;
    EXPECT_TRUE(a == b) << name;
    for (const auto& [file, bytes] : a) EXPECT_NE(bytes, c.at(file)) << name << " " << file;
  }
}

// Every draw is keyed by what it draws for, so one thread gives the same scans as many.
TEST(SynthPatch, ScansAreIndependentOfThreadCount) {
  for (PatchSensor s : {PatchSensor::DepthCamera, PatchSensor::PhoneLidar}) {
    const Patch many = smallPatch(s, 8);
    tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
    const Patch one = smallPatch(s, 8);
    EXPECT_EQ(many.cloud.x, one.cloud.x) << patchSensorName(s);
    EXPECT_EQ(many.cloud.z, one.cloud.z) << patchSensorName(s);
    EXPECT_EQ(many.distress, one.distress) << patchSensorName(s);
    ASSERT_EQ(many.distresses.size(), one.distresses.size());
    for (std::size_t k = 0; k < one.distresses.size(); ++k)
      EXPECT_EQ(many.distresses[k].volumeInView, one.distresses[k].volumeInView) << patchSensorName(s);
  }
}

TEST(SynthPatch, DrawsVaryWithinTheirRanges) {
  for (PatchSensor s : kSensors) {
    std::set<TexturePreset> textures;
    int big = 0, cracks = 0, depressions = 0, swollen = 0;
    double spacingLo = 1, spacingHi = 0, fieldLo = 10, fieldHi = 0;
    for (std::uint64_t seed = 1; seed <= 60; ++seed) {
      PatchParams p;
      p.sensor = s;
      p.seed = seed;
      const PatchDraw d = drawPatch(p);
      textures.insert(d.texture);
      big += d.bigPothole;
      cracks += d.crack;
      depressions += d.depression;
      swollen += d.swell > 0;
      EXPECT_GE(d.potholes + d.bigPothole + d.crack + d.depression, 1);
      EXPECT_LE(std::abs(d.crossFall), 0.04);
      EXPECT_LE(d.swell, 0.01);
      EXPECT_GE(d.noise, 0.0005);
      EXPECT_LE(d.noise, 0.003);
      EXPECT_LE(d.fieldX * d.fieldY / (d.spacing * d.spacing), 1.21e6);
      spacingLo = std::min(spacingLo, d.spacing);
      spacingHi = std::max(spacingHi, d.spacing);
      fieldLo = std::min(fieldLo, d.fieldX);
      fieldHi = std::max(fieldHi, d.fieldX);
    }
    const std::string name(patchSensorName(s));
    EXPECT_GE(textures.size(), 5u) << name;
    EXPECT_GT(cracks, 5) << name;
    EXPECT_GT(swollen, 25) << name;
    EXPECT_GE(spacingLo, 0.0015 - 1e-9) << name;
    EXPECT_LE(spacingHi, 0.01 + 1e-9) << name;
    EXPECT_GE(fieldLo, 0.45 - 0.01) << name;
    EXPECT_LE(fieldHi, 2.0 + 0.01) << name;
    if (s == PatchSensor::DepthCamera) {
      EXPECT_GT(big, 35) << name; // the pothole fills much of the frame most of the time
    } else {
      EXPECT_GT(depressions, 3) << name;
    }
  }
}

// Stereo: a z-up grid like the real height maps, x = column·spacing and y = row·spacing from 0, z
// minus the median, holes left out; truth_class 2 exactly on the pothole points.
TEST(SynthPatch, StereoIsAZUpGridFromZeroAroundTheMedian) {
  const Patch patch = smallPatch(PatchSensor::Stereo, 3);
  const PointCloud& c = patch.cloud;
  const double s = patch.draw.spacing;
  ASSERT_LT(c.size(), static_cast<std::size_t>(patch.columns * patch.rows));
  EXPECT_GT(c.size(), static_cast<std::size_t>(patch.columns * patch.rows) * 8 / 10);
  std::vector<double> z = c.z;
  std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(z.size() / 2), z.end());
  EXPECT_NEAR(z[z.size() / 2], 0, 1e-6);
  const Attribute* truthClass = c.attribute("truth_class");
  ASSERT_NE(truthClass, nullptr);
  double yPrevious = 1e9;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const double col = c.x[i] / s, row = c.y[i] / s;
    ASSERT_NEAR(col, std::round(col), 1e-4);
    ASSERT_NEAR(row, std::round(row), 1e-4);
    EXPECT_LE(c.y[i], yPrevious + 1e-9); // rows from the top down
    yPrevious = c.y[i];
    EXPECT_EQ(truthClass->values[i], patch.cls[i] == PointClass::Pothole ? 2 : 0);
    // The scene's surface under the point, within the noise.
    const Eigen::Vector3d q = patch.sceneToCloud.inverse() * c.local(i);
    EXPECT_EQ(patch.surface.sample(q.x(), q.y()).distress, patch.distress[i]);
  }
  EXPECT_EQ(patch.up, Eigen::Vector3d::UnitZ());
}

// Phone LiDAR: y is up (the road plane's normal is +y within the tilt and the cross fall), in a LAS 1.2
// written as libLAS leaves it: header bounds all zero, system identifier "libLAS", unordered.
TEST(SynthPatch, PhoneLidarIsYUpInALibLasFileWithZeroBounds) {
  test::Scratch dir;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    const Patch patch = smallPatch(PatchSensor::PhoneLidar, seed);
    const Eigen::Vector3d n = planeNormal(patch);
    const double angle = std::acos(std::min(1.0, std::abs(n.y())));
    EXPECT_LT(angle,
              patch.draw.tilt + std::atan(std::abs(patch.draw.crossFall)) + std::abs(patch.draw.grade) + 0.01)
        << "seed " << seed;
    EXPECT_NEAR(patch.up.y(), std::cos(patch.draw.tilt), 1e-9);
    // Unordered: neighbours in the file are not neighbours on the road.
    double step = 0;
    for (std::size_t i = 1; i < 200; ++i) step += (patch.cloud.local(i) - patch.cloud.local(i - 1)).norm();
    EXPECT_GT(step / 199, 10 * patch.draw.spacing);

    writePatch(patch, dir / "p");
    const std::string las = readBytes(dir / "p" / "patch.las");
    ASSERT_GT(las.size(), 227u);
    EXPECT_EQ(las.substr(0, 4), "LASF");
    EXPECT_EQ(las[24], 1);
    EXPECT_EQ(las[25], 2);
    EXPECT_EQ(std::string(las.c_str() + 26), "libLAS");
    EXPECT_EQ(static_cast<int>(las[104]), patch.draw.lasPointFormat);
    for (int k = 0; k < 6; ++k) {
      double v = 1;
      std::memcpy(&v, las.data() + 179 + 8 * k, 8);
      EXPECT_EQ(v, 0.0) << "header bound " << k;
    }
    const PointCloud back = readCloud(dir / "p" / "patch.las");
    ASSERT_EQ(back.size(), patch.cloud.size());
    for (std::size_t i = 0; i < back.size(); i += 37)
      EXPECT_NEAR((back.world(i) - patch.cloud.world(i)).norm(), 0, 1e-9);
    const PointCloud truth = readCloud(dir / "p" / "truth.ply");
    ASSERT_EQ(truth.size(), back.size());
    EXPECT_EQ(truth.x, patch.cloud.x);
  }
}

// A hand-held depth camera: every pixel, invalid ones exactly (0, 0, 0), the rest in front of it; most
// frames hold a big pothole cut by the border.
TEST(SynthPatch, DepthCameraWritesInvalidPixelsAsExactZeros) {
  test::Scratch dir;
  int cut = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    const Patch patch = smallPatch(PatchSensor::DepthCamera, seed);
    const PointCloud& c = patch.cloud;
    ASSERT_EQ(c.size(), static_cast<std::size_t>(patch.camera.columns * patch.camera.rows));
    std::size_t invalid = 0;
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (!valid(patch, i)) {
        ++invalid;
        ASSERT_EQ(c.x[i], 0.0);
        ASSERT_EQ(c.y[i], 0.0);
        ASSERT_EQ(c.z[i], 0.0);
        continue;
      }
      EXPECT_GT(c.z[i], 0.2);
      // Pixel order: the point projects into its own pixel (within the range noise's shift).
      const double u = patch.camera.f * c.x[i] / c.z[i] + patch.camera.cx;
      const double v = patch.camera.f * c.y[i] / c.z[i] + patch.camera.cy;
      EXPECT_NEAR(u, static_cast<double>(i % static_cast<std::size_t>(patch.camera.columns)) + 0.5, 1e-3);
      EXPECT_NEAR(v, static_cast<double>(i / static_cast<std::size_t>(patch.camera.columns)) + 0.5, 1e-3);
    }
    EXPECT_GT(invalid, 0u);
    EXPECT_LT(invalid, c.size() / 2);
    // Up is toward the camera, within the tilt.
    EXPECT_NEAR(-patch.up.z(), std::cos(patch.draw.tilt), 1e-9);
    for (const PatchDistress& t : patch.distresses)
      cut += t.truth.cls == PointClass::Pothole && t.truncated &&
             t.areaInView > 0.2 * patch.draw.fieldX * patch.draw.fieldY;
    if (seed == 1) {
      writePatch(patch, dir / "d");
      // The reader drops the (0, 0, 0) pixels and records where they were.
      const PointCloud back = readCloud(dir / "d" / "patch.ply");
      ASSERT_EQ(back.inputPoints(), c.size());
      EXPECT_EQ(back.dropped.zero, back.dropped.count());
      for (std::size_t i = 0; i < back.size(); ++i) ASSERT_EQ(back.z[i], c.z[inputIndex(back, i)]);
    }
  }
  EXPECT_GE(cut, 3);
}

// An organised cloud: width × height points in row-major order, invalid pixels NaN (read as raw bytes:
// pave's readers refuse NaN coordinates), PCL's obj_info lines; truth.ply the same points.
TEST(SynthPatch, OrganisedHasEveryPixelWithNaNForInvalid) {
  test::Scratch dir;
  const Patch patch = smallPatch(PatchSensor::Organised, 2);
  writePatch(patch, dir / "o");
  const std::size_t n =
      static_cast<std::size_t>(patch.camera.columns) * static_cast<std::size_t>(patch.camera.rows);
  for (const char* file : {"patch.ply", "truth.ply"}) {
    const std::string bytes = readBytes(dir / "o" / file);
    const std::size_t end = bytes.find("end_header\n");
    ASSERT_NE(end, std::string::npos);
    const std::string header = bytes.substr(0, end);
    EXPECT_NE(header.find("element vertex " + std::to_string(n) + "\n"), std::string::npos);
    EXPECT_NE(header.find("obj_info num_cols " + std::to_string(patch.camera.columns) + "\n"),
              std::string::npos);
    EXPECT_NE(header.find("obj_info num_rows " + std::to_string(patch.camera.rows) + "\n"),
              std::string::npos);
    const bool labels = std::string(file) == "truth.ply";
    const std::size_t record = labels ? 20 : 12, data = end + 11;
    ASSERT_EQ(bytes.size(), data + n * record) << file;
    std::size_t nan = 0;
    for (std::size_t i = 0; i < n; ++i) {
      float xyz[3];
      std::memcpy(xyz, bytes.data() + data + i * record, 12);
      const bool bad = std::isnan(xyz[0]);
      EXPECT_EQ(bad, std::isnan(xyz[1]) && std::isnan(xyz[2]));
      EXPECT_EQ(bad, !valid(patch, i));
      nan += bad;
      if (labels) {
        std::int32_t cls = 0;
        std::memcpy(&cls, bytes.data() + data + i * record + 12, 4);
        EXPECT_EQ(cls, static_cast<int>(patch.cls[i]));
      }
    }
    EXPECT_GT(nan, 0u) << file;
  }
}

// Oracle: a pothole's truth volume is the numeric integral of intactHeight − height over its footprint
// (1 mm lattice, brute force); the part in view never exceeds it; truncated exactly when some of the
// footprint lies outside the field of view.
TEST(SynthPatch, TruthVolumesAreTheIntegralBelowTheIntactSurface) {
  int potholes = 0, truncated = 0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const Patch patch = smallPatch(PatchSensor::Stereo, seed);
    const Surface& s = patch.surface;
    const double half = patch.draw.spacing / 2;
    const Eigen::Vector3d lo = patch.sceneToCloud.inverse() * Eigen::Vector3d(-half, -half, 0);
    const Eigen::AlignedBox2d field(lo.head<2>(), lo.head<2>() + Eigen::Vector2d(patch.columns, patch.rows) *
                                                                     patch.draw.spacing);
    for (const PatchDistress& t : patch.distresses) {
      EXPECT_LE(t.volumeInView, t.truth.volume * (1 + 1e-12));
      EXPECT_LE(t.areaInView, t.truth.area * (1 + 1e-12));
      if (t.truth.cls != PointClass::Pothole) continue;
      ++potholes;
      Eigen::AlignedBox2d box;
      for (const auto& v : t.truth.polygon) box.extend(v);
      double volume = 0;
      bool outside = false;
      constexpr double cell = 0.001;
      for (double y = std::floor(box.min().y() / cell) * cell; y <= box.max().y() + cell; y += cell)
        for (double x = std::floor(box.min().x() / cell) * cell; x <= box.max().x() + cell; x += cell) {
          if (s.sample(x, y).distress != t.truth.id) continue;
          volume += (s.intactHeight(x, y) - s.height(x, y)) * cell * cell;
          outside = outside || !field.contains(Eigen::Vector2d(x, y));
        }
      EXPECT_NEAR(t.truth.volume, volume, 0.01 * volume) << "seed " << seed << " pothole " << t.truth.id;
      EXPECT_EQ(t.truncated, outside) << "seed " << seed << " pothole " << t.truth.id;
      truncated += t.truncated;
      if (!t.truncated) {
        EXPECT_DOUBLE_EQ(t.volumeInView, t.truth.volume);
      }
    }
  }
  EXPECT_GE(potholes, 4);
  EXPECT_GE(truncated, 1);
}

// The labels are those of the surface where the sensor's ray or sample met it.
TEST(SynthPatch, LabelsAreTheSurfacesWhereThePointsLie) {
  for (PatchSensor sensor : {PatchSensor::DepthCamera, PatchSensor::PhoneLidar}) {
    const Patch patch = smallPatch(sensor, 4);
    const RigidTransform toScene = patch.sceneToCloud.inverse();
    std::size_t agree = 0, all = 0, distressed = 0;
    std::vector<double> off;
    for (std::size_t i = 0; i < patch.cloud.size(); ++i) {
      if (!valid(patch, i)) continue;
      const Eigen::Vector3d q = toScene * patch.cloud.world(i);
      const SurfacePoint p = patch.surface.sample(q.x(), q.y());
      ++all;
      agree += p.cls == patch.cls[i] && p.distress == patch.distress[i];
      distressed += patch.distress[i] != 0;
      off.push_back(std::abs(q.z() - p.z));
    }
    // Noise σ ≤ 3 mm; the sensor's window mixes heights across pothole walls.
    std::nth_element(off.begin(), off.begin() + static_cast<std::ptrdiff_t>(off.size() * 95 / 100),
                     off.end());
    EXPECT_LT(off[off.size() * 95 / 100], 0.01) << patchSensorName(sensor);
    EXPECT_GT(distressed, 100u) << patchSensorName(sensor);
    EXPECT_GT(agree, all * 97 / 100) << patchSensorName(sensor); // the noise moves points across outlines
  }
}

TEST(SynthCli, PatchCommandWritesEachSensorAndRejectsAnUnknownOne) {
  test::Scratch dir;
  for (const char* sensor : {"stereo", "phone-lidar"}) {
    const std::string out = (dir / sensor).string();
    ASSERT_EQ(std::system((std::string(PAVE_CLI) + " -q synth patch --sensor " + sensor +
                           " --spacing 0.006 --seed 2 --texture chip-seal -o " + out)
                              .c_str()),
              0);
    EXPECT_TRUE(fs::exists(dir / sensor / "truth.json"));
    EXPECT_NE(readBytes(dir / sensor / "truth.json").find("\"chip-seal\""), std::string::npos);
  }
  EXPECT_NE(std::system((std::string(PAVE_CLI) + " -q synth patch --sensor sonar -o " + (dir / "x").string() +
                         " 2>/dev/null")
                            .c_str()),
            0);
}

// ---- synth section

namespace {

SectionParams smallSection(std::uint64_t seed, bool variety) {
  SectionParams p;
  p.seed = seed;
  p.variety = variety;
  p.width = 3.75;
  p.length = 1.0;
  p.spacing = 0.003;
  p.textureCell = 0.0015;
  return p;
}

} // namespace

TEST(SynthSection, SameSeedSameBytes) {
  test::Scratch dir;
  writeSection(makeSection(smallSection(3, true)), dir / "a");
  writeSection(makeSection(smallSection(3, true)), dir / "b");
  writeSection(makeSection(smallSection(4, true)), dir / "c");
  const auto a = dirBytes(dir / "a"), b = dirBytes(dir / "b"), c = dirBytes(dir / "c");
  ASSERT_EQ(a.size(), 3u);
  EXPECT_TRUE(a == b);
  for (const auto& [file, bytes] : a) EXPECT_NE(bytes, c.at(file)) << file;
  const PointCloud cloud = readCloud(dir / "a" / "section.ply"),
                   labels = readCloud(dir / "a" / "section_labels.ply");
  ASSERT_EQ(cloud.size(), labels.size());
  EXPECT_EQ(cloud.z, labels.z);
  EXPECT_TRUE(cloud.attributes.empty());
  EXPECT_NE(labels.attribute("class"), nullptr);
}

// The points lie on the surface within the drawn noise, on a ~spacing grid with the drawn dropouts,
// labelled as the surface is where they lie.
TEST(SynthSection, PointsLieOnTheSurfaceAtTheDrawnNoise) {
  const Section s = makeSection(smallSection(5, true));
  const SectionParams& p = s.params;
  const double nodes = std::ceil(p.width / p.spacing) * std::ceil(p.length / p.spacing);
  EXPECT_NEAR(static_cast<double>(s.cloud.size()), nodes * (1 - s.draw.dropout), 0.01 * nodes);
  std::vector<double> residual;
  for (std::size_t i = 0; i < s.cloud.size(); ++i) {
    const double x = s.cloud.x[i], y = s.cloud.y[i];
    const SurfacePoint q = s.surface.sample(x, y);
    residual.push_back(std::abs(s.cloud.z[i] - q.z));
    ASSERT_EQ(q.distress, s.distress[i]);
    ASSERT_EQ(q.cls, s.cls[i]);
  }
  std::nth_element(residual.begin(), residual.begin() + static_cast<std::ptrdiff_t>(residual.size() / 2),
                   residual.end());
  EXPECT_NEAR(residual[residual.size() / 2] / 0.6745, s.draw.noise, 0.1 * s.draw.noise); // robust σ
}

// Without --variety: the other model's lane (2 % cross fall, a 3 mm sag, shallow ruts in both wheel
// paths, a pothole and a crack between them, a manhole or a marking).
TEST(SynthSection, DefaultIsTheOtherModelsLane) {
  SectionParams p = smallSection(1, false);
  p.length = 2.0;
  p.spacing = 0.004;
  for (std::uint64_t seed : {1, 2}) {
    p.seed = seed;
    const Section s = makeSection(p);
    const SurfaceParams& sp = s.surface.params();
    EXPECT_EQ(sp.crossSlope, 0.02);
    EXPECT_EQ(sp.sag, 0.003);
    EXPECT_EQ(sp.texture.fieldRms, texturePreset(TexturePreset::Dense).fieldRms);
    EXPECT_EQ(sp.manholes.size() + sp.markings.size(), 1u);
    std::map<PointClass, int> counts;
    for (const DistressTruth& t : s.distresses) {
      ++counts[t.cls];
      if (t.cls == PointClass::Rut) {
        EXPECT_GE(t.maxDepth, 0.003 - 1e-9);
        EXPECT_LE(t.maxDepth, 0.015 + 1e-9);
      } else { // between the wheel paths
        EXPECT_GT(t.centroid.x(), p.width / 2 - 0.9);
        EXPECT_LT(t.centroid.x(), p.width / 2 + 0.9);
      }
    }
    EXPECT_EQ(counts[PointClass::Rut], 2);
    EXPECT_EQ(counts[PointClass::Pothole], 1);
    EXPECT_EQ(counts[PointClass::Crack], 1);
  }
}

TEST(SynthSection, VarietyDrawsEveryPresetCrownCoversAndMarkings) {
  std::set<TexturePreset> textures;
  int crowned = 0, manholes = 0, markings = 0, noRuts = 0, threeCracks = 0;
  for (std::uint64_t seed = 1; seed <= 80; ++seed) {
    const SectionDraw d = drawSection(smallSection(seed, true));
    textures.insert(d.texture);
    crowned += d.crown;
    manholes += d.manhole;
    markings += d.marking;
    noRuts += d.ruts == 0;
    threeCracks += d.cracks == 3;
    EXPECT_LE(d.crossFall, 0.04);
    EXPECT_LE(d.sag, 0.005);
    EXPECT_GE(d.noise, 0.0001);
    EXPECT_LE(d.noise, 0.0003);
    EXPECT_LE(d.ranges.rutDepthMax, 0.04);
  }
  EXPECT_EQ(textures.size(), kTexturePresets.size());
  EXPECT_GT(crowned, 10);
  EXPECT_GT(manholes, 10);
  EXPECT_GT(markings, 10);
  EXPECT_GT(noRuts, 10);
  EXPECT_GT(threeCracks, 10);
}

TEST(SynthCli, RoadInFeetWithVarietyAndSectionCommands) {
  test::Scratch dir;
  const std::string cli = std::string(PAVE_CLI) + " -q synth ";
  ASSERT_EQ(std::system((cli + "road --units us-ft --variety --seed 4 --length 3 --spacing 0.04 -o " +
                         (dir / "road").string())
                            .c_str()),
            0);
  const std::string road = readBytes(dir / "road" / "truth.json");
  EXPECT_NE(road.find("\"us-ft\""), std::string::npos);
  EXPECT_NE(road.find("\"drawn\""), std::string::npos);
  EXPECT_NE(road.find("\"spacing_m\": 0.04"), std::string::npos); // an option given wins over the draw
  const PointCloud las = readCloud(dir / "road" / "road.las");
  EXPECT_EQ(las.crs.epsg, 2903);
  EXPECT_DOUBLE_EQ(las.crs.horizontalUnit, 1200.0 / 3937.0); // US survey feet, z too
  EXPECT_DOUBLE_EQ(las.crs.verticalUnit, 1200.0 / 3937.0);
  ASSERT_EQ(std::system((cli + "section --variety --seed 2 --width 1.5 --length 0.6 --spacing 0.004 -o " +
                         (dir / "section").string())
                            .c_str()),
            0);
  EXPECT_TRUE(fs::exists(dir / "section" / "section_labels.ply"));
  EXPECT_NE(readBytes(dir / "section" / "truth.json").find("pavecloud.synth.section/1"), std::string::npos);
}
