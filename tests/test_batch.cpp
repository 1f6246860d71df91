// `pavecloud batch` (issue 17): a manifest of sweeps and clouds run in one process and on two MPI
// ranks gives the same merged products; a rank killed midway (SIGKILL) and the job run again gives
// them too, with no unit done twice and none lost (the journal shows it); a bad unit is reported and
// the rest finish. Oracles: the run in one process; FIPS 180-4's SHA-256 examples; the units' own
// report.json files (what the merged products must add up to).
#include "browser.hpp"
#include "cli_run.hpp"

#include "pave/batch.hpp"

#include <fmt/format.h>
#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <ogrsf_frmts.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <thread>

extern char** environ;

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using pave::test::pavecloud;
using pave::test::Scratch;
using namespace std::chrono_literals;

std::string slurp(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void write(const fs::path& file, const std::string& text) { std::ofstream(file, std::ios::binary) << text; }

// ---- SHA-256, manifest, journal -----------------------------------------------------------------

TEST(Batch, Sha256GivesTheFips180ExamplesDigestsWithAndWithoutTheShaExtensions) {
  for (const bool portable : {true, false}) {
    EXPECT_EQ(pave::sha256("", portable), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    EXPECT_EQ(pave::sha256("abc", portable),
              "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    EXPECT_EQ(pave::sha256("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq", portable),
              "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
    EXPECT_EQ(pave::sha256(std::string(1000000, 'a'), portable),
              "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  }
  // Bytes of every value, of lengths around the block's 64 and its padding's 56: both ways agree.
  std::string bytes;
  for (int i = 0; i < 300; ++i) bytes += static_cast<char>((i * 131 + 7) % 256);
  for (const std::size_t n : {55u, 56u, 63u, 64u, 65u, 119u, 120u, 128u, 300u})
    EXPECT_EQ(pave::sha256(bytes.substr(0, n), true), pave::sha256(bytes.substr(0, n), false)) << n;
  const Scratch dir;
  write(dir / "a", std::string(1000000, 'a')); // read in 64 KiB pieces: blocks cross the reads
  EXPECT_EQ(pave::sha256File(dir / "a"), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Batch, ManifestResolvesPathsKeepsExtraKeysAndNamesTheBadPlace) {
  const Scratch dir;
  write(dir / "m.json", R"({"units": [{"id": "s1", "frames": ["f/a.ply", "/abs/b.ply"], "chainage_m": 12.5,
      "lane": "L1", "operator": "ab", "run": 3}, {"id": "t7", "cloud": "block.las"}]})");
  const pave::Manifest m = pave::readManifest(dir / "m.json");
  ASSERT_EQ(m.units.size(), 2u);
  EXPECT_EQ(m.units[0].frames[0], dir.path() / "f/a.ply");
  EXPECT_EQ(m.units[0].frames[1], fs::path("/abs/b.ply"));
  EXPECT_DOUBLE_EQ(m.units[0].chainage.value(), 12.5);
  EXPECT_EQ(m.units[0].lane, "L1");
  EXPECT_EQ(json::parse(m.units[0].extra), json::parse(R"({"operator": "ab", "run": 3})"));
  EXPECT_TRUE(m.units[0].sweep());
  EXPECT_EQ(m.units[1].cloud, dir.path() / "block.las");
  EXPECT_FALSE(m.units[1].chainage);

  const auto refusal = [&](const std::string& text) {
    write(dir / "bad.json", text);
    try {
      pave::readManifest(dir / "bad.json");
    } catch (const pave::Error& e) {
      EXPECT_EQ(e.file(), (dir / "bad.json").string());
      return e.place() + ": " + e.message();
    }
    return std::string("accepted");
  };
  EXPECT_EQ(refusal(R"({"units": [{"id": "a", "cloud": "x.las", "frames": ["y.ply"]}]})").substr(0, 9),
            "units[0]:");
  EXPECT_EQ(refusal(R"({"units": [{"id": "a", "cloud": "x"}, {"id": "a", "cloud": "y"}]})").substr(0, 12),
            "units[1].id:");
  EXPECT_EQ(refusal(R"({"units": [{"id": "../up", "cloud": "x"}]})").substr(0, 12), "units[0].id:");
  EXPECT_EQ(refusal(R"({"units": [{"id": "a", "frames": []}]})").substr(0, 16), "units[0].frames:");
  EXPECT_EQ(refusal(R"({"units": [{"id": "a", "cloud": "x", "chainage_m": "12"}]})").substr(0, 20),
            "units[0].chainage_m:");
  EXPECT_EQ(refusal(R"({"units": )").substr(0, 5), "byte ");
  EXPECT_EQ(refusal(R"({"unit": []})").substr(0, 6), "units:");
}

TEST(Batch, JournalReadsBackWhatItAppendedAndLeavesOutATornLastLine) {
  const Scratch dir;
  const fs::path file = dir / "journal.jsonl";
  pave::appendJournal(file, {"a", true, {}, {{"report.json", "00ff"}}});
  pave::appendJournal(file, {"b", false, "detect: b.las: the cloud has no points", {}});
  std::ofstream(file, std::ios::app) << R"({"id":"c","outputs":{},"sta)"; // killed while writing
  const std::vector<pave::JournalEntry> j = pave::readJournal(file);
  ASSERT_EQ(j.size(), 2u);
  EXPECT_TRUE(j[0].done);
  EXPECT_EQ(j[0].outputs.at(0).second, "00ff");
  EXPECT_FALSE(j[1].done);
  EXPECT_EQ(j[1].reason, "detect: b.las: the cloud has no points");
  // A line in the middle that is no entry is no kill's doing: refused, naming the line.
  write(file, "{\"id\":\"a\",\"status\":\"done\",\"outputs\":{}}\nnot "
              "json\n{\"id\":\"b\",\"status\":\"done\",\"outputs\":{}}\n");
  try {
    pave::readJournal(file);
    ADD_FAILURE() << "a bad line was read";
  } catch (const pave::Error& e) {
    EXPECT_EQ(e.place(), "line 2");
  }
}

TEST(Batch, ASecondBatchIntoTheSameFolderIsRefusedWhileTheFirstRuns) {
  const Scratch dir;
  write(dir / "m.json", R"({"units": [{"id": "a", "cloud": "absent.las"}]})");
  fs::create_directories(dir / "out");
  const int held = ::open((dir / "out" / ".lock").c_str(), O_RDWR | O_CREAT, 0644);
  ASSERT_EQ(::flock(held, LOCK_EX), 0); // as a batch running into it holds it
  const pave::test::CliRun refused =
      pavecloud("batch " + (dir / "m.json").string() + " -o " + (dir / "out").string(), dir);
  EXPECT_EQ(refused.status, 1);
  EXPECT_NE(refused.err.find("another pavecloud batch is writing into this folder"), std::string::npos)
      << refused.err;
  EXPECT_FALSE(fs::exists(dir / "out" / "journal.jsonl"));
  ::close(held); // the first ends: the next runs
  const pave::test::CliRun next =
      pavecloud("batch " + (dir / "m.json").string() + " -o " + (dir / "out").string(), dir);
  EXPECT_NE(next.err.find("1 of 1 unit(s) failed (a)"), std::string::npos) << next.err;
}

// ---- The command, in one process and over MPI ranks -----------------------------------------------

// Open MPI refuses root without these, and two ranks on one core without the last.
const std::string kMpirun = std::string("OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "
                                        "OMPI_MCA_rmaps_base_oversubscribe=1 ") +
                            PAVE_MPIEXEC + " -n 2 " + PAVE_CLI;

int shell(const std::string& cmd) {
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

// The manifest's units, made once: a sweep of 8 camera frames, a second sweep, two stitched-section
// clouds on another lane, a UAV road cloud in UTM, and a file that is no cloud.
class BatchRun : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    data_ = new Scratch;
    const Scratch& d = *data_;
    ASSERT_EQ(pavecloud("-q synth frames --seed 3 -o " + (d / "s1").string(), d).status, 0);
    ASSERT_EQ(pavecloud("-q synth section --seed 5 --length 2 -o " + (d / "c1").string(), d).status, 0);
    ASSERT_EQ(pavecloud("-q synth section --seed 6 --length 2 -o " + (d / "c2").string(), d).status, 0);
    ASSERT_EQ(pavecloud("-q synth road --seed 2 --length 8 --width 4 -o " + (d / "r1").string(), d).status,
              0);
    write(d / "bad.ply", "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nend_header\n1\n");
    json frames = json::array();
    for (int i = 0; i < 8; ++i) frames.push_back("s1/frame_00" + std::to_string(i) + ".ply");
    json units = json::array();
    units.push_back({{"id", "s1"}, {"frames", frames}, {"chainage_m", 100.0}, {"lane", "L1"}, {"crew", "A"}});
    units.push_back({{"id", "r1"}, {"cloud", "r1/road.las"}, {"chainage_m", 200.0}, {"lane", "L1"}});
    units.push_back({{"id", "bad"}, {"cloud", "bad.ply"}, {"lane", "L1"}});
    units.push_back({{"id", "c1"}, {"cloud", "c1/section.ply"}, {"chainage_m", 108.0}, {"lane", "L2"}});
    units.push_back({{"id", "c2"}, {"cloud", "c2/section.ply"}, {"chainage_m", 111.0}, {"lane", "L2"}});
    write(d / "manifest.json", json{{"units", units}}.dump(1));
    // The reference: one process, from scratch.
    const pave::test::CliRun r =
        pavecloud("batch " + (d / "manifest.json").string() + " -o " + (d / "one").string(), d);
    oneStatus_ = r.status;
    oneErr_ = r.err;
  }
  static void TearDownTestSuite() {
    delete data_;
    data_ = nullptr;
  }
  static fs::path manifest() { return *data_ / "manifest.json"; }
  static fs::path one() { return *data_ / "one"; }

  static inline Scratch* data_ = nullptr;
  static inline int oneStatus_ = -1;
  static inline std::string oneErr_;
};

// The products that must not depend on how the units were run (the GeoPackage by its features: its
// header holds the time it was written).
void expectSameProducts(const fs::path& a, const fs::path& b) {
  for (const char* f : {"distresses.geojson", "intervals.csv", "summary.json", "report.html"})
    EXPECT_EQ(slurp(a / f), slurp(b / f)) << f;
  GDALAllRegister();
  const auto features = [](const fs::path& file) {
    std::vector<std::string> out;
    GDALDataset* ds =
        static_cast<GDALDataset*>(GDALOpenEx(file.c_str(), GDAL_OF_VECTOR, nullptr, nullptr, nullptr));
    if (!ds) return out;
    OGRLayer* layer = ds->GetLayer(0);
    for (auto& f : *layer) {
      std::string row;
      for (int i = 0; i < f->GetFieldCount(); ++i) row += std::string(f->GetFieldAsString(i)) + "|";
      char* wkt = nullptr;
      f->GetGeometryRef()->exportToWkt(&wkt);
      row += wkt;
      CPLFree(wkt);
      out.push_back(row);
    }
    GDALClose(ds);
    return out;
  };
  const std::vector<std::string> fa = features(a / "distresses.gpkg");
  EXPECT_FALSE(fa.empty());
  EXPECT_EQ(fa, features(b / "distresses.gpkg"));
}

// Each unit's lines of the journal, by status.
std::map<std::string, std::map<std::string, int>> journalCounts(const fs::path& dir) {
  std::map<std::string, std::map<std::string, int>> count;
  for (const pave::JournalEntry& e : pave::readJournal(dir / "journal.jsonl"))
    ++count[e.id][e.done ? "done" : "failed"];
  return count;
}

TEST_F(BatchRun, OneProcessRunsEveryUnitReportsTheBadOneAndMergesByChainage) {
  EXPECT_EQ(oneStatus_, 1) << oneErr_;
  EXPECT_NE(oneErr_.find("batch: bad failed"), std::string::npos) << oneErr_;
  EXPECT_NE(oneErr_.find("1 of 5 unit(s) failed (bad)"), std::string::npos) << oneErr_;
  const auto count = journalCounts(one());
  for (const char* id : {"s1", "r1", "c1", "c2"}) EXPECT_EQ(count.at(id).at("done"), 1) << id;
  EXPECT_EQ(count.at("bad").at("failed"), 1);
  EXPECT_FALSE(fs::exists(one() / "bad"));
  // Every file a unit's line names is there with that checksum.
  for (const pave::JournalEntry& e : pave::readJournal(one() / "journal.jsonl"))
    for (const auto& [file, sum] : e.outputs)
      EXPECT_EQ(pave::sha256File(one() / e.id / file), sum) << e.id << file;

  // The merged distresses are the units' own, each at its unit's chainage plus its position.
  std::map<std::string, std::size_t> perUnit;
  std::size_t total = 0;
  for (const char* id : {"s1", "r1", "c1", "c2"}) {
    const json index = json::parse(slurp(one() / id / "unit.json"));
    for (const json& s : index["sections"])
      perUnit[id] += json::parse(slurp(one() / id / s["report"].get<std::string>()))["distresses"].size();
    total += perUnit[id];
  }
  ASSERT_GT(total, 0u);
  const json geo = json::parse(slurp(one() / "distresses.geojson"));
  ASSERT_EQ(geo["features"].size(), total);
  const json c1 = json::parse(slurp(one() / "c1" / "report.json"));
  std::size_t seen = 0;
  for (const json& f : geo["features"]) {
    const json& p = f["properties"];
    if (p["unit"] != "c1") continue;
    const json& x = c1["distresses"][seen++];
    EXPECT_EQ(p["id"], x["id"]);
    EXPECT_EQ(p["lane"], "L2");
    EXPECT_NEAR(p["chainage_m"].get<double>(), 108.0 + x["position_m"].get<double>(), 1e-9);
  }
  EXPECT_EQ(seen, perUnit["c1"]);
  for (const json& f : geo["features"]) {
    if (f["properties"]["unit"] == "s1") {
      EXPECT_EQ(f["properties"]["crew"], "A");
    }
  }

  const json summary = json::parse(slurp(one() / "summary.json"));
  EXPECT_EQ(summary["units"]["done"], 4);
  EXPECT_EQ(summary["units"]["failed"], 1);
  EXPECT_EQ(summary["failed"][0]["id"], "bad");
  EXPECT_EQ(summary["distresses"]["total"], total);
  // intervals: 10 m along the chainage, per lane; c1 (108 m on) and c2 (111 m on) fall in L2's 100–110
  // and 110–120.
  const std::string csv = slurp(one() / "intervals.csv");
  EXPECT_EQ(csv.rfind("lane,begin_m,end_m,", 0), 0u);
  EXPECT_NE(csv.find("\nL1,100.000,110.000,"), std::string::npos) << csv;
  EXPECT_NE(csv.find("\nL2,110.000,120.000,"), std::string::npos) << csv;
  EXPECT_NE(slurp(one() / "report.html").find("href=\"s1/report.html\""), std::string::npos);
}

TEST_F(BatchRun, MergedPageLoadsInHeadlessChromiumWithEveryUnitAndNoConsoleMessage) {
  if (pave::test::chromium().empty()) GTEST_SKIP() << pave::test::kNoChromium;
  const Scratch dir;
  const pave::test::LoadedPage page = pave::test::loadPage(one() / "report.html", dir.path());
  ASSERT_EQ(page.status, 0) << page.log;
  EXPECT_NE(page.dom.find("data-images=\"0\" data-images-ok=\"0\" data-errors=\"0\""), std::string::npos)
      << page.dom.substr(0, 2000);
  for (const char* id : {"s1", "r1", "bad", "c1", "c2"})
    EXPECT_NE(page.dom.find(std::string("id=\"unit-") + id + "\""), std::string::npos) << id;
  for (const char* table : {"id=\"tallies\"", "id=\"intervals-1\"", "id=\"intervals-2\""})
    EXPECT_NE(page.dom.find(table), std::string::npos) << table;
  EXPECT_EQ(page.log.find(":CONSOLE"), std::string::npos) << page.log;
}

TEST_F(BatchRun, ARerunDoesOnlyWhatIsNotDone) {
  const Scratch dir;
  fs::copy(one(), dir / "out", fs::copy_options::recursive);
  const pave::test::CliRun r =
      pavecloud("batch " + manifest().string() + " -o " + (dir / "out").string(), dir);
  EXPECT_EQ(r.status, 1) << r.err; // the bad unit, tried again, fails again
  EXPECT_NE(r.err.find("0 done now, 4 done before, 1 failed"), std::string::npos) << r.err;
  const auto count = journalCounts(dir / "out");
  EXPECT_EQ(count.at("s1").at("done"), 1);
  EXPECT_EQ(count.at("bad").at("failed"), 2);
  expectSameProducts(one(), dir / "out");
}

// Why the MPI tests cannot run here ("" when they can).
std::string withoutMpi() {
#ifndef PAVE_HAVE_MPIEXEC
  return "no mpirun was found when this was built (Debian: openmpi-bin, libopenmpi-dev)";
#else
  return pave::batchHasMpi() ? "" : "pavecloud was built without MPI";
#endif
}

TEST_F(BatchRun, TwoMpiRanksGiveTheProductsOfOneProcess) {
  if (const std::string why = withoutMpi(); !why.empty()) GTEST_SKIP() << why;
  const Scratch dir;
  const int status = shell(kMpirun + " -q batch " + manifest().string() + " -o " + (dir / "two").string() +
                           " > " + (dir / "log").string() + " 2>&1");
  EXPECT_NE(status, 0) << slurp(dir / "log"); // the bad unit
  const json summary = json::parse(slurp(dir / "two" / "summary.json"));
  EXPECT_EQ(summary["units"]["done"], 4);
  expectSameProducts(one(), dir / "two");
}

// The pid of rank `rank` of a running batch writing into `dir` (its environment names its rank).
pid_t rankPid(int rank, const fs::path& dir) {
  for (const fs::directory_entry& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::string cmdline = slurp(e.path() / "cmdline"), env = slurp(e.path() / "environ");
    if (cmdline.find(dir.string()) == std::string::npos || cmdline.find("batch") == std::string::npos)
      continue;
    if (env.find(std::string("OMPI_COMM_WORLD_RANK=") + std::to_string(rank) + '\0') != std::string::npos)
      return static_cast<pid_t>(std::stol(name));
  }
  return -1;
}

TEST_F(BatchRun, ARankKilledMidwayAndTheJobRunAgainLosesNothingAndDoesNothingTwice) {
  if (const std::string why = withoutMpi(); !why.empty()) GTEST_SKIP() << why;
  const Scratch dir;
  const fs::path out = dir / "out";
  const std::string cmd = kMpirun + " -q batch " + manifest().string() + " -o " + out.string() + " > " +
                          (dir / "log").string() + " 2>&1";
  const char* argv[] = {"/bin/sh", "-c", cmd.c_str(), nullptr};
  pid_t job = -1;
  ASSERT_EQ(posix_spawn(&job, "/bin/sh", nullptr, nullptr, const_cast<char**>(argv), environ), 0);
  // Once the first unit is in the journal, rank 1 is killed in the middle of its unit.
  bool killed = false;
  for (auto end = std::chrono::steady_clock::now() + 120s;
       std::chrono::steady_clock::now() < end && !killed;) {
    std::this_thread::sleep_for(20ms);
    if (fs::exists(out / "journal.jsonl") && fs::file_size(out / "journal.jsonl") > 0) {
      const pid_t rank1 = rankPid(1, out);
      if (rank1 > 0) killed = ::kill(rank1, SIGKILL) == 0;
    }
  }
  int st = 0;
  ::waitpid(job, &st, 0);
  ASSERT_TRUE(killed) << slurp(dir / "log");
  EXPECT_NE(WEXITSTATUS(st), 0); // the job ends with its rank
  const auto before = journalCounts(out);
  std::size_t doneBefore = 0;
  for (const auto& [id, c] : before) doneBefore += c.count("done") ? 1 : 0;
  EXPECT_LT(doneBefore, 4u) << "every unit was done before the kill: nothing was killed midway";

  const int status = shell(kMpirun + " batch " + manifest().string() + " -o " + out.string() + " > " +
                           (dir / "log2").string() + " 2>&1");
  EXPECT_EQ(status, 1) << slurp(dir / "log2");
  EXPECT_NE(slurp(dir / "log2").find(std::to_string(doneBefore) + " done before"), std::string::npos)
      << slurp(dir / "log2");
  const auto after = journalCounts(out);
  for (const char* id : {"s1", "r1", "c1", "c2"}) EXPECT_EQ(after.at(id).at("done"), 1) << id;
  for (const fs::directory_entry& e : fs::directory_iterator(out)) // no half-made unit left
    EXPECT_EQ(e.path().filename().string().find(".partial"), std::string::npos) << e.path();
  expectSameProducts(one(), out);
}

} // namespace

