// `pavecloud detect` as users script it: orientation, the report, the labels, refusals.
#include "pave/io.hpp"
#include "pave/pipeline.hpp"

#include "cli_run.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <random>

namespace {

using pave::test::CliRun;
using pave::test::pavecloud;

// A rut's transverse shape (synth's): depth·(1 − (2u/w)²)² inside |u| < w/2.
double rut(double u, double width, double depth) {
  const double s = 2 * u / width;
  return std::abs(s) < 1 ? depth * (1 - s * s) * (1 - s * s) : 0.0;
}

// A camera 0.6 m above a road with one 15 mm rut along y at x = 0.1, as the sensor writes it:
// z = range along the optical axis toward the road, tilted by 3°.
pave::PointCloud cameraFrame() {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> noise(0, 0.0001);
  pave::PointCloud c;
  const Eigen::AngleAxisd tilt(0.05, Eigen::Vector3d::UnitX());
  for (double x = -0.35; x <= 0.35; x += 0.0015)
    for (double y = -0.3; y <= 0.3; y += 0.0015) {
      const Eigen::Vector3d road(x, y, 0.6 + rut(x - 0.1, 0.3, 0.015) + noise(rng)); // range grows in the rut
      const Eigen::Vector3d p = tilt * road;
      c.push_back(p.x(), p.y(), p.z());
    }
  c.coordinateType = pave::ScalarType::Float32;
  return c;
}

TEST(Detect, CameraFrameIsLevelledSensorSideUpAndItsRutMeasured) {
  pave::test::Scratch dir;
  const pave::PointCloud frame = cameraFrame();
  pave::writePly(frame, dir / "frame.ply", {.coordinates = pave::ScalarType::Float32});
  const CliRun r =
      pavecloud("detect " + (dir / "frame.ply").string() + " -o " + (dir / "report.json").string() +
                    " --labels " + (dir / "labels.ply").string(),
                dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(std::ifstream(dir / "report.json"));
  EXPECT_EQ(j["schema"], "pavecloud.report/1");
  EXPECT_EQ(j["orientation"]["kind"], "camera_frame");
  ASSERT_EQ(j["distresses"].size(), 1u) << j.dump(1);
  const auto& d = j["distresses"][0];
  EXPECT_EQ(d["class"], "rut");
  EXPECT_NEAR(d["max_depth_m"].get<double>(), 0.015, 0.001);
  // In the input's own coordinates: the rut's centre line at x = 0.1, y spread about 0, z ≈ range.
  EXPECT_NEAR(d["centroid"][0].get<double>(), 0.1, 0.02);
  EXPECT_NEAR(d["centroid"][2].get<double>(), 0.6, 0.05);
  // One transverse profile every 0.1 m: the straightedge depth of the rut in its wheel path.
  ASSERT_FALSE(j["sections"].empty());
  EXPECT_NEAR(j["sections"][0]["right"]["max_straightedge_m"].get<double>(), 0.015, 0.001);
  // Every input point, in input order, with its class.
  const pave::PointCloud labels = pave::readCloud(dir / "labels.ply");
  ASSERT_EQ(labels.size(), frame.size());
  EXPECT_NEAR(labels.world(123).z(), frame.world(123).z(), 1e-6);
  const pave::Attribute* cls = labels.attribute("class");
  ASSERT_NE(cls, nullptr);
  std::size_t rutPoints = 0;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const double u = frame.world(i).x() - 0.1;
    if (std::abs(u) < 0.08) rutPoints += cls->values[i] == 1;
  }
  EXPECT_GT(rutPoints, 0.9 * 0.16 / 0.0015 * 0.6 / 0.0015);
}

// Where up is known (--up z, or a CRS), a wall is no road. Without, the wall's plane is turned
// level: a scan with y up (a phone's) is a road like any other.
TEST(Detect, WallIsNoRoadWhereZIsUp) {
  pave::PointCloud wall;
  for (double y = 0; y < 2; y += 0.01)
    for (double z = 0; z < 2; z += 0.01) wall.push_back(5.0, y, z);
  pave::DetectParams zUp;
  zUp.up = pave::UpAxis::PlusZ;
  try {
    pave::detectDistresses(wall, zUp);
    FAIL() << "a wall was taken for a road";
  } catch (const pave::Error& e) {
    // More than road (heights spread over 2 m): the verticality method, which finds no road in it.
    EXPECT_NE(std::string(e.what()).find("no road"), std::string::npos) << e.what();
  }
  const pave::Detection d = pave::detectDistresses(wall);
  EXPECT_EQ(d.orientation, pave::Orientation::Levelled);
  // Up is the side of the origin, 5 m away along −x.
  EXPECT_NEAR((d.toLevelled.linear() * Eigen::Vector3d(-1, 0, 0)).z(), 1.0, 1e-6);
  EXPECT_TRUE(d.segmentation.distresses.empty());
}

TEST(Detect, IntactCrossSlopedLaneHasNoDistress) {
  pave::PointCloud lane;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, 0.0002);
  for (double x = 0; x < 3.75; x += 0.004)
    for (double y = 0; y < 2; y += 0.004)
      lane.push_back(x, y, 0.02 * x + 0.01 * y + noise(rng)); // 2 % cross slope, 1 % grade
  const pave::Detection d = pave::detectDistresses(lane);
  EXPECT_EQ(d.orientation, pave::Orientation::ZUp);
  EXPECT_TRUE(d.segmentation.distresses.empty());
  ASSERT_FALSE(d.intervals.empty());
  EXPECT_LT(d.intervals[0].left.maxStraightedge, 0.001);
}

