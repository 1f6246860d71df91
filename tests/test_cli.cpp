// The command as users script it: exit codes, one-line errors, info output.
#include "paths.hpp"
#include "pave/io.hpp"

#include "cli_run.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdio>
#include <sys/wait.h>

namespace {

using pave::test::CliRun;
using pave::test::pavecloud;

TEST(Cli, VersionAndHelpExitZero) {
  pave::test::Scratch dir;
  EXPECT_EQ(pavecloud("--version", dir).status, 0);
  const CliRun help = pavecloud("info --help", dir);
  EXPECT_EQ(help.status, 0);
  EXPECT_NE(help.out.find("--json"), std::string::npos);
}

// An enum option's help names its choices and its default, in text (no raw enum bytes).
TEST(Cli, HelpNamesTheChoicesOfEnumOptions) {
  pave::test::Scratch dir;
  const CliRun detect = pavecloud("detect --help", dir), stitch = pavecloud("stitch --help", dir);
  EXPECT_NE(detect.out.find("{auto, crown-line, crowned, plane, quadratic}=auto"), std::string::npos);
  EXPECT_NE(detect.out.find("{-x, -y, -z, auto, x, y, z}=auto"), std::string::npos);
  EXPECT_NE(stitch.out.find("{fpfh, icp, wavelet}=wavelet"), std::string::npos);
  for (const std::string* out : {&detect.out, &stitch.out})
    for (const char ch : *out)
      EXPECT_TRUE(ch == '\n' || static_cast<unsigned char>(ch) >= 0x20) << "control byte " << int(ch);
}

TEST(Cli, InfoJsonReportsCountBoundsDensityAndCrs) {
  pave::test::Scratch dir;
  pave::PointCloud c;
  c.origin = {731000, 4561000, 0};
  c.crs.epsg = 32634;
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < 100; ++j) c.push_back(731245.0 + i * 0.01, 4561020.0 + j * 0.01, 312.0);
  c.attributes.push_back({"intensity", pave::ScalarType::UInt16, std::vector<double>(c.size(), 7.0)});
  pave::writeLas(c, dir / "c.las");
  const CliRun r = pavecloud("info --json " + (dir / "c.las").string(), dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["points"], 10000);
  EXPECT_NEAR(j["bounds"]["min"][0].get<double>(), 731245.0, 1e-4);
  EXPECT_NEAR(j["bounds"]["max"][1].get<double>(), 4561020.99, 1e-4);
  EXPECT_NEAR(j["density_per_m2"].get<double>(), 10000, 1500);
  EXPECT_EQ(j["crs"]["epsg"], 32634);
  EXPECT_EQ(j["crs"]["horizontal_unit_m"], 1.0);
  EXPECT_EQ(j["crs"]["vertical_unit_m"], 1.0);
  bool hasIntensity = false;
  for (const auto& p : j["properties"]) hasIntensity |= p["name"] == "intensity";
  EXPECT_TRUE(hasIntensity);
}

TEST(Cli, InfoPrintsTheCrsUnitsInTextAndJson) {
  pave::test::Scratch dir;
  pave::PointCloud c;
  c.crs.epsg = 2903; // NAD83(HARN) / New Mexico Central (ftUS)
  c.push_back(1520747.0, 1484646.0, 5000.0);
  pave::writeLas(c, dir / "ftus.las");
  const CliRun text = pavecloud("info " + (dir / "ftus.las").string(), dir);
  ASSERT_EQ(text.status, 0) << text.err;
  EXPECT_NE(text.out.find("  crs units    0.3048006096 m (x, y), 0.3048006096 m (z) per coordinate unit\n"),
            std::string::npos)
      << text.out;
  const CliRun json = pavecloud("info --json " + (dir / "ftus.las").string(), dir);
  ASSERT_EQ(json.status, 0) << json.err;
  const auto j = nlohmann::json::parse(json.out);
  EXPECT_DOUBLE_EQ(j["crs"]["horizontal_unit_m"].get<double>(), 1200.0 / 3937.0);
  EXPECT_DOUBLE_EQ(j["crs"]["vertical_unit_m"].get<double>(), 1200.0 / 3937.0);
}

TEST(Cli, BadInputGivesOneLineOnStderrAndNonZeroExit) {
  pave::test::Scratch dir;
  for (const std::string& args :
       {std::string("info ") + (dir / "missing.ply").string(), std::string("info ") + dir.path().string()}) {
    const CliRun r = pavecloud(args, dir);
    EXPECT_NE(r.status, 0) << args;
    EXPECT_TRUE(r.out.empty());
    ASSERT_FALSE(r.err.empty());
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
  }
  EXPECT_NE(pavecloud("no-such-command", dir).status, 0);
}

TEST(Cli, AnInterruptedCommandLeavesNoPartialFile) {
  // `synth road` writes a 3.7 M point road.las: it is sent SIGTERM as soon as a temporary file
  // of its outputs appears, and must leave none behind.
  pave::test::Scratch dir;
  const std::string out = (dir / "road").string(), script = (dir / "interrupt.sh").string();
  {
    std::FILE* f = std::fopen(script.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fprintf(f,
                 "%s synth road -q -o %s & pid=$!\n"
                 "for i in $(seq 1 6000); do\n"
                 "  ls -a %s 2>/dev/null | grep -q '\\.tmp' && break\n"
                 "  kill -0 $pid 2>/dev/null || break\n"
                 "  sleep 0.005\n"
                 "done\n"
                 "kill -TERM $pid; wait $pid; echo $?\n",
                 PAVE_CLI, out.c_str(), out.c_str());
    std::fclose(f);
  }
  std::FILE* p = popen(("sh " + script).c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::array<char, 64> buf{};
  const std::string status = std::fgets(buf.data(), buf.size(), p) ? buf.data() : "";
  pclose(p);
  EXPECT_EQ(status, "143\n") << "not killed by SIGTERM while writing";
  for (const auto& e : std::filesystem::directory_iterator(out))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
}

} // namespace