// ---- PostGIS ----------------------------------------------------------------------------------------

// A PostgreSQL server of its own in a scratch folder (a socket there, no TCP), as the `postgres` user
// when run as root; stopped when done.
class PostgresServer {
public:
  explicit PostgresServer(const fs::path& dir) : dir_(dir / "pg") {
    for (const char* v : {"15", "16", "17", "14", "13"})
      if (fs::exists(fs::path("/usr/lib/postgresql") / v / "bin" / "initdb")) {
        bin_ = fs::path("/usr/lib/postgresql") / v / "bin";
        share_ = fs::path("/usr/share/postgresql") / v;
        break;
      }
    if (bin_.empty()) {
      why_ = "PostgreSQL is not installed (Debian postgresql-15-postgis-3)";
      return;
    }
    if (!fs::exists(share_ / "extension" / "postgis.control")) {
      why_ = "PostGIS is not installed (Debian postgresql-15-postgis-3)";
      return;
    }
    fs::create_directories(dir_);
    as_ = ::geteuid() == 0 ? "runuser -u postgres -- " : "";
    if (!as_.empty() && shell("chown postgres " + dir_.string()) != 0) {
      why_ = "cannot hand the server's folder to the postgres user";
      return;
    }
    if (shell(as_ + (bin_ / "initdb").string() + " -D " + (dir_ / "data").string() +
              " -A trust -U postgres > " + (dir_ / "initdb.log").string() + " 2>&1") != 0 ||
        shell(as_ + (bin_ / "pg_ctl").string() + " -D " + (dir_ / "data").string() + " -o \"-k " +
              dir_.string() + " -p 54329 -c listen_addresses=''\" -l " + (dir_ / "server.log").string() +
              " -w start > /dev/null") != 0) {
      why_ = "the server did not start: " + slurp(dir_ / "initdb.log") + slurp(dir_ / "server.log");
      return;
    }
    started_ = true;
  }
  ~PostgresServer() {
    if (started_)
      shell(as_ + (bin_ / "pg_ctl").string() + " -D " + (dir_ / "data").string() +
            " -m immediate stop > /dev/null");
  }
  PostgresServer(const PostgresServer&) = delete;
  PostgresServer& operator=(const PostgresServer&) = delete;