TEST(Detect, BadInputNamesTheFile) {
  pave::test::Scratch dir;
  { std::ofstream(dir / "empty.xyz") << "x y z\n"; }
  const CliRun r =
      pavecloud("detect " + (dir / "empty.xyz").string() + " -o " + (dir / "r.json").string(), dir);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("empty.xyz"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "r.json"));
}

} // namespace

// A patch of road in a US state plane in international feet (EPSG 2994's unit): detected in metres,
// its positions given back in feet. The same patch in metres gives the same pothole.
TEST(Detect, CrsInFeetIsDetectedInMetresAndMappedBackToFeet) {
  constexpr double kFoot = 0.3048;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, 0.0002);
  pave::PointCloud metres, feet;
  const Eigen::Vector2d centre(0.9, 0.6), corner(2'000'000 * kFoot, 700'000 * kFoot); // m
  for (double x = 0; x < 1.8; x += 0.003)
    for (double y = 0; y < 1.2; y += 0.003) {
      const double r = std::hypot(x - centre.x(), y - centre.y());
      const double z = (r < 0.15 ? -0.03 : 0.0) + 0.01 * x + noise(rng);
      metres.push_back(corner.x() + x, corner.y() + y, 100 + z);
      feet.push_back((corner.x() + x) / kFoot, (corner.y() + y) / kFoot, (100 + z) / kFoot);
    }
  metres.crs.epsg = 32633;
  feet.crs.epsg = 2994;
  feet.crs.horizontalUnit = feet.crs.verticalUnit = kFoot;
  const pave::Detection m = pave::detectDistresses(metres), f = pave::detectDistresses(feet);
  ASSERT_EQ(m.segmentation.distresses.size(), 1u);
  ASSERT_EQ(f.segmentation.distresses.size(), 1u);
  const pave::Distress &a = m.segmentation.distresses[0], &b = f.segmentation.distresses[0];
  EXPECT_EQ(b.cls, pave::DistressClass::Pothole);
  EXPECT_NEAR(b.maxDepth, 0.03, 0.003);
  EXPECT_NEAR(b.maxDepth, a.maxDepth, 5e-4);
  EXPECT_NEAR(b.area, a.area, 0.05 * a.area);
  // Positions: the results' frame is metres; toLevelled maps the input (feet) there.
  const Eigen::Vector3d c = f.toLevelled.inverse() * (f.origin + b.centroid);
  EXPECT_NEAR(c.x(), (corner.x() + centre.x()) / kFoot, 0.02 / kFoot);
  EXPECT_NEAR(c.y(), (corner.y() + centre.y()) / kFoot, 0.02 / kFoot);
}
