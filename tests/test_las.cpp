// LAS reader and writer: round trips, hand-packed files of every header version, CRS records,
// precision of projected coordinates, and every bad input the reader refuses.
#include "paths.hpp"
#include "pave/io.hpp"
#include "pave/synth.hpp"

#include "scratch.hpp"
#include "wkt.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

namespace {

const std::string kName = "survey.las";

// Little-endian byte packing for files built by hand, independent of the writer.
struct Bytes {
  std::string s;
  template <class T> Bytes& add(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    s.append(b, sizeof(T));
    return *this;
  }
  template <class T> void put(std::size_t at, T v) { std::memcpy(&s[at], &v, sizeof(T)); }
  Bytes& text(const std::string& t, std::size_t width) {
    std::string padded = t;
    padded.resize(width, '\0');
    s += padded;
    return *this;
  }
};

// The public header block of LAS 1.minor (Table 3 of LAS 1.4 R15), to be followed by `vlrBytes` of
// VLRs and then the point records.
struct HeaderSpec {
  int minor = 2;
  std::uint8_t format = 0;
  std::uint16_t recordLength = 20;
  std::uint32_t legacyCount = 0;
  std::uint64_t count = 0; // 1.4 64-bit count
  std::uint32_t vlrCount = 0;
  std::size_t vlrBytes = 0;
  double scale[3] = {0.01, 0.01, 0.01};
  double offset[3] = {0, 0, 0};
  std::uint16_t globalEncoding = 0;
  std::uint64_t evlrStart = 0;
  std::uint32_t evlrCount = 0;
};

std::size_t headerSize(int minor) { return minor >= 4 ? 375 : minor == 3 ? 235 : 227; }

Bytes packHeader(const HeaderSpec& h) {
  Bytes b;
  b.text("LASF", 4).add<std::uint16_t>(0).add(h.globalEncoding).text("", 16);
  b.add<std::uint8_t>(1).add(static_cast<std::uint8_t>(h.minor)).text("hand", 32).text("test_las", 32);
  b.add<std::uint16_t>(1).add<std::uint16_t>(2024).add(static_cast<std::uint16_t>(headerSize(h.minor)));
  b.add(static_cast<std::uint32_t>(headerSize(h.minor) + h.vlrBytes)).add(h.vlrCount);
  b.add(h.format).add(h.recordLength).add(h.legacyCount);
  for (int r = 0; r < 5; ++r) b.add<std::uint32_t>(0);
  for (double v : h.scale) b.add(v);
  for (double v : h.offset) b.add(v);
  for (int k = 0; k < 6; ++k) b.add(0.0); // bounds are not trusted by the reader
  if (h.minor >= 3) b.add<std::uint64_t>(0);
  if (h.minor >= 4) {
    b.add(h.evlrStart).add(h.evlrCount).add(h.count);
    for (int r = 0; r < 15; ++r) b.add<std::uint64_t>(0);
  }
  return b;
}

std::string packVlr(const std::string& user, std::uint16_t id, const std::string& payload) {
  Bytes b;
  b.add<std::uint16_t>(0).text(user, 16).add(id).add(static_cast<std::uint16_t>(payload.size())).text("", 32);
  return b.s + payload;
}

// A format 0 record (Table 7).
std::string record0(std::int32_t X, std::int32_t Y, std::int32_t Z, std::uint16_t intensity,
                    std::uint8_t returnsByte, std::uint8_t classByte) {
  Bytes b;
  b.add(X).add(Y).add(Z).add(intensity).add(returnsByte).add(classByte);
  b.add<std::int8_t>(-12).add<std::uint8_t>(7).add<std::uint16_t>(42);
  return b.s;
}

pave::PointCloud readBytes(const std::string& bytes, std::uint64_t size,
                           const pave::ReadOptions& options = {}) {
  std::istringstream in(bytes);
  return pave::readLas(in, kName, size, options);
}
pave::PointCloud readBytes(const std::string& bytes) { return readBytes(bytes, bytes.size()); }

std::string writeBytes(const pave::PointCloud& cloud, const pave::LasWriteOptions& options) {
  std::ostringstream out;
  pave::writeLas(cloud, out, options);
  return out.str();
}

// Expects readLas to throw a pave::Error naming the file and `place`, and containing `fragment`.
void expectLasError(const std::string& bytes, const std::string& place, const std::string& fragment = {},
                    std::uint64_t size = 0) {
  try {
    readBytes(bytes, size != 0 ? size : bytes.size());
    ADD_FAILURE() << "no error for " << place << " " << fragment;
  } catch (const pave::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(kName), std::string::npos) << what;
    EXPECT_NE(what.find(place), std::string::npos) << what;
    EXPECT_NE(what.find(fragment), std::string::npos) << what;
  }
}