  const std::string& whyNot() const { return why_; }
  bool sql(const std::string& database, const std::string& statement) const {
    return shell(as_ + (bin_ / "psql").string() + " -q -h " + dir_.string() + " -p 54329 -U postgres -d " +
                 database + " -c \"" + statement + "\" > /dev/null") == 0;
  }
  std::string connection(const std::string& database) const {
    return "PG:dbname=" + database + " host=" + dir_.string() + " port=54329 user=postgres";
  }

private:
  fs::path dir_, bin_, share_;
  std::string as_, why_;
  bool started_ = false;
};

// Each row of a table as "unit|section|id|chainage" (or the first columns given), sorted.
std::vector<std::string> tableRows(const std::string& connection, const std::string& query) {
  std::vector<std::string> out;
  GDALAllRegister();
  GDALDataset* ds =
      static_cast<GDALDataset*>(GDALOpenEx(connection.c_str(), GDAL_OF_VECTOR, nullptr, nullptr, nullptr));
  if (!ds) return out;
  if (OGRLayer* r = ds->ExecuteSQL(query.c_str(), nullptr, nullptr)) {
    for (auto& f : *r) {
      std::string row;
      for (int i = 0; i < f->GetFieldCount(); ++i) row += std::string(i ? "|" : "") + f->GetFieldAsString(i);
      out.push_back(row);
    }
    ds->ReleaseResultSet(r);
  }
  GDALClose(ds);
  std::sort(out.begin(), out.end());
  return out;
}

