// Default detection on each sensor's scan as it writes it (synth patch, written and read back):
// a hand-held depth camera's frame-filling pothole, a phone's y-up LiDAR, an organised cloud with NaN.
#include "pave/io.hpp"
#include "pave/pipeline.hpp"
#include "pave/synth.hpp"

#include "scratch.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace pave;
using namespace pave::synth;

namespace {

struct Scored {
  PointCloud cloud;
  Detection detection;
  double f1 = 0;          // pothole points, pixel F1
  double truthVolume = 0; // m³, the potholes' volume in view
  double foundVolume = 0; // m³, of the potholes found
};

Patch patchOf(std::uint64_t seed, PatchSensor sensor) {
  PatchParams p;
  p.seed = seed;
  p.sensor = sensor;
  return makePatch(p);
}

Scored detectPatch(const Patch& patch) {
  test::Scratch dir;
  writePatch(patch, dir.path());
  Scored s;
  s.cloud = readCloud(dir / (patch.params.sensor == PatchSensor::PhoneLidar ? "patch.las" : "patch.ply"));
  s.detection = detectDistresses(s.cloud);
  double tp = 0, fp = 0, fn = 0;
  for (std::size_t i = 0; i < s.cloud.size(); ++i) {
    const bool truth = patch.cls[inputIndex(s.cloud, i)] == PointClass::Pothole;
    const bool found = s.detection.segmentation.pointClass[i] == DistressClass::Pothole;
    tp += truth && found, fp += found && !truth, fn += truth && !found;
  }
  s.f1 = 2 * tp / (2 * tp + fp + fn);
  for (const PatchDistress& x : patch.distresses)
    if (x.truth.cls == PointClass::Pothole) s.truthVolume += x.volumeInView;
  for (const Distress& x : s.detection.segmentation.distresses)
    if (x.cls == DistressClass::Pothole) s.foundVolume += x.volume;
  return s;
}

} // namespace

// A pothole filling 60 % of a 0.54 × 0.41 m depth-camera frame and cut by its border: a pothole (not
// a rut as long as the frame), truncated, its volume that of the sand filling the part in view.
TEST(DetectSensors, DepthCameraPotholeFillingTheFrameIsATruncatedPothole) {
  const Patch patch = patchOf(1, PatchSensor::DepthCamera);
  ASSERT_TRUE(patch.draw.bigPothole);
  const Scored s = detectPatch(patch);
  EXPECT_GT(s.cloud.dropped.zero, 0u); // the camera's (0, 0, 0) pixels, dropped
  EXPECT_EQ(s.detection.orientation, Orientation::CameraFrame);
  ASSERT_EQ(s.detection.segmentation.distresses.size(), 1u);
  const Distress& d = s.detection.segmentation.distresses.front();
  EXPECT_EQ(d.cls, DistressClass::Pothole);
  EXPECT_TRUE(d.truncated);
  EXPECT_GT(s.f1, 0.95);
  EXPECT_NEAR(s.foundVolume, s.truthVolume, 0.05 * s.truthVolume);
}

// A phone's LiDAR scan: y up, LAS 1.2 with zero header bounds. Levelled with its up side up (no wall
// refused), the pothole found and measured.
TEST(DetectSensors, PhoneLidarWithYUpIsLevelledAndItsPotholeFound) {
  const Patch patch = patchOf(2, PatchSensor::PhoneLidar);
  const Scored s = detectPatch(patch);
  EXPECT_EQ(s.detection.orientation, Orientation::Levelled);
  // Up is up, but for the road's own cross fall and grade: the road plane is what is levelled.
  const double slope = std::atan(std::hypot(patch.draw.crossFall, patch.draw.grade));
  EXPECT_GT((s.detection.toLevelled.linear() * patch.up).z(), std::cos(slope + 0.01));
  EXPECT_GT(s.f1, 0.9);
  EXPECT_NEAR(s.foundVolume, s.truthVolume, 0.1 * s.truthVolume);
}

// An organised cloud (camera frame, row-major, NaN where a pixel has no depth): the NaN dropped and
// counted, the rest levelled as a camera frame, the pothole found.
TEST(DetectSensors, OrganisedCloudWithNaNPixelsIsDetected) {
  const Patch patch = patchOf(2, PatchSensor::Organised);
  const Scored s = detectPatch(patch);
  EXPECT_GT(s.cloud.dropped.nonFinite, 0u);
  EXPECT_EQ(s.detection.orientation, Orientation::CameraFrame);
  EXPECT_GT(s.f1, 0.9);
  EXPECT_NEAR(s.foundVolume, s.truthVolume, 0.1 * s.truthVolume);
}

// A phone scan's pothole cut by the scan's border, 45 % of whose samples (its floor, where it meets
// the border) returned nothing: the dark floor is the pothole's, up to the scan's field of view, and
// its volume that of the sand filling the part in view (14 % short when the floor's bay at the
// border was taken as outside the scan).
TEST(DetectSensors, PhoneLidarPotholeWithADarkFloorAtTheBorderHasItsVolumeInView) {
  const Patch patch = patchOf(12, PatchSensor::PhoneLidar);
  ASSERT_GT(patch.draw.potholeHoles, 0.4);
  const Scored s = detectPatch(patch);
  ASSERT_EQ(s.detection.segmentation.distresses.size(), 1u);
  const Distress& d = s.detection.segmentation.distresses.front();
  EXPECT_EQ(d.cls, DistressClass::Pothole);
  EXPECT_TRUE(d.truncated);
  EXPECT_NEAR(s.foundVolume, s.truthVolume, 0.05 * s.truthVolume);
}