// A seeded cloud near a UTM position, coordinates on the 0.1 mm grid, with every LAS attribute of `format`.
pave::PointCloud surveyCloud(int format, std::size_t n = 500) {
  std::mt19937 rng(1234 + format);
  const auto uniform = [&](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); };
  pave::PointCloud c;
  c.origin = {731000, 4561000, 200};
  for (std::size_t i = 0; i < n; ++i)
    c.push_back(731000 + uniform(0, 500000) * 1e-4, 4561000 + uniform(0, 500000) * 1e-4,
                200 + uniform(-9999, 9999) * 1e-4);
  const bool extended = format >= 6;
  using T = pave::ScalarType;
  const auto fill = [&](const char* name, T type, int lo, int hi) {
    auto& a = c.addAttribute(name, type);
    for (auto& v : a.values) v = uniform(lo, hi);
  };
  fill("intensity", T::UInt16, 0, 65535);
  fill("return_number", T::UInt8, 1, extended ? 15 : 5);
  fill("number_of_returns", T::UInt8, 1, extended ? 15 : 5);
  fill("classification", T::UInt8, 0, extended ? 255 : 31);
  if (extended)
    fill("scan_angle", T::Int16, -15000, 15000);
  else
    fill("scan_angle", T::Int8, -90, 90);
  fill("user_data", T::UInt8, 0, 255);
  fill("point_source_id", T::UInt16, 0, 65535);
  if (format == 1 || format == 3 || extended) {
    auto& t = c.addAttribute("gps_time", T::Float64);
    for (auto& v : t.values) v = 1.3e9 + uniform(0, 1 << 30) * 1e-6;
  }
  if (format == 2 || format == 3 || format >= 7)
    for (const char* rgb : {"red", "green", "blue"}) fill(rgb, T::UInt16, 0, 65535);
  if (format == 8) fill("nir", T::UInt16, 0, 65535);
  return c;
}

void expectSameCloud(const pave::PointCloud& a, const pave::PointCloud& b, double tolerance) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    ASSERT_LE((a.world(i) - b.world(i)).cwiseAbs().maxCoeff(), tolerance) << i;
  for (const auto& attr : a.attributes) {
    const pave::Attribute* got = b.attribute(attr.name);
    ASSERT_NE(got, nullptr) << attr.name;
    EXPECT_EQ(got->type, attr.type) << attr.name;
    EXPECT_EQ(got->values, attr.values) << attr.name;
  }
}

void roundTrip(int minor, int format) {
  SCOPED_TRACE("LAS 1." + std::to_string(minor) + " format " + std::to_string(format));
  const pave::PointCloud cloud = surveyCloud(format);
  const pave::PointCloud back = readBytes(writeBytes(cloud, {1e-4, minor, format}));
  EXPECT_EQ(back.coordinateType, pave::ScalarType::Int32);
  expectSameCloud(cloud, back, 1e-9);
  EXPECT_EQ(back.attributes.size(), cloud.attributes.size());
}

TEST(LasRoundTrip, Las12Formats0To3KeepCoordinatesAndAttributes) {
  for (int format = 0; format <= 3; ++format) roundTrip(2, format);
}

TEST(LasRoundTrip, Las14Formats0To3And6To8KeepCoordinatesAndAttributes) {
  for (int format : {0, 1, 2, 3, 6, 7, 8}) roundTrip(4, format);
}

TEST(LasRoundTrip, PathOverloadIsReadByReadCloud) {
  pave::test::Scratch dir;
  const pave::PointCloud cloud = surveyCloud(3, 50);
  pave::writeLas(cloud, dir / "a.las", {1e-4, 2, 3});
  expectSameCloud(cloud, pave::readCloud(dir / "a.las"), 1e-9);
}

TEST(LasRoundTrip, MissingReturnFieldsAreWrittenAsSingleReturns) {
  pave::PointCloud cloud;
  cloud.push_back(1, 2, 3);
  const pave::PointCloud back = readBytes(writeBytes(cloud, {}));
  EXPECT_EQ(back.attribute("return_number")->values[0], 1);
  EXPECT_EQ(back.attribute("number_of_returns")->values[0], 1);
  EXPECT_EQ(back.attribute("intensity")->values[0], 0);
}

TEST(LasRoundTrip, ScanAngleConvertsBetweenDegreesAndSteps) {
  pave::PointCloud cloud;
  cloud.push_back(1, 2, 3);
  cloud.addAttribute("scan_angle", pave::ScalarType::Int8, -30);
  const pave::PointCloud steps = readBytes(writeBytes(cloud, {1e-4, 4, 6}));
  EXPECT_EQ(steps.attribute("scan_angle")->values[0], -5000); // 0.006° steps
  const pave::PointCloud degrees = readBytes(writeBytes(steps, {1e-4, 2, 0}));
  EXPECT_EQ(degrees.attribute("scan_angle")->values[0], -30);
}

