// The UAV method end to end (issue 6): against the truth of a synthetic road; bad input refused with
// a clear reason; the t distribution against table values; the commands.
#include "cli_run.hpp"
#include "pave/eval.hpp"
#include "pave/geometry.hpp"
#include "pave/io.hpp"
#include "pave/pipeline.hpp"
#include "pave/synth.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <iomanip>
#include <map>
#include <tuple>

namespace {

using pave::test::CliRun;
using pave::test::pavecloud;

const pave::synth::RoadSurvey& smallRoad() {
  static const pave::synth::RoadSurvey road = [] {
    pave::synth::RoadParams rp;
    rp.seed = 2;
    rp.length = 10;
    rp.spacing = 0.015;
    rp.potholesPer100m = 30;
    rp.rutsPer100m = 20;
    return pave::synth::makeRoad(rp);
  }();
  return road;
}

std::string refusal(const pave::PointCloud& c, const pave::VerticalityParams& p = {}) {
  try {
    pave::detectByVerticality(c, p);
  } catch (const pave::Error& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(Uav, SyntheticRoadDistressesFoundClassedAndMeasured) {
  const auto& road = smallRoad();
  const pave::UavDetection r = pave::detectByVerticality(road.cloud);
  const auto& seg = r.detection.segmentation;
  const pave::Attribute* truthId = road.cloud.attribute("distress");
  int required = 0;
  for (const auto& t : road.distresses) {
    if (!(t.maxDepth > 0.01 && t.width > 0.1)) continue;
    ++required;
    // The detected distress holding most of this truth's points.
    std::map<int, int> votes;
    for (std::size_t i = 0; i < road.cloud.size(); ++i)
      if (truthId->values[i] == t.id && seg.pointDistress[i] > 0) ++votes[seg.pointDistress[i]];
    ASSERT_FALSE(votes.empty()) << "truth distress " << t.id << " not found";
    const int id = std::max_element(votes.begin(), votes.end(), [](auto& a, auto& b) {
                     return a.second < b.second;
                   })->first;
    const pave::Distress& d = seg.distresses[static_cast<std::size_t>(id - 1)];
    EXPECT_EQ(static_cast<int>(d.cls), static_cast<int>(t.cls)) << "truth " << t.id;
    EXPECT_NEAR(d.maxDepth, t.maxDepth, 0.005) << "truth " << t.id;
    if (t.cls == pave::synth::PointClass::Pothole) {
      EXPECT_NEAR(d.diameter, t.diameter, 0.06);
    }
    if (t.cls == pave::synth::PointClass::Rut) {
      // Where its middle is 1 mm deep, as the truth's footprint: within 3 % (the reference's own
      // fraction of a millimetre moves a 0.5 m taper's 1 mm point by centimetres).
      EXPECT_NEAR(d.length, t.length, 0.03 * t.length);
    }
  }
  EXPECT_GE(required, 2);
  EXPECT_EQ(r.astm.size(), seg.distresses.size());
  // Non-road points are class −1 (CONTRACT.md).
  const pave::Attribute* cls = road.cloud.attribute("class");
  std::size_t wrong = 0, notRoad = 0;
  for (std::size_t i = 0; i < road.cloud.size(); ++i)
    if (cls->values[i] < 0) ++notRoad, wrong += seg.pointClass[i] != pave::DistressClass::NotRoad;
  EXPECT_LT(double(wrong), 0.03 * double(notRoad));
}

TEST(Uav, GeographicCrsIsRefused) {
  pave::PointCloud c = smallRoad().cloud;
  c.crs.wkt = "GEOGCS[\"WGS 84\",DATUM[\"WGS_1984\",SPHEROID[\"WGS 84\",6378137,298.257223563]]]";
  c.crs.epsg = 4326;
  EXPECT_NE(refusal(c).find("geographic"), std::string::npos) << refusal(c);
}

TEST(Uav, DegreesWithoutACrsAreRefused) {
  pave::PointCloud c;
  for (int i = 0; i < 200; ++i)
    for (int j = 0; j < 200; ++j) c.push_back(41.8 + i * 1e-7, 41.2 + j * 1e-7, 420 + 0.01 * i);
  EXPECT_NE(refusal(c).find("degrees"), std::string::npos) << refusal(c);
}

TEST(Uav, TooSparseForTheRadiusIsRefused) {
  pave::VerticalityParams p;
  p.normalRadius = 0.02; // 15 mm spacing: ≈ 6 points in a 20 mm disc
  const std::string why = refusal(smallRoad().cloud, p);
  EXPECT_NE(why.find("too sparse for the normal radius"), std::string::npos) << why;
  pave::PointCloud sparse;
  for (double x = 0; x < 20; x += 0.1)
    for (double y = 0; y < 20; y += 0.1) sparse.push_back(x, y, 0);
  EXPECT_NE(refusal(sparse).find("too sparse"), std::string::npos) << refusal(sparse);
}

TEST(Uav, ACloudWithoutRoadIsRefused) {
  pave::PointCloud wall;
  for (double y = 0; y < 3; y += 0.01)
    for (double z = 0; z < 3; z += 0.01) wall.push_back(5.0, y, z);
  EXPECT_NE(refusal(wall).find("no road"), std::string::npos) << refusal(wall);
}

TEST(Uav, AutoPicksVerticalityForUavCloudsOnly) {
  EXPECT_TRUE(pave::looksLikeUavCloud(smallRoad().cloud)); // UTM zone 37N
  pave::PointCloud section;                                // a structured-light section: 1.5 mm, no CRS
  for (double x = 0; x < 0.6; x += 0.0015)
    for (double y = 0; y < 0.6; y += 0.0015) section.push_back(x, y, 0);
  EXPECT_FALSE(pave::looksLikeUavCloud(section));
}

TEST(Eval, StudentTMatchesTableValues) {
  // Two-sided 5 % critical values and others from any t table.
  const std::vector<std::tuple<double, double, double>> table = {
      {0.975, 1, 12.706}, {0.975, 2, 4.303}, {0.975, 5, 2.571},  {0.975, 10, 2.228},
      {0.975, 30, 2.042}, {0.95, 3, 2.353},  {0.995, 20, 2.845}, {0.9995, 2, 31.599}};
  for (auto [p, dof, t] : table) {
    EXPECT_NEAR(pave::studentTQuantile(p, dof), t, 1e-3) << p << " " << dof;
    EXPECT_NEAR(pave::studentTCdf(t, dof), p, 2e-5) << p << " " << dof;
  }
  EXPECT_NEAR(pave::studentTCdf(1, 1), 0.75, 1e-12); // Cauchy: 1/2 + atan(t)/π
  for (double t : {-3.0, -0.4, 0.0, 1.7})            // ν = 2: 1/2 + t / (2 √(2 + t²))
    EXPECT_NEAR(pave::studentTCdf(t, 2), 0.5 + t / (2 * std::sqrt(2 + t * t)), 1e-12);
}

TEST(Eval, PairedTTestAndRmse) {
  const std::vector<double> model = {2, 4, 6, 8, 10}, field = {1, 2, 3, 4, 5}; // differences 1 … 5
  const pave::PairedTTest t = pave::pairedTTest(model, field);
  EXPECT_NEAR(t.t, 3 / (std::sqrt(2.5) / std::sqrt(5.0)), 1e-12);
  EXPECT_EQ(t.dof, 4);
  // t = 4.243 lies between the table's t(0.99, 4) = 3.747 and t(0.995, 4) = 4.604.
  EXPECT_GT(t.pValue, 0.01);
  EXPECT_LT(t.pValue, 0.02);
  EXPECT_TRUE(t.reject);
  EXPECT_NEAR(t.critical, 2.776, 1e-3);
  EXPECT_NEAR(pave::rmse(model, field), std::sqrt(55.0 / 5), 1e-12);
  const std::vector<double> same = {1, 2, 3};
  EXPECT_FALSE(pave::pairedTTest(same, same).reject);
}

TEST(Severity, AstmPotholeTable) {
  EXPECT_EQ(pave::potholeSeverityAstm(0.02, 0.15), pave::Severity::Low);
  EXPECT_EQ(pave::potholeSeverityAstm(0.02, 0.6), pave::Severity::Moderate);
  EXPECT_EQ(pave::potholeSeverityAstm(0.04, 0.3), pave::Severity::Moderate);
  EXPECT_EQ(pave::potholeSeverityAstm(0.04, 0.6), pave::Severity::High);
  EXPECT_EQ(pave::potholeSeverityAstm(0.06, 0.15), pave::Severity::Moderate);
  EXPECT_EQ(pave::potholeSeverityAstm(0.03, 0.9), pave::Severity::High);
  EXPECT_EQ(pave::potholeSeverityAstm(0.01, 0.3), pave::Severity::None);
}

TEST(Uav, DetectVerticalityAndEvalMeasurementsCommands) {
  pave::test::Scratch dir;
  pave::synth::writeRoad(smallRoad(), dir / "road");
  const CliRun r =
      pavecloud("detect " + (dir / "road" / "road.las").string() + " -o " + (dir / "report.json").string() +
                    " --labels " + (dir / "labels.ply").string(),
                dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(std::ifstream(dir / "report.json"));
  EXPECT_EQ(j["method"], "verticality"); // auto, for a projected CRS
  ASSERT_FALSE(j["distresses"].empty());
  // A field CSV from the truth, matched by position.
  {
    std::ofstream csv(dir / "field.csv");
    csv << "x,y,perimeter_m,diameter_m,depth_m\n";
    for (const auto& t : smallRoad().distresses)
      if (t.cls == pave::synth::PointClass::Pothole)
        csv << std::setprecision(12) << t.centroid.x() << ',' << t.centroid.y() << ',' << t.perimeter << ','
            << t.diameter << ',' << t.maxDepth << '\n';
  }
  const CliRun e = pavecloud("eval measurements " + (dir / "report.json").string() + " --field " +
                                 (dir / "field.csv").string() + " --json",
                             dir);
  ASSERT_EQ(e.status, 0) << e.err;
  const auto k = nlohmann::json::parse(e.out);
  ASSERT_EQ(k["quantities"].size(), 3u) << e.out;
  EXPECT_EQ(k["quantities"][2]["quantity"], "depth");
  EXPECT_LT(k["quantities"][2]["rmse"].get<double>(), 0.005);
  const CliRun bad = pavecloud("eval measurements " + (dir / "report.json").string() + " --field " +
                                   (dir / "labels.ply").string(),
                               dir);
  EXPECT_NE(bad.status, 0);
  EXPECT_NE(bad.err.find("labels.ply"), std::string::npos) << bad.err;
}

} // namespace
