// The HTML report in a real browser (headless Chromium): it loads with no console message, every
// picture decodes, every distress is on the page; and `pavecloud survey` makes the whole set, with a
// progress bar only on a terminal.
#include "paths.hpp"
#include "pave/pipeline.hpp"
#include "pave/report.hpp"

#include "browser.hpp"
#include "cli_run.hpp"
#include "report_patch.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

namespace {

using pave::test::pavecloud;

std::string slurp(const std::filesystem::path& file) {
  std::ostringstream s;
  s << std::ifstream(file, std::ios::binary).rdbuf();
  return s.str();
}

TEST(ReportHtml, LoadsInHeadlessChromiumWithoutConsoleMessagesAndShowsEveryDistress) {
  if (pave::test::chromium().empty()) GTEST_SKIP() << pave::test::kNoChromium;
  pave::test::Scratch dir;
  const pave::test::PotholePatch patch = pave::test::potholePatch();
  const pave::Detection d = pave::detectDistresses(patch.cloud);
  pave::ReportSetParams params;
  params.labels = false;
  pave::writeReportSet(dir.path(), patch.cloud, d, "patch.las", params);
  const std::string html = slurp(dir / "report.html");
  // Self-contained: nothing for the browser to fetch.
  for (const char* remote : {"src=\"http", "href=\"http", "url(", "src=\"//"})
    EXPECT_EQ(html.find(remote), std::string::npos) << remote;
  const std::string common = pave::test::chromiumCommand(dir.path());
  const std::string url = "file://" + (dir / "report.html").string();
  const pave::test::LoadedPage loaded = pave::test::loadPage(dir / "report.html", dir.path());
  ASSERT_EQ(loaded.status, 0) << loaded.log;
  const std::string& page = loaded.dom;
  // The page's own check ran at load: every picture decoded, no script error.
  EXPECT_NE(page.find("data-images=\"3\" data-images-ok=\"3\" data-errors=\"0\""), std::string::npos)
      << page.substr(0, 2000);
  for (const pave::Distress& x : d.segmentation.distresses)
    EXPECT_NE(page.find("id=\"distress-" + std::to_string(x.id) + "\""), std::string::npos) << x.id;
  // Chromium logs every console message (log, warning, error, uncaught exception) as CONSOLE.
  EXPECT_EQ(loaded.log.find(":CONSOLE"), std::string::npos) << loaded.log;
  const std::string shot = (dir / "screenshot.png").string();
  ASSERT_EQ(
      std::system(
          (common + "--screenshot=" + shot + " --window-size=1300,2400 " + url + " >/dev/null 2>&1").c_str()),
      0);
  EXPECT_EQ(slurp(shot).substr(1, 3), "PNG");
}

TEST(Survey, StitchesDetectsAndWritesEveryReportWithAProgressBarOnlyOnATerminal) {
  pave::test::Scratch dir;
  ASSERT_EQ(pavecloud("synth frames -o " + (dir / "sweep").string() + " --frames 3 --seed 2", dir).status, 0);
  std::string frames;
  for (const char* frame : {"frame_000.ply", "frame_001.ply", "frame_002.ply"})
    frames.append(" ").append((dir / "sweep" / frame).string());
  // Not a terminal: no progress bar, the one-line summary.
  const pave::test::CliRun plain = pavecloud("survey" + frames + " -o " + (dir / "out").string(), dir);
  ASSERT_EQ(plain.status, 0) << plain.err;
  EXPECT_EQ(plain.err.find('\r'), std::string::npos) << plain.err;
  EXPECT_NE(plain.err.find("survey: 3 frames"), std::string::npos) << plain.err;
  for (const std::string& name : pave::reportSetFiles())
    EXPECT_GT(std::filesystem::file_size(dir / "out" / name), 0u) << name;
  for (const char* name : {"section.ply", "poses.json"})
    EXPECT_TRUE(std::filesystem::exists(dir / "out" / name));
  // On a terminal (script(1) gives it one): the bar, drawn over itself with carriage returns.
  if (std::system("command -v script >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "script(1) is missing: no terminal to test";
  const std::string typescript = (dir / "tty.txt").string();
  ASSERT_EQ(std::system(("script -qec '" + std::string(PAVE_CLI) + " survey" + frames + " -o " +
                         (dir / "tty").string() + "' " + typescript + " >/dev/null")
                            .c_str()),
            0);
  const std::string tty = slurp(typescript);
  EXPECT_NE(tty.find("\rsurvey ["), std::string::npos) << tty;
  EXPECT_NE(tty.find("100 %"), std::string::npos) << tty;
}

} // namespace
