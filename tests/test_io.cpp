// Format detection, readCloud's file-level errors, atomic writes and cross-format precision.
#include "pave/io.hpp"

#include "scratch.hpp"

#include <gtest/gtest.h>

#include <fstream>

namespace {

namespace fs = std::filesystem;

void expectReadError(const fs::path& file, const std::string& fragment) {
  try {
    pave::readCloud(file);
    ADD_FAILURE() << "no error reading " << file;
  } catch (const pave::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(file.string()), std::string::npos) << what;
    EXPECT_NE(what.find(fragment), std::string::npos) << what;
  }
}

TEST(Io, DetectsFormatByContentNotName) {
  EXPECT_EQ(pave::detectFormat("ply\nformat ascii 1.0\n"), pave::CloudFormat::Ply);
  EXPECT_EQ(pave::detectFormat("ply\r\nformat ascii 1.0\r\n"), pave::CloudFormat::Ply);
  std::string las(227, '\0');
  las.replace(0, 4, "LASF");
  EXPECT_EQ(pave::detectFormat(las), pave::CloudFormat::Las);
  las[104] = static_cast<char>(0x83); // LASzip sets bit 7 of the point format
  EXPECT_EQ(pave::detectFormat(las), pave::CloudFormat::Laz);
  EXPECT_EQ(pave::detectFormat("1.0 2.0 3.0\n"), pave::CloudFormat::Xyz);
  EXPECT_EQ(pave::detectFormat(std::string("\x89PNG\r\n\x1a\n", 8)), pave::CloudFormat::Unknown);

  pave::test::Scratch dir;
  pave::PointCloud c;
  c.push_back(1, 2, 3);
  pave::writePly(c, dir / "p.ply");
  fs::rename(dir / "p.ply", dir / "cloud.xyz"); // a misnamed file is still read as PLY
  EXPECT_EQ(pave::readCloud(dir / "cloud.xyz").coordinateType, pave::ScalarType::Float64);
}

TEST(Io, FileLevelBadInputsNameTheFile) {
  pave::test::Scratch dir;
  expectReadError(dir / "missing.ply", "no such file");
  expectReadError(dir.path(), "directory");
  std::ofstream(dir / "empty.las").close();
  expectReadError(dir / "empty.las", "empty");
  std::ofstream(dir / "image.png", std::ios::binary) << std::string("\x89PNG\r\n\x1a\n\0\0", 10);
  expectReadError(dir / "image.png", "unknown format");
  std::string laz(375, '\0');
  laz.replace(0, 4, "LASF");
  laz[104] = static_cast<char>(0x83);
  std::ofstream(dir / "c.laz", std::ios::binary) << laz;
  expectReadError(dir / "c.laz", "laszip");
}

TEST(Io, AtomicWriteLeavesNoPartialFileOnFailure) {
  pave::test::Scratch dir;
  const fs::path target = dir / "out.ply";
  std::ofstream(target) << "previous";
  EXPECT_THROW(pave::writeAtomically(target,
                                     [](std::ostream& out) {
                                       out << "half";
                                       throw pave::Error("interrupted");
                                     }),
               pave::Error);
  std::ifstream in(target);
  std::string kept;
  in >> kept;
  EXPECT_EQ(kept, "previous");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
  EXPECT_THROW(pave::writeCloud(pave::PointCloud{}, dir / "out.obj"), pave::Error);
  EXPECT_THROW(pave::writeXyz(pave::PointCloud{}, dir / "no-such-dir" / "a.xyz"), pave::Error);
}

// The precision requirement: 0.1 mm kept at UTM-size coordinates in every format.
TEST(Io, UtmCoordinatesKeepTenthOfMillimetreThroughEveryFormat) {
  pave::test::Scratch dir;
  pave::PointCloud c;
  c.origin = pave::suggestedOrigin({731245.1234, 4561020.5678, 312.0});
  for (int i = 0; i < 50; ++i)
    c.push_back(731245.1234 + i * 0.0011, 4561020.5678 - i * 0.0007, 312.0 + i * 1e-4);
  for (const char* name : {"c.ply", "c.las", "c.xyz"}) {
    pave::writeCloud(c, dir / name);
    const pave::PointCloud once = pave::readCloud(dir / name);
    pave::writeCloud(once, dir / (std::string("again-") + name));
    const pave::PointCloud twice = pave::readCloud(dir / (std::string("again-") + name));
    ASSERT_EQ(twice.size(), c.size()) << name;
    for (std::size_t i = 0; i < c.size(); ++i)
      EXPECT_LE((twice.world(i) - c.world(i)).cwiseAbs().maxCoeff(), 1e-4) << name << " point " << i;
  }
}

} // namespace