TEST(LasWrite, HeaderHoldsBoundsCountsAndPointsByReturn) {
  pave::PointCloud cloud;
  cloud.origin = {500000, 0, 0};
  for (int i = 0; i < 4; ++i) cloud.push_back(500000 + i, -i, 0.5 * i);
  cloud.addAttribute("return_number", pave::ScalarType::UInt8).values = {1, 2, 2, 3};
  const std::string las12 = writeBytes(cloud, {1e-3, 2, 1});
  const auto at = [](const std::string& s, std::size_t offset, auto v) {
    std::memcpy(&v, s.data() + offset, sizeof v);
    return v;
  };
  EXPECT_EQ(at(las12, 107, std::uint32_t{}), 4u);
  EXPECT_EQ(at(las12, 111, std::uint32_t{}), 1u);
  EXPECT_EQ(at(las12, 115, std::uint32_t{}), 2u);
  EXPECT_EQ(at(las12, 119, std::uint32_t{}), 1u);
  EXPECT_DOUBLE_EQ(at(las12, 155, double{}), 500000); // offset = origin
  EXPECT_DOUBLE_EQ(at(las12, 179, double{}), 500003); // max x
  EXPECT_DOUBLE_EQ(at(las12, 187, double{}), 500000); // min x
  EXPECT_DOUBLE_EQ(at(las12, 203, double{}), -3);     // min y
  EXPECT_DOUBLE_EQ(at(las12, 211, double{}), 1.5);    // max z
  EXPECT_EQ(las12.size(), 227u + 4 * 28);

  const std::string las14 = writeBytes(cloud, {1e-3, 4, 6});
  EXPECT_EQ(at(las14, 107, std::uint32_t{}), 0u); // legacy counts stay zero for formats 6–10
  EXPECT_EQ(at(las14, 247, std::uint64_t{}), 4u);
  EXPECT_EQ(at(las14, 255 + 8, std::uint64_t{}), 2u);
  EXPECT_EQ(las14.size(), 375u + 4 * 30);
}

TEST(LasWrite, UnsupportedVersionsAndFormatsThrow) {
  const pave::PointCloud cloud = surveyCloud(0, 3);
  for (auto [minor, format] : {std::pair{2, 6}, {4, 4}, {4, 10}, {4, 11}, {3, 0}, {2, -1}})
    EXPECT_THROW(writeBytes(cloud, {1e-4, minor, format}), pave::Error) << minor << " " << format;
  EXPECT_THROW(writeBytes(cloud, {0.0, 2, 0}), pave::Error);
}