TEST_F(BatchRun, PostGisTablesHoldTheMergedDistressesAndARerunReplacesTheirRows) {
  const Scratch dir;
  const PostgresServer server(dir.path());
  if (!server.whyNot().empty()) GTEST_SKIP() << server.whyNot();
  ASSERT_TRUE(server.sql("postgres", "CREATE DATABASE survey"));
  ASSERT_TRUE(server.sql("survey", "CREATE EXTENSION postgis"));
  ASSERT_TRUE(server.sql("postgres", "CREATE DATABASE plain")); // no PostGIS
  fs::copy(one(), dir / "out", fs::copy_options::recursive);    // every unit done: only the writing runs
  const std::string run = "batch " + manifest().string() + " -o " + (dir / "out").string() + " --db \"";

  const pave::test::CliRun refused = pavecloud(run + server.connection("plain") + "\"", dir);
  EXPECT_NE(refused.status, 0);
  EXPECT_NE(refused.err.find("no PostGIS"), std::string::npos) << refused.err;

  // The geojson's distresses, as the table's rows must read.
  std::vector<std::string> expected;
  const json geo = json::parse(slurp(one() / "distresses.geojson"));
  for (const json& f : geo["features"]) {
    const json& p = f["properties"];
    expected.push_back(fmt::format("{}|{}|{}|{:.3f}", p["unit"].get<std::string>(), p["section"].get<int>(),
                                   p["id"].get<int>(), p["chainage_m"].get<double>()));
  }
  std::sort(expected.begin(), expected.end());
  const std::string rows =
      "SELECT unit, section, id, round(chainage_m::numeric, 3) FROM pavecloud_distresses";
  for (int pass = 0; pass < 2; ++pass) { // a rerun replaces every unit's rows: the same rows, none twice
    const pave::test::CliRun r = pavecloud(run + server.connection("survey") + "\"", dir);
    EXPECT_EQ(r.status, 1) << r.err; // the bad unit
    std::vector<std::string> got = tableRows(server.connection("survey"), rows);
    for (std::string& g : got) { // numeric's text may carry trailing zeros off
      const double c = std::stod(g.substr(g.rfind('|') + 1));
      g = g.substr(0, g.rfind('|') + 1) + fmt::format("{:.3f}", c);
    }
    EXPECT_EQ(got, expected) << "pass " << pass;
    EXPECT_EQ(
        tableRows(server.connection("survey"), "SELECT count(*) FROM pavecloud_intervals WHERE unit = 'bad'"),
        std::vector<std::string>{"0"});
    EXPECT_EQ(
        tableRows(server.connection("survey"),
                  "SELECT count(*) FROM pavecloud_distresses WHERE NOT ST_IsValid(geom) OR geom IS NULL"),
        std::vector<std::string>{"0"});
  }
  const std::vector<std::string> intervals = tableRows(
      server.connection("survey"), "SELECT unit, lane, begin_m FROM pavecloud_intervals WHERE unit = 'c1'");
  ASSERT_FALSE(intervals.empty());
  EXPECT_EQ(intervals.front().substr(0, 7), "c1|L2|1"); // at its chainage, 108 m on
}