// ReadOptions::attributes = false: the same points, invalid ones dropped and counted as before, no
// other property held, in every format.
TEST(Io, CoordinatesOnlyReadsTheSamePointsWithoutTheirProperties) {
  pave::test::Scratch dir;
  pave::PointCloud c;
  for (int i = 0; i < 500; ++i) c.push_back(1.0 + 0.01 * i, 2.0 + 0.02 * (i % 17), 0.5 + 0.001 * i);
  c.push_back(0, 0, 0); // a depth camera's no return: dropped
  c.addAttribute("intensity", pave::ScalarType::UInt16, 7);
  pave::Attribute& klass = c.addAttribute("classification", pave::ScalarType::UInt8, 2);
  klass.values[3] = 6;
  for (const char* name : {"c.las", "c.ply", "c.xyz"}) {
    const std::filesystem::path file = dir / name;
    pave::writeCloud(c, file);
    const pave::PointCloud all = pave::readCloud(file);
    const pave::PointCloud bare = pave::readCloud(file, {.attributes = false});
    EXPECT_FALSE(all.attributes.empty()) << name;
    EXPECT_TRUE(bare.attributes.empty()) << name;
    ASSERT_EQ(bare.size(), all.size()) << name;
    EXPECT_EQ(bare.dropped.count(), all.dropped.count()) << name;
    EXPECT_EQ(bare.origin, all.origin) << name;
    EXPECT_EQ(bare.x, all.x) << name;
    EXPECT_EQ(bare.y, all.y) << name;
    EXPECT_EQ(bare.z, all.z) << name;
    EXPECT_EQ(bare.crs.epsg, all.crs.epsg) << name;
    EXPECT_EQ(bare.dropped.count(), 1u) << name;
  }
  // LAS and PLY skip them as they read (the stream readers themselves hold none).
  for (const char* name : {"c.las", "c.ply"}) {
    std::ifstream in(dir / name, std::ios::binary);
    const auto size = static_cast<std::uint64_t>(std::filesystem::file_size(dir / name));
    const pave::PointCloud bare = std::string(name).ends_with(".las")
                                      ? pave::readLas(in, name, size, {.attributes = false})
                                      : pave::readPly(in, name, size, {.attributes = false});
    EXPECT_TRUE(bare.attributes.empty()) << name;
    EXPECT_EQ(bare.size(), 500u) << name;
  }
}

// ReadOptions::window: the points of the full read whose world x, y lie in [min, max), the same
// coordinates to the bit, none of the others; invalid points only where they lie in the window.
TEST(Io, WindowReadsThePointsOfTheFullReadInsideItAndNoOthers) {
  pave::test::Scratch dir;
  pave::PointCloud c;
  for (int i = 0; i < 4000; ++i) c.push_back(0.5 + 0.0125 * (i % 80), 0.5 + 0.02 * (i / 80), 0.1 + 1e-4 * i);
  c.push_back(0, 0, 0); // a no return, at world (0, 0): in a window over the origin only
  c.addAttribute("intensity", pave::ScalarType::UInt16, 9);
  const Eigen::AlignedBox2d window(Eigen::Vector2d(0.6, 0.7), Eigen::Vector2d(1.0, 1.1));
  const Eigen::AlignedBox2d overOrigin(Eigen::Vector2d(-0.1, -0.1), Eigen::Vector2d(0.55, 0.55));
  for (const char* name : {"w.las", "w.ply"}) {
    const std::filesystem::path file = dir / name;
    pave::writeCloud(c, file);
    const pave::PointCloud all = pave::readCloud(file);
    const pave::PointCloud cut = pave::readCloud(file, {.window = window});
    std::size_t k = 0;
    for (std::size_t i = 0; i < all.size(); ++i) {
      const Eigen::Vector3d p = all.world(i);
      if (!(p.x() >= 0.6 && p.x() < 1.0 && p.y() >= 0.7 && p.y() < 1.1)) continue;
      ASSERT_LT(k, cut.size()) << name;
      EXPECT_EQ(cut.world(k), p) << name << " point " << i;
      EXPECT_EQ(cut.attributes.at(0).values[k], all.attributes.at(0).values[i]) << name;
      ++k;
    }
    EXPECT_EQ(k, cut.size()) << name;
    EXPECT_GT(k, 100u) << name;
    EXPECT_EQ(cut.dropped.count(), 0u) << name; // the no return lies outside
    const pave::PointCloud corner = pave::readCloud(file, {.window = overOrigin});
    EXPECT_EQ(corner.dropped.count(), 1u) << name;
    EXPECT_EQ(corner.size(), 12u) << name; // x 0.5–0.5375 by y 0.50–0.54
  }
  // LAS is cut as it is read (readCloud cuts the other formats after): its stream reader returns the
  // window alone.
  std::ifstream in(dir / "w.las", std::ios::binary);
  const auto size = static_cast<std::uint64_t>(std::filesystem::file_size(dir / "w.las"));
  EXPECT_EQ(pave::readLas(in, "w.las", size, {.window = window}).size(),
            pave::readCloud(dir / "w.las", {.window = window}).size());
  EXPECT_LT(pave::readCloud(dir / "w.las", {.window = window}).size(), 4000u);
}