TEST(LasWrite, CoordinateBeyondInt32AtScaleThrowsAndLeavesNoFile) {
  pave::PointCloud cloud;
  cloud.push_back(0, 0, 0);
  cloud.push_back(300000, 0, 0); // 3·10⁹ steps of 0.1 mm
  EXPECT_THROW(writeBytes(cloud, {}), pave::Error);
  pave::test::Scratch dir;
  try {
    pave::writeLas(cloud, dir / "far.las");
    ADD_FAILURE() << "no error";
  } catch (const pave::Error& e) {
    EXPECT_NE(std::string(e.what()).find("far.las"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("point 1"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
  EXPECT_NO_THROW(writeBytes(cloud, {1e-3, 2, 0}));
}

TEST(LasPrecision, UtmPointKeepsTenthMillimetreThroughReadWriteRead) {
  pave::PointCloud cloud;
  cloud.origin = pave::suggestedOrigin({731245.1234, 4561020.5678, 312.4321}); // LAS offset = origin
  cloud.push_back(731245.1234, 4561020.5678, 312.4321);
  cloud.push_back(731245.1235, 4561020.5677, 312.4320);
  const pave::PointCloud first = readBytes(writeBytes(cloud, {1e-4, 2, 0}));
  const pave::PointCloud second = readBytes(writeBytes(first, {1e-4, 4, 6}));
  for (const auto* c : {&first, &second}) {
    EXPECT_LT(c->local(0).cwiseAbs().maxCoeff(), 1e4); // small locals, fit for float arithmetic
    EXPECT_NEAR(c->world(0).x(), 731245.1234, 1e-6);
    EXPECT_NEAR(c->world(0).y(), 4561020.5678, 1e-6);
    EXPECT_NEAR(c->world(0).z(), 312.4321, 1e-6);
    EXPECT_NEAR(c->world(1).x() - c->world(0).x(), 1e-4, 1e-7);
  }
}

TEST(LasRead, Las10FileBuiltByHandReads) {
  HeaderSpec h;
  h.minor = 0;
  h.format = 1;
  h.recordLength = 28;
  h.legacyCount = 2;
  h.scale[2] = 0.001;
  h.offset[0] = 350000;
  const std::string vlr = packVlr("someone", 7, "opaque");
  h.vlrCount = 1;
  h.vlrBytes = vlr.size() + 2;
  Bytes file = packHeader(h);
  file.s += vlr;
  file.add<std::uint16_t>(0xCCDD); // LAS 1.0 point data start signature
  // returns byte: return 2 of 3, scan direction and edge bits set; class 6 with the withheld bit.
  file.s += record0(150, -20, 12345, 900, 2 | 3 << 3 | 0xC0, 6 | 0x80);
  file.add(1234.5);
  file.s += record0(-150, 20, 0, 901, 1 | 1 << 3, 2);
  file.add(1234.75);
  const pave::PointCloud c = readBytes(file.s);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_NEAR(c.world(0).x(), 350001.5, 1e-9);
  EXPECT_NEAR(c.world(0).y(), -0.2, 1e-12);
  EXPECT_NEAR(c.world(0).z(), 12.345, 1e-12);
  EXPECT_EQ(c.origin.x(), 350000); // suggestedOrigin of the first point
  EXPECT_NEAR(c.world(1).x(), 349998.5, 1e-9);
  EXPECT_EQ(c.attribute("return_number")->values, (std::vector<double>{2, 1}));
  EXPECT_EQ(c.attribute("number_of_returns")->values, (std::vector<double>{3, 1}));
  EXPECT_EQ(c.attribute("classification")->values, (std::vector<double>{6, 2}));
  EXPECT_EQ(c.attribute("intensity")->values, (std::vector<double>{900, 901}));
  EXPECT_EQ(c.attribute("scan_angle")->values, (std::vector<double>{-12, -12}));
  EXPECT_EQ(c.attribute("user_data")->values, (std::vector<double>{7, 7}));
  EXPECT_EQ(c.attribute("point_source_id")->values, (std::vector<double>{42, 42}));
  EXPECT_EQ(c.attribute("gps_time")->values, (std::vector<double>{1234.5, 1234.75}));
  EXPECT_EQ(c.attribute("red"), nullptr);
  EXPECT_FALSE(c.crs.known());
}

// A format 6 record (Table 13).
std::string record6(std::int32_t X, std::uint8_t returnsByte, std::uint8_t classification, double gpsTime) {
  Bytes b;
  b.add(X).add<std::int32_t>(0).add<std::int32_t>(0).add<std::uint16_t>(5).add(returnsByte);
  b.add<std::uint8_t>(0)
      .add(classification)
      .add<std::uint8_t>(1)
      .add<std::int16_t>(-300)
      .add<std::uint16_t>(9);
  b.add(gpsTime);
  return b.s;
}

TEST(LasRead, Las14SixtyFourBitCountAndEvlrWktAreUsed) {
  const std::string wkt = R"(PROJCS["ETRS89 / UTM zone 33N",GEOGCS["ETRS89",AUTHORITY["EPSG","4258"]],)"
                          R"(UNIT["metre",1,AUTHORITY["EPSG","9001"]],AUTHORITY["EPSG","25833"]])";
  HeaderSpec h;
  h.minor = 4;
  h.format = 6;
  h.recordLength = 30;
  h.legacyCount = 0;
  h.count = 3;
  h.globalEncoding = 1 << 4;
  h.evlrStart = 375 + 3 * 30;
  h.evlrCount = 1;
  Bytes file = packHeader(h);
  file.s += record6(100, 9 | 12 << 4, 200, 1.5) + record6(200, 1 | 1 << 4, 2, 2.5) +
            record6(300, 15 | 15 << 4, 0, 3.5);
  file.add<std::uint16_t>(0).text("LASF_Projection", 16).add<std::uint16_t>(2112);
  file.add<std::uint64_t>(wkt.size() + 2).text("", 32).text(wkt, wkt.size() + 2);
  const pave::PointCloud c = readBytes(file.s);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_NEAR(c.world(2).x(), 3.0, 1e-12);
  EXPECT_EQ(c.attribute("return_number")->values, (std::vector<double>{9, 1, 15}));
  EXPECT_EQ(c.attribute("number_of_returns")->values, (std::vector<double>{12, 1, 15}));
  EXPECT_EQ(c.attribute("classification")->values, (std::vector<double>{200, 2, 0}));
  EXPECT_EQ(c.attribute("scan_angle")->type, pave::ScalarType::Int16);
  EXPECT_EQ(c.attribute("scan_angle")->values[0], -300);
  EXPECT_EQ(c.attribute("gps_time")->values[2], 3.5);
  EXPECT_EQ(c.crs.wkt, wkt); // trailing NULs stripped
  EXPECT_EQ(c.crs.epsg, 25833);

  // A wrong nonzero legacy count is ignored in favour of the 64-bit one.
  file.put<std::uint32_t>(107, 2);
  EXPECT_EQ(readBytes(file.s).size(), 3u);
}

std::string extraBytesDescriptor(std::uint8_t type, std::uint8_t options, const std::string& name,
                                 double scale = 0) {
  Bytes b;
  b.add<std::uint16_t>(0).add(type).add(options).text(name, 32).add<std::uint32_t>(0);
  for (int k = 0; k < 9; ++k) b.add(0.0); // no_data, min, max
  b.add(scale).add(0.0).add(0.0);
  for (int k = 0; k < 3; ++k) b.add(0.0); // offset
  b.text("", 32);
  return b.s;
}

TEST(LasRead, RecordLengthBeyondFormatSkipsExtraBytesAndKeepsDescribedOnes) {
  // 7 extra bytes: 2 undocumented (type 0), a uint16 "distress", a scaled int16 "depth", 1 undescribed.
  const std::string descriptors = extraBytesDescriptor(0, 2, "pad") + extraBytesDescriptor(3, 0, "distress") +
                                  extraBytesDescriptor(4, 0x08, "depth", 0.001);
  for (bool described : {false, true}) {
    SCOPED_TRACE(described ? "with Extra Bytes VLR" : "without");
    const std::string vlr = described ? packVlr("LASF_Spec", 4, descriptors) : "";
    HeaderSpec h;
    h.recordLength = 27;
    h.legacyCount = 2;
    h.vlrCount = described ? 1 : 0;
    h.vlrBytes = vlr.size();
    Bytes file = packHeader(h);
    file.s += vlr;
    for (int i = 0; i < 2; ++i) {
      file.s += record0(100 * i, 0, 50, 0, 0x09, 0); // not at (0, 0, 0), which is dropped
      file.add<std::uint16_t>(0xFFFF).add<std::uint16_t>(3 + i).add<std::int16_t>(-25).add<std::uint8_t>(
          0xEE);
    }
    const pave::PointCloud c = readBytes(file.s);
    ASSERT_EQ(c.size(), 2u);
    EXPECT_NEAR(c.x[1], 1.0, 1e-12);
    EXPECT_EQ(c.attribute("point_source_id")->values[1], 42);
    EXPECT_EQ(c.attribute("pad"), nullptr);
    if (!described) {
      EXPECT_EQ(c.attribute("distress"), nullptr);
      continue;
    }
    ASSERT_NE(c.attribute("distress"), nullptr);
    EXPECT_EQ(c.attribute("distress")->type, pave::ScalarType::UInt16);
    EXPECT_EQ(c.attribute("distress")->values, (std::vector<double>{3, 4}));
    ASSERT_NE(c.attribute("depth"), nullptr);
    EXPECT_EQ(c.attribute("depth")->type, pave::ScalarType::Float64);
    EXPECT_DOUBLE_EQ(c.attribute("depth")->values[0], -0.025);
  }
}

TEST(LasRead, ZeroPointsGiveEmptyCloud) {
  HeaderSpec h;
  EXPECT_TRUE(readBytes(packHeader(h).s).empty());
  EXPECT_TRUE(readBytes(writeBytes(pave::PointCloud{}, {1e-4, 4, 7})).empty());
}

TEST(LasRead, LazCompressionBitIsRefusedMentioningLaszip) {
  HeaderSpec h;
  h.format = 0x83;
  expectLasError(packHeader(h).s, "byte 104", "laszip");
  h.format = 0x43;
  expectLasError(packHeader(h).s, "byte 104", "LAZ");
}

using pave::test::kUtm33nWkt;

TEST(LasCrs, WktRoundTripsAndGivesEpsgFromTopLevelAuthority) {
  pave::PointCloud cloud = surveyCloud(0, 10);
  cloud.crs.wkt = kUtm33nWkt;
  for (auto [minor, format] : {std::pair{2, 0}, {4, 6}}) {
    const std::string bytes = writeBytes(cloud, {1e-4, minor, format});
    const pave::PointCloud back = readBytes(bytes);
    EXPECT_EQ(back.crs.wkt, kUtm33nWkt);
    EXPECT_EQ(back.crs.epsg, 32633);
    EXPECT_EQ(bytes[6] & 0x10, minor == 4 ? 0x10 : 0); // WKT global-encoding bit in 1.4
  }
}

TEST(LasCrs, WktWithoutTopLevelAuthorityGivesNoEpsg) {
  pave::PointCloud cloud;
  cloud.push_back(0, 0, 0);
  cloud.crs.wkt = R"(LOCAL_CS["site grid",UNIT["metre",1,AUTHORITY["EPSG","9001"]]])";
  EXPECT_EQ(readBytes(writeBytes(cloud, {})).crs.epsg, 0);
  cloud.crs.wkt =
      R"(PROJCRS["WGS 84 / UTM zone 33N",BASEGEOGCRS["WGS 84",ID["EPSG",4326]],ID["EPSG",32633]])";
  EXPECT_EQ(readBytes(writeBytes(cloud, {})).crs.epsg, 32633); // WKT2 ID
}

TEST(LasCrs, GeoKeyDirectoryBuiltByHandGivesProjectedEpsg) {
  Bytes keys;
  for (std::uint16_t w : {1, 1, 0, 4, 1024, 0, 1, 1, 1025, 0, 1, 1, 2048, 0, 1, 4326, 3072, 0, 1, 32633})
    keys.add(w);
  const std::string vlr = packVlr("LASF_Projection", 34735, keys.s);
  HeaderSpec h;
  h.vlrCount = 1;
  h.vlrBytes = vlr.size();
  h.legacyCount = 1;
  const pave::PointCloud c = readBytes(packHeader(h).s + vlr + record0(1, 2, 3, 0, 0x09, 2));
  EXPECT_EQ(c.crs.epsg, 32633);
  EXPECT_TRUE(c.crs.wkt.empty());
}

TEST(LasCrs, EpsgOnlyIsWrittenAsGeoKeysAndReadBack) {
  pave::PointCloud cloud = surveyCloud(1, 5);
  for (int epsg : {32633, 4326}) {
    cloud.crs.epsg = epsg;
    EXPECT_EQ(readBytes(writeBytes(cloud, {1e-4, 2, 1})).crs.epsg, epsg);
  }
}

// A state plane's feet: from the WKT (GDAL's for the EPSG code) or the GeoTIFF keys, through a write.
TEST(LasCrs, StatePlaneFeetAreReadFromTheWktOrTheGeoKeysAndKeptThroughAWrite) {
  pave::PointCloud cloud = surveyCloud(0, 10);
  cloud.crs.wkt = pave::synth::epsgWkt(2994);
  for (auto [minor, format] : {std::pair{2, 0}, {4, 6}}) {
    const pave::PointCloud back = readBytes(writeBytes(cloud, {1e-4, minor, format}));
    EXPECT_EQ(back.crs.wkt, cloud.crs.wkt);
    EXPECT_EQ(back.crs.epsg, 2994);
    EXPECT_EQ(back.crs.horizontalUnit, 0.3048);
    EXPECT_EQ(back.crs.verticalUnit, 0.3048);
    EXPECT_TRUE(back.notes.empty());
    // What was read is written unchanged: the same WKT VLR, read in the same units.
    const std::string again = writeBytes(back, {1e-4, minor, format});
    EXPECT_NE(again.find(cloud.crs.wkt + '\0'), std::string::npos);
    EXPECT_EQ(readBytes(again).crs.horizontalUnit, 0.3048);
  }
  cloud.crs = {};
  cloud.crs.epsg = 2903;
  const pave::PointCloud keys = readBytes(writeBytes(cloud, {}));
  EXPECT_TRUE(keys.crs.wkt.empty());
  EXPECT_DOUBLE_EQ(keys.crs.horizontalUnit, 1200.0 / 3937.0);
  EXPECT_DOUBLE_EQ(keys.crs.verticalUnit, 1200.0 / 3937.0);
}

// ProjLinearUnitsGeoKey 3076, VerticalCSTypeGeoKey 4096, VerticalUnitsGeoKey 4099.
TEST(LasCrs, GeoKeyUnitsAndVerticalCrsAreRead) {
  const auto read = [](std::initializer_list<std::uint16_t> words) {
    Bytes keys;
    for (std::uint16_t w : words) keys.add(w);
    const std::string vlr = packVlr("LASF_Projection", 34735, keys.s);
    HeaderSpec h;
    h.vlrCount = 1;
    h.vlrBytes = vlr.size();
    h.legacyCount = 1;
    return readBytes(packHeader(h).s + vlr + record0(1, 2, 3, 0, 0x09, 2)).crs;
  };
  // A user-defined projection in feet over heights in metres.
  const pave::Crs user =
      read({1, 1, 0, 4, 1024, 0, 1, 1, 3072, 0, 1, 32767, 3076, 0, 1, 9002, 4099, 0, 1, 9001});
  EXPECT_EQ(user.epsg, 0);
  EXPECT_EQ(user.horizontalUnit, 0.3048);
  EXPECT_EQ(user.verticalUnit, 1);
  // UTM in metres over NAVD88 heights in US survey feet (EPSG:6360).
  const pave::Crs utm = read({1, 1, 0, 3, 1024, 0, 1, 1, 3072, 0, 1, 32633, 4096, 0, 1, 6360});
  EXPECT_EQ(utm.epsg, 32633);
  EXPECT_EQ(utm.horizontalUnit, 1);
  EXPECT_DOUBLE_EQ(utm.verticalUnit, 1200.0 / 3937.0);
}

TEST(LasCrs, WktGdalCannotReadIsNotedAndItsUnitsTakenAsMetres) {
  pave::PointCloud cloud = surveyCloud(0, 10);
  cloud.crs.wkt = "PROJCS[\"cut short\"";
  const pave::PointCloud back = readBytes(writeBytes(cloud, {}));
  EXPECT_EQ(back.crs.wkt, cloud.crs.wkt);
  EXPECT_EQ(back.crs.horizontalUnit, 1);
  ASSERT_EQ(back.notes.size(), 1u);
  EXPECT_EQ(back.notes[0], "GDAL cannot read the CRS: its units are taken as metres");
}

// ------------------------------------------------------------------------------- invalid points

// A depth camera's "no return" is world (0, 0, 0): after scale and offset, so with an offset it is
// stored as the integers that encode 0.
TEST(LasRead, PointsAtWorldZeroAreDroppedAfterScaleAndOffset) {
  for (double offset : {0.0, 0.5, -731245.25}) {
    SCOPED_TRACE(offset);
    HeaderSpec h;
    h.legacyCount = 5;
    for (double& o : h.offset) o = offset;
    const auto zero = static_cast<std::int32_t>(std::lround(-offset / 0.01));
    std::string file = packHeader(h).s;
    file += record0(zero, zero, zero, 1, 0x09, 2) + record0(zero + 100, zero + 200, zero + 300, 2, 0x09, 2);
    file += record0(zero, zero, zero, 3, 0x09, 2) + record0(zero, zero, zero + 1, 4, 0x09, 2);
    file += record0(zero + 1, zero, zero, 5, 0x09, 2);
    const pave::PointCloud c = readBytes(file);
    ASSERT_EQ(c.size(), 3u);
    EXPECT_EQ(c.inputPoints(), 5u);
    EXPECT_EQ(c.dropped.index, (std::vector<std::uint64_t>{0, 2}));
    EXPECT_EQ(c.dropped.zero, 2u);
    EXPECT_EQ(c.dropped.nonFinite, 0u);
    EXPECT_LE(c.dropped.xyz[1].cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_EQ(c.attribute("intensity")->values, (std::vector<double>{2, 4, 5}));
    EXPECT_NEAR(c.world(0).z(), 3.0, 1e-9);
    EXPECT_NEAR(c.world(1).z(), 0.01, 1e-9);
    try {
      readBytes(file, file.size(), {.strict = true});
      ADD_FAILURE() << "strict read";
    } catch (const pave::Error& e) {
      EXPECT_NE(std::string(e.what()).find("survey.las: byte 227: point 0 of 5 is at (0, 0, 0)"),
                std::string::npos)
          << e.what();
    }
  }
}

// libLAS 1.2 (phone apps) writes the header's bounds as zeros: noted, recomputed, never refused.
TEST(LasRead, HeaderBoundsThatDisagreeWithThePointsAreNotedNotRefused) {
  HeaderSpec h;
  h.legacyCount = 2;
  const pave::PointCloud zeros =
      readBytes(packHeader(h).s + record0(100, 200, 300, 1, 0x09, 2) + record0(150, 250, 350, 1, 0x09, 2));
  ASSERT_EQ(zeros.size(), 2u);
  ASSERT_EQ(zeros.notes.size(), 1u);
  EXPECT_NE(zeros.notes[0].find("header bounds (x 0.0000 .. 0.0000, y 0.0000 .. 0.0000"), std::string::npos)
      << zeros.notes[0];
  EXPECT_NE(zeros.notes[0].find("points' (x 1.0000 .. 1.5000, y 2.0000 .. 2.5000, z 3.0000 .. 3.5000)"),
            std::string::npos)
      << zeros.notes[0];
  EXPECT_EQ(pave::bounds(zeros).max, Eigen::Vector3d(1.5, 2.5, 3.5));
  // Right bounds give no note, dropped (0, 0, 0) points counted in them as a writer counts them.
  pave::PointCloud cloud = surveyCloud(0, 20);
  EXPECT_TRUE(readBytes(writeBytes(cloud, {})).notes.empty());
  cloud.origin.setZero();
  cloud.x[3] = cloud.y[3] = cloud.z[3] = 0;
  const pave::PointCloud back = readBytes(writeBytes(cloud, {1e-3, 2, 0}));
  EXPECT_EQ(back.dropped.index, std::vector<std::uint64_t>{3});
  EXPECT_TRUE(back.notes.empty()) << back.notes[0];
}

// A valid 1.2 format 0 file of `n` points, with a 4-byte opaque VLR.
std::string smallFile(std::uint32_t n = 3) {
  const std::string vlr = packVlr("someone", 1, "abcd");
  HeaderSpec h;
  h.legacyCount = n;
  h.vlrCount = 1;
  h.vlrBytes = vlr.size();
  std::string s = packHeader(h).s + vlr;
  for (std::uint32_t i = 0; i < n; ++i) s += record0(static_cast<std::int32_t>(i), 0, 50, 0, 0x09, 1);
  return s;
}

TEST(LasBadInput, HeaderFieldsNameTheirByte) {
  const std::string good = smallFile();
  ASSERT_EQ(readBytes(good).size(), 3u);
  const auto with = [&](auto change) {
    Bytes b{good};
    change(b);
    return b.s;
  };
  expectLasError("LASX" + good.substr(4), "byte 0", "LASF");
  expectLasError(good.substr(0, 100), "byte 100", "header");
  expectLasError(with([](Bytes& b) { b.s[24] = 2; }), "byte 24", "version 2.2");
  expectLasError(with([](Bytes& b) { b.s[25] = 5; }), "byte 25", "version 1.5");
  expectLasError(with([](Bytes& b) { b.put<std::uint16_t>(94, 200); }), "byte 94", "header size");
  expectLasError(with([](Bytes& b) { b.put<std::uint32_t>(96, 100); }), "byte 96", "inside");
  expectLasError(with([](Bytes& b) { b.put<std::uint32_t>(96, 100000); }), "byte 96", "beyond");
  expectLasError(with([](Bytes& b) { b.s[104] = 11; }), "byte 104", "format 11");
  expectLasError(with([](Bytes& b) { b.put<std::uint16_t>(105, 19); }), "byte 105", "record length");
  expectLasError(with([](Bytes& b) { b.put<std::uint32_t>(107, 4); }), "byte 107", "4 points");
  expectLasError(with([](Bytes& b) { b.put(131, 0.0); }), "byte 131", "scale");
  expectLasError(with([](Bytes& b) { b.put(139, std::nan("")); }), "byte 139", "scale");
  expectLasError(with([](Bytes& b) { b.put(147, 1e300); }), "byte 147", "absurd");
  expectLasError(with([](Bytes& b) { b.put(163, HUGE_VAL); }), "byte 163", "offset");
  expectLasError(with([](Bytes& b) { b.put(139, 1e6); }), "byte 139", "y scale factor 1e+06 is absurd");
  expectLasError(with([](Bytes& b) { b.put(163, -2e15); }), "byte 163", "y offset -2e+15 is absurd");
}

// What a fuzzer found (../shared/data/fuzz-findings, kept as a seed of the LAS corpus): scale factors
// and offsets of −7.8·10²⁹⁸, whose coordinates are finite but whose bounds and area overflowed.
TEST(LasBadInput, HugeScaleAndOffsetFoundByTheFuzzerAreRefusedAtTheScale) {
  const std::string path = std::string(PAVE_SOURCE_DIR) + "/fuzz/seeds/las/fuzz_huge_scale_offset.las";
  try {
    pave::readCloud(path);
    FAIL() << "read";
  } catch (const pave::Error& e) {
    EXPECT_NE(std::string(e.what()).find("byte 131"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("absurd"), std::string::npos) << e.what();
  }
}

TEST(LasBadInput, VlrsRunningPastThePointDataAreRefused) {
  const std::string good = smallFile();
  Bytes longVlr{good};
  longVlr.put<std::uint16_t>(227 + 20, 5); // 5 payload bytes where 4 fit
  expectLasError(longVlr.s, "byte 227", "VLR 1");
  Bytes moreVlrs{good};
  moreVlrs.put<std::uint32_t>(100, 2);
  expectLasError(moreVlrs.s, "byte 100", "VLRs");
  moreVlrs.put<std::uint32_t>(100, 0xFFFFFFFF);
  expectLasError(moreVlrs.s, "byte 100", "VLRs");
}

TEST(LasBadInput, EvlrOutsideTheFileIsRefused) {
  pave::PointCloud cloud = surveyCloud(6, 4);
  Bytes file{writeBytes(cloud, {1e-4, 4, 6})};
  file.put<std::uint32_t>(243, 1);
  file.put<std::uint64_t>(235, 375 + 2 * 30); // inside the point data
  expectLasError(file.s, "byte 235", "EVLR");
  file.put<std::uint64_t>(235, 375 + 4 * 30); // at the end: no room for the header
  expectLasError(file.s, "byte 243", "EVLR");
}

TEST(LasBadInput, TruncatedFileFailsAtEveryCut) {
  pave::PointCloud cloud = surveyCloud(7, 20);
  cloud.crs.wkt = kUtm33nWkt;
  const std::string full = writeBytes(cloud, {1e-4, 4, 7});
  const std::size_t points = full.size() - 20 * 36;
  for (std::size_t cut : {std::size_t{1}, std::size_t{3}, std::size_t{226}, std::size_t{300},
                          std::size_t{400}, points - 1, points + 35, full.size() - 1}) {
    SCOPED_TRACE(cut);
    expectLasError(full.substr(0, cut), "byte ");
    // A stream shorter than its declared size fails where the data ran out.
    if (cut >= 375)
      expectLasError(full.substr(0, cut), "byte " + std::to_string(cut), "truncated", full.size());
  }
}

TEST(LasBadInput, AbsurdPointCountFailsFastWithoutAllocating) {
  HeaderSpec h;
  h.minor = 4;
  h.count = 1000000000000ull;
  const auto start = std::chrono::steady_clock::now();
  expectLasError(packHeader(h).s, "byte 247", "1000000000000 points");
  h.minor = 2;
  h.legacyCount = 0xFFFFFFFF;
  expectLasError(packHeader(h).s, "byte 107", "points");
  // Even when the caller claims the bytes exist, memory is checked before allocation.
  expectLasError(packHeader(h).s, "byte", "", std::uint64_t{1} << 60);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(1));
}

} // namespace
