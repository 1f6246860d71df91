// PCD reader: hand-built files in ascii, binary and binary_compressed (LZF, with a small compressor
// here so that the decoder's back-references are exercised), organised clouds with NaN pixels, old
// headers, and bad input.
#include "pave/io.hpp"

#include "invalid_oracle.hpp"
#include "io/detail.hpp"
#include "scratch.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <unordered_map>
#include <vector>

namespace {

using pave::PointCloud;
using pave::ScalarType;

const char* const kData[] = {"ascii", "binary", "binary_compressed"};

struct Field {
  std::string name;
  char type; // F, I or U
  int size;
  int count = 1;
};

ScalarType scalarOf(const Field& f) {
  if (f.type == 'F') return f.size == 4 ? ScalarType::Float32 : ScalarType::Float64;
  const bool u = f.type == 'U';
  switch (f.size) {
  case 1: return u ? ScalarType::UInt8 : ScalarType::Int8;
  case 2: return u ? ScalarType::UInt16 : ScalarType::Int16;
  case 4: return u ? ScalarType::UInt32 : ScalarType::Int32;
  default: return u ? ScalarType::UInt64 : ScalarType::Int64;
  }
}

bool packedColour(const Field& f) { return f.name == "rgb" || f.name == "rgba"; }

std::string pcdHeader(const std::vector<Field>& fields, std::uint64_t width, std::uint64_t height,
                      const std::string& data) {
  std::ostringstream h;
  h << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS";
  for (const Field& f : fields) h << ' ' << f.name;
  h << "\nSIZE";
  for (const Field& f : fields) h << ' ' << f.size;
  h << "\nTYPE";
  for (const Field& f : fields) h << ' ' << f.type;
  h << "\nCOUNT";
  for (const Field& f : fields) h << ' ' << f.count;
  h << "\nWIDTH " << width << "\nHEIGHT " << height << "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << width * height
    << "\nDATA " << data << '\n';
  return h.str();
}

// One field value as stored: a packed colour's value is the integer of its four bytes.
void storeValue(const Field& f, double v, char* p) {
  if (f.name == "_")
    *p = static_cast<char>(v);
  else if (packedColour(f))
    pave::io::storeLE(p, static_cast<std::uint32_t>(v));
  else
    pave::io::storeScalarLE(scalarOf(f), v, p);
}

// A small LZF compressor (greedy; the last position of each 3-byte sequence as the match candidate, in
// liblzf's 8 KiB window), so that the decoder meets real back-references. Counts those it writes.
std::string lzfCompress(const std::string& in, int* references = nullptr) {
  std::string out, literals;
  const auto flush = [&] {
    for (std::size_t i = 0; i < literals.size(); i += 32) {
      const std::size_t n = std::min<std::size_t>(32, literals.size() - i);
      out += static_cast<char>(n - 1);
      out.append(literals, i, n);
    }
    literals.clear();
  };
  std::unordered_map<std::uint32_t, std::size_t> last;
  int refs = 0;
  for (std::size_t i = 0; i < in.size();) {
    if (i + 3 <= in.size()) {
      std::uint32_t key = 0;
      std::memcpy(&key, in.data() + i, 3);
      const auto it = last.find(key);
      const std::size_t candidate = it == last.end() ? i : it->second;
      last[key] = i;
      std::size_t len = 0;
      if (candidate < i && i - candidate <= 8192)
        while (i + len < in.size() && len < 264 && in[candidate + len] == in[i + len]) ++len;
      if (len >= 3) {
        flush();
        const std::size_t l = len - 2, off = i - candidate - 1;
        out += static_cast<char>((std::min<std::size_t>(l, 7) << 5) | (off >> 8));
        if (l >= 7) out += static_cast<char>(l - 7);
        out += static_cast<char>(off & 0xFF);
        i += len;
        ++refs;
        continue;
      }
    }
    literals += in[i++];
  }
  flush();
  if (references) *references = refs;
  return out;
}

// The body of a PCD file: one text line per point, packed records, or an LZF block of the fields one
// after another. values[i] holds point i's values, count of them for each field in order.
std::string pcdBody(const std::vector<Field>& fields, const std::vector<std::vector<double>>& values,
                    const std::string& data, int* references = nullptr) {
  std::string out;
  if (data == "ascii") {
    for (const auto& v : values) {
      for (std::size_t k = 0; k < v.size(); ++k) {
        char text[40];
        const auto end = std::to_chars(text, text + sizeof text, v[k]).ptr;
        out.append(k ? " " : "").append(text, end);
      }
      out += '\n';
    }
    return out;
  }
  std::vector<std::string> columns(fields.size());
  for (const auto& v : values) {
    std::size_t at = 0;
    for (std::size_t k = 0; k < fields.size(); ++k)
      for (int c = 0; c < fields[k].count; ++c) {
        char bytes[8];
        storeValue(fields[k], v[at++], bytes);
        if (data == "binary")
          out.append(bytes, static_cast<std::size_t>(fields[k].size));
        else if (fields[k].name != "_") // as PCL reads them, padding fields are not compressed
          columns[k].append(bytes, static_cast<std::size_t>(fields[k].size));
      }
  }
  if (data == "binary") return out;
  std::string raw;
  for (const std::string& c : columns) raw += c;
  const std::string packed = lzfCompress(raw, references);
  char sizes[8];
  pave::io::storeLE(sizes, static_cast<std::uint32_t>(packed.size()));
  pave::io::storeLE(sizes + 4, static_cast<std::uint32_t>(raw.size()));
  return std::string(sizes, 8) + packed;
}

PointCloud readString(const std::string& bytes, const std::string& name = "test.pcd",
                      const pave::ReadOptions& options = {}) {
  std::istringstream in(bytes);
  return pave::readPcd(in, name, bytes.size(), options);
}

// The what() of the pave::Error that a strict read of `bytes` raises, or "" when it reads.
std::string readError(const std::string& bytes, const std::string& name = "bad.pcd") {
  try {
    readString(bytes, name, {.strict = true});
  } catch (const pave::Error& e) {
    return e.what();
  }
  return "";
}

double rgb(unsigned r, unsigned g, unsigned b, unsigned a = 0) { return a << 24 | r << 16 | g << 8 | b; }

// x y z, a packed colour, an intensity, a three-value normal (skipped) and a padding byte.
const std::vector<Field> kSensorFields{{"x", 'F', 4},   {"y", 'F', 4},         {"z", 'F', 4},
                                       {"rgb", 'F', 4}, {"intensity", 'F', 4}, {"normal", 'F', 4, 3},
                                       {"_", 'U', 1, 1}};
const std::vector<std::vector<double>> kSensorPoints{{1.25, -2.5, 0.75, rgb(10, 200, 30), 0.5, 0, 0, 1, 0},
                                                     {3, 4, 5, rgb(255, 0, 128), 17, 1, 0, 0, 0},
                                                     {-1, 0.125, 2, rgb(0, 0, 0), 255, 0, 1, 0, 0}};

void expectSensorCloud(const PointCloud& c) {
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c.coordinateType, ScalarType::Float32);
  EXPECT_EQ(c.world(0), Eigen::Vector3d(1.25, -2.5, 0.75));
  EXPECT_EQ(c.world(2), Eigen::Vector3d(-1, 0.125, 2));
  std::vector<std::string> names;
  for (const auto& a : c.attributes)
    names.push_back(a.name + ":" + std::string(pave::scalarTypeName(a.type)));
  EXPECT_EQ(names, (std::vector<std::string>{"red:uint8", "green:uint8", "blue:uint8", "intensity:float32"}));
  EXPECT_EQ(c.attribute("red")->values, (std::vector<double>{10, 255, 0}));
  EXPECT_EQ(c.attribute("green")->values, (std::vector<double>{200, 0, 0}));
  EXPECT_EQ(c.attribute("blue")->values, (std::vector<double>{30, 128, 0}));
  EXPECT_EQ(c.attribute("intensity")->values, (std::vector<double>{0.5, 17, 255}));
  EXPECT_EQ(c.dropped.count(), 0u);
  EXPECT_TRUE(c.notes.empty());
}

} // namespace

TEST(PcdRead, EveryDataKindKeepsCoordinatesColourAndIntensityAndSkipsMultiValueAndPaddingFields) {
  for (const char* data : kData) {
    SCOPED_TRACE(data);
    expectSensorCloud(
        readString(pcdHeader(kSensorFields, 3, 1, data) + pcdBody(kSensorFields, kSensorPoints, data)));
  }
}

TEST(PcdRead, AsciiColourReadsAsTheIntegerPclWritesOrAsTheFloatOfItsBytes) {
  const std::vector<Field> fields{
      {"x", 'F', 4}, {"y", 'F', 4}, {"z", 'F', 4}, {"rgba", 'U', 4}, {"rgb", 'F', 4}};
  const float packed = std::bit_cast<float>(static_cast<std::uint32_t>(rgb(1, 2, 3)));
  char text[32];
  const std::string floatText(text, std::to_chars(text, text + sizeof text, packed).ptr);
  ASSERT_NE(floatText.find('e'), std::string::npos) << floatText; // a subnormal float: not integer text
  const std::string opaque = std::to_string(static_cast<std::uint32_t>(rgb(9, 8, 7, 255)));
  const std::string file =
      pcdHeader(fields, 2, 1, "ascii") + "1 2 3 " + opaque + " 4278190080\n4 5 6 0 " + floatText + "\n";
  // A clash: rgb and rgba would both give red, green and blue; the second is noted, not unpacked.
  const PointCloud c = readString(file);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.attribute("red")->values, (std::vector<double>{9, 0}));
  EXPECT_EQ(c.attribute("alpha")->values, (std::vector<double>{255, 0}));
  ASSERT_EQ(c.notes.size(), 1u);
  EXPECT_NE(c.notes[0].find("rgb not unpacked"), std::string::npos) << c.notes[0];

  const std::vector<Field> rgbOnly{{"x", 'F', 4}, {"y", 'F', 4}, {"z", 'F', 4}, {"rgb", 'F', 4}};
  const PointCloud d =
      readString(pcdHeader(rgbOnly, 2, 1, "ascii") + "1 2 3 " + opaque + "\n4 5 6 " + floatText + "\n");
  EXPECT_EQ(d.attribute("red")->values, (std::vector<double>{9, 1}));
  EXPECT_EQ(d.attribute("green")->values, (std::vector<double>{8, 2}));
  EXPECT_EQ(d.attribute("blue")->values, (std::vector<double>{7, 3}));
  EXPECT_EQ(d.attribute("alpha"), nullptr);
}

TEST(PcdRead, EveryPcdTypeReadsAsItsScalarTypeInEveryDataKind) {
  std::vector<Field> fields{{"x", 'F', 8}, {"y", 'I', 4}, {"z", 'U', 2}};
  std::vector<double> first{731245.1234, -7, 65535}, second{731246.5, 2147483647, 3};
  const std::vector<std::pair<Field, std::pair<double, double>>> extra{
      {{"f4", 'F', 4}, {-2.25, 1048576.5}},
      {{"i1", 'I', 1}, {-128, 127}},
      {{"u1", 'U', 1}, {0, 255}},
      {{"i2", 'I', 2}, {-32768, 32767}},
      {{"u2", 'U', 2}, {0, 65535}},
      {{"i4", 'I', 4}, {-2147483648.0, 2147483647}},
      {{"u4", 'U', 4}, {0, 4294967295.0}},
      {{"i8", 'I', 8}, {-9007199254740992.0, 42}},
      {{"u8", 'U', 8}, {9007199254740992.0, 1}}};
  for (const auto& [f, v] : extra) {
    fields.push_back(f);
    first.push_back(v.first);
    second.push_back(v.second);
  }
  for (const char* data : kData) {
    SCOPED_TRACE(data);
    const PointCloud c = readString(pcdHeader(fields, 2, 1, data) + pcdBody(fields, {first, second}, data));
    ASSERT_EQ(c.size(), 2u);
    EXPECT_EQ(c.coordinateType, ScalarType::Float64);
    EXPECT_EQ(c.world(0), Eigen::Vector3d(731245.1234, -7, 65535));
    EXPECT_EQ(c.world(1), Eigen::Vector3d(731246.5, 2147483647, 3));
    EXPECT_EQ(c.origin, Eigen::Vector3d(731000, -0, 65000));
    ASSERT_EQ(c.attributes.size(), extra.size());
    for (std::size_t k = 0; k < extra.size(); ++k) {
      const pave::Attribute& a = c.attributes[k];
      EXPECT_EQ(a.name, extra[k].first.name);
      EXPECT_EQ(a.type, scalarOf(extra[k].first)) << a.name;
      EXPECT_EQ(a.values, (std::vector<double>{extra[k].second.first, extra[k].second.second})) << a.name;
    }
  }
}

// liblzf's stream by hand, for 40 points of uchar x, y, z (120 bytes, x block, y block, z block).
TEST(PcdRead, LzfLiteralRunsAndOverlappingShortAndLongBackReferencesDecode) {
  const std::vector<Field> fields{{"x", 'U', 1}, {"y", 'U', 1}, {"z", 'U', 1}};
  std::string packed;
  // x: 7 forty times. A literal run of one byte, then a long-form back-reference (length field 7 and a
  // byte: 7 + 30 + 2 = 39) to 1 byte back, which overlaps what it writes.
  packed += std::string("\x00\x07", 2);
  packed += std::string("\xE0\x1E\x00", 3);
  // y: 0, 1, 2, 3 ten times. A literal run of four, then 36 bytes from 4 back (7 + 27 + 2).
  packed += std::string("\x03\x00\x01\x02\x03", 5);
  packed += std::string("\xE0\x1B\x03", 3);
  // z: 0..31 as a literal run of 32; a short-form back-reference (length field 4: 6 bytes) to 32 back
  // gives 0..5 again; a literal run gives 38 and 39.
  packed += static_cast<char>(31);
  for (int i = 0; i < 32; ++i) packed += static_cast<char>(i);
  packed += std::string("\x80\x1F", 2);
  packed += std::string("\x01\x26\x27", 3);
  char sizes[8];
  pave::io::storeLE(sizes, static_cast<std::uint32_t>(packed.size()));
  pave::io::storeLE(sizes + 4, std::uint32_t{120});
  const PointCloud c =
      readString(pcdHeader(fields, 40, 1, "binary_compressed") + std::string(sizes, 8) + packed);
  ASSERT_EQ(c.size(), 40u);
  for (std::size_t i = 0; i < 40; ++i) {
    const double z = i >= 32 && i < 38 ? double(i - 32) : double(i);
    ASSERT_EQ(c.world(i), Eigen::Vector3d(7, double(i % 4), z)) << i;
  }
}

TEST(PcdRead, OrganisedCloudDropsNanPixelsAndZerosWithTheirIndicesInEveryDataKind) {
  const std::vector<Field> fields{{"x", 'F', 4}, {"y", 'F', 4}, {"z", 'F', 4}, {"rgb", 'F', 4}};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::vector<double>> pixels;
  std::vector<std::uint64_t> dropped;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      const std::uint64_t i = pixels.size();
      const bool hole = (r == 0 && c == 0) || (r == 1 && c == 2) || (r == 2 && c == 3);
      const bool zero = r == 2 && c == 1;
      if (hole || zero) dropped.push_back(i);
      pixels.push_back({hole   ? nan
                        : zero ? 0
                               : 0.25 * c,
                        hole   ? nan
                        : zero ? 0
                               : 0.5 * r,
                        hole   ? nan
                        : zero ? 0
                               : 1.5,
                        double(rgb(r, c, 0))});
    }
  for (const char* data : kData) {
    SCOPED_TRACE(data);
    const std::string file = pcdHeader(fields, 4, 3, data) + pcdBody(fields, pixels, data);
    const PointCloud c = readString(file);
    ASSERT_EQ(c.size(), 8u);
    EXPECT_EQ(c.inputPoints(), 12u);
    EXPECT_EQ(c.dropped.index, dropped);
    EXPECT_EQ(c.dropped.nonFinite, 3u);
    EXPECT_EQ(c.dropped.zero, 1u);
    EXPECT_TRUE(std::isnan(c.dropped.xyz[0].x()));
    EXPECT_EQ(c.dropped.xyz[2], Eigen::Vector3d::Zero()); // pixel (2, 1)
    for (std::size_t k = 0; k < c.size(); ++k) {
      const std::uint64_t i = pave::inputIndex(c, k);
      const double row = double(i / 4), column = double(i % 4);
      EXPECT_EQ(c.world(k), Eigen::Vector3d(0.25 * column, 0.5 * row, 1.5)) << i;
      EXPECT_EQ(c.attribute("red")->values[k], row) << i;
      EXPECT_EQ(c.attribute("green")->values[k], column) << i;
    }
    EXPECT_EQ(pave::droppedSummary(c, "f.pcd"),
              "f.pcd: 4 invalid points dropped (3 NaN/inf, 1 at (0, 0, 0)); 8 kept");
  }
}

TEST(PcdRead, StrictRefusesTheFirstInvalidPointNamingItsLineOrByteAndPixel) {
  const std::vector<Field> fields{{"x", 'F', 4}, {"y", 'F', 4}, {"z", 'F', 4}};
  const std::vector<std::vector<double>> pixels{{1, 2, 3}, {4, 5, 6}, {0, 0, 0}, {NAN, NAN, NAN}};
  const std::string ascii = pcdHeader(fields, 2, 2, "ascii");
  EXPECT_NE(readError(ascii + pcdBody(fields, pixels, "ascii"))
                .find("pcd: bad.pcd: line 14: point 2 of 4 (row 1, column 0) is at (0, 0, 0)"),
            std::string::npos)
      << readError(ascii + pcdBody(fields, pixels, "ascii"));
  const std::string binary = pcdHeader(fields, 4, 1, "binary");
  const std::string what = readError(binary + pcdBody(fields, pixels, "binary"));
  EXPECT_NE(what.find("byte " + std::to_string(binary.size() + 24) + ": point 2 of 4 is at (0, 0, 0)"),
            std::string::npos)
      << what;
  const std::string compressed = pcdHeader(fields, 4, 1, "binary_compressed");
  const std::string packed = readError(
      compressed + pcdBody(fields, {{1, 2, 3}, {NAN, 0, 0}, {4, 5, 6}, {0, 0, 0}}, "binary_compressed"));
  EXPECT_NE(packed.find("byte " + std::to_string(compressed.size()) + ": point 1 of 4 has a NaN"),
            std::string::npos)
      << packed;
  EXPECT_EQ(readString(binary + pcdBody(fields, pixels, "binary")).size(), 2u); // not strict: dropped
}

// Runs of points are decoded a block at a time: against a one-by-one oracle, invalid points across
// block edges, a leading run of them (the origin comes from the first valid point), UTM coordinates.
TEST(PcdRead, InvalidPointsAcrossBlocksMatchAOneByOneOracle) {
  const std::vector<Field> fields{{"x", 'F', 8}, {"y", 'F', 8}, {"z", 'F', 4}, {"index", 'U', 4}};
  // 24-byte records: 43690 to a 1 MiB block
  const pave::test::InvalidOracle o = pave::test::invalidOracle(23, 100000, 43690);
  std::vector<std::vector<double>> points;
  for (std::size_t i = 0; i < o.points.size(); ++i)
    points.push_back({o.points[i].x(), o.points[i].y(), o.points[i].z(), static_cast<double>(i)});
  for (const char* data : {"binary", "binary_compressed"}) {
    SCOPED_TRACE(data);
    int references = 0;
    const PointCloud c =
        readString(pcdHeader(fields, o.points.size(), 1, data) + pcdBody(fields, points, data, &references));
    if (data == std::string("binary_compressed")) {
      EXPECT_GT(references, 1000);
    }
    pave::test::expectAsOracle(c, o);
  }
}

TEST(PcdRead, OldHeadersWithoutSizeTypeCountOrWidthRead) {
  // v.5: COLUMNS, no SIZE/TYPE/COUNT (floats), no WIDTH/HEIGHT/VIEWPOINT.
  const PointCloud a = readString("VERSION .5\nCOLUMNS x y z i\nPOINTS 2\nDATA ascii\n1 2 3 4\n5 6 7 8\n");
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a.world(1), Eigen::Vector3d(5, 6, 7));
  EXPECT_EQ(a.attribute("i")->type, ScalarType::Float32);
  // v.6: WIDTH without POINTS; CRLF lines; a blank line and comments.
  const PointCloud b =
      readString("# .PCD v.6\r\nVERSION .6\r\nFIELDS x y z\r\nSIZE 4 4 4\r\nTYPE F F F\r\nWIDTH 1\r\n\r\n"
                 "# comment\r\nDATA ascii\r\n1 2 3\r\n");
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b.world(0), Eigen::Vector3d(1, 2, 3));
  // An empty cloud keeps its fields.
  const std::vector<Field> fields{{"x", 'F', 4}, {"y", 'F', 4}, {"z", 'F', 4}, {"intensity", 'U', 2}};
  for (const char* data : kData) {
    const PointCloud e = readString(pcdHeader(fields, 0, 1, data));
    EXPECT_TRUE(e.empty());
    EXPECT_NE(e.attribute("intensity"), nullptr);
  }
}

// PCL writes its padding as F fields of SIZE 1, values in ascii too.
TEST(PcdRead, PaddingOfAnySizeAndDescriptorsBeforeTheCoordinatesAreSkipped) {
  const std::vector<Field> fields{
      {"hist", 'F', 4, 5}, {"_", 'F', 1, 3}, {"x", 'F', 4}, {"y", 'F', 4}, {"z", 'F', 4}};
  for (const char* data : {"ascii", "binary"}) {
    SCOPED_TRACE(data);
    const PointCloud c = readString(
        pcdHeader(fields, 2, 1, data) +
        pcdBody(fields, {{0, 1, 2, 3, 4, 1, 1, 1, -6.5, 2, 19.25}, {9, 9, 9, 9, 9, 0, 0, 0, 1, 2, 3}}, data));
    ASSERT_EQ(c.size(), 2u);
    EXPECT_TRUE(c.attributes.empty());
    EXPECT_EQ(c.world(0), Eigen::Vector3d(-6.5, 2, 19.25));
    EXPECT_EQ(c.world(1), Eigen::Vector3d(1, 2, 3));
  }
}

TEST(PcdRead, ViewpointOtherThanTheIdentityIsNotedNotApplied) {
  const std::string file =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\n"
      "VIEWPOINT 1 2 3 0.7071 0 0 0.7071\nPOINTS 1\nDATA ascii\n1 2 3\n";
  const PointCloud c = readString(file);
  EXPECT_EQ(c.world(0), Eigen::Vector3d(1, 2, 3));
  ASSERT_EQ(c.notes.size(), 1u);
  EXPECT_NE(c.notes[0].find("VIEWPOINT 1 2 3 0.7071 0 0 0.7071"), std::string::npos) << c.notes[0];
}

TEST(PcdRead, ReadCloudDetectsPcdByContentNotName) {
  const pave::test::Scratch dir;
  const std::vector<Field> fields{{"x", 'F', 4}, {"y", 'F', 4}, {"z", 'F', 4}};
  for (const char* data : kData) {
    const std::string bytes = pcdHeader(fields, 2, 1, data) + pcdBody(fields, {{1, 2, 3}, {4, 5, 6}}, data);
    EXPECT_EQ(pave::detectFormat(bytes), pave::CloudFormat::Pcd) << data;
    std::ofstream(dir / "scan.txt", std::ios::binary) << bytes;
    EXPECT_EQ(pave::readCloud(dir / "scan.txt").world(1), Eigen::Vector3d(4, 5, 6)) << data;
  }
  EXPECT_EQ(pave::detectFormat("FIELDS x y z\nPOINTS 0\nDATA ascii\n"), pave::CloudFormat::Pcd);
  EXPECT_EQ(pave::detectFormat("# x y z\n1 2 3\n"), pave::CloudFormat::Xyz);
  EXPECT_EQ(pave::formatName(pave::CloudFormat::Pcd), "PCD");
}

// -------------------------------------------------------------------------------------- bad input

TEST(PcdBadInput, WrongHeadersNameTheFileAndLine) {
  const std::string fields = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  const std::string tail = "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n";
  const std::vector<std::pair<std::string, std::string>> cases{
      {"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F Q\n" + tail,
       "line 4: field 'z' has TYPE 'Q' of SIZE 4"},
      {"FIELDS x y z\nSIZE 4 4 3\nTYPE F F F\n" + tail, "line 3: field 'z' has TYPE 'F' of SIZE 3"},
      {"FIELDS x y z\nSIZE 4 4 4\nTYPE I I F8\n" + tail, "line 3: field 'z' has TYPE 'F8'"},
      {"FIELDS x y z\nSIZE 4 4\n" + tail, "line 2: SIZE lists 2 values for 3 FIELDS"},
      {"SIZE 4 4 4\n" + fields + tail, "line 1: SIZE before FIELDS"},
      {"FIELDS x y\n" + tail, "line 1: FIELDS has no 'z'"},
      {"FIELDS x y z y\n" + tail, "line 1: two fields named 'y'"},
      {"FIELDS x y z\nCOUNT 1 1 2\n" + tail, "line 2: coordinate z has COUNT 2, not 1"},
      {"FIELDS x y z\nCOUNT 1 1 0\n" + tail, "line 2: field 'z' has COUNT 0"},
      {"FIELDS x y z\nCOUNT 1 1 -1\n" + tail, "line 2: COUNT '-1' is not a whole number"},
      {fields + "WIDTH 2\nHEIGHT 2\nPOINTS 3\nDATA ascii\n",
       "line 7: POINTS 3 is not WIDTH × HEIGHT = 2 × 2"},
      {fields + "WIDTH 4294967296\nHEIGHT 4294967296\nDATA ascii\n",
       "line 5: WIDTH × HEIGHT is absurdly large"},
      {fields + "HEIGHT 1\nPOINTS 1\nDATA ascii\n", "line 5: HEIGHT without WIDTH"},
      {fields + "WIDTH 1 2\n", "line 5: WIDTH line must hold one value"},
      {fields + "WIDTH 99999999999999999999999\n",
       "line 5: WIDTH '99999999999999999999999' is absurdly large"},
      {fields + "VIEWPOINT 0 0 0 1 0 0\n" + tail, "line 5: VIEWPOINT must hold 7 values"},
      {fields + "VIEWPOINT 0 0 nan 1 0 0 0\n" + tail, "line 5: VIEWPOINT value 'nan' is not a finite number"},
      {fields + "WIDTH 1\nPOINTS 1\nDATA binary_lzf\n", "line 7: unknown DATA 'binary_lzf'"},
      {fields + "WIDTH 1\nPOINTS 1\n", "line 7: file ends before the DATA line"},
      {fields + "COLOUR red\n" + tail, "line 5: unknown header line starting with 'COLOUR'"},
      {"VERSION 0.7\nDATA ascii\n", "line 2: header has no FIELDS line"},
      {fields + "DATA ascii\n", "line 5: header has neither POINTS nor WIDTH"},
  };
  for (const auto& [file, fragment] : cases) {
    const std::string what = readError(file);
    EXPECT_NE(what.find("pcd: bad.pcd: " + fragment), std::string::npos)
        << what << "\nexpected: " << fragment;
  }
  EXPECT_NE(readError(std::string(2 << 20, '#')).find("header is longer than 1 MiB"), std::string::npos);
}

TEST(PcdBadInput, BadAsciiValuesNameTheLine) {
  const std::string h = "FIELDS x y z n\nCOUNT 1 1 1 2\nPOINTS 2\nDATA ascii\n";
  EXPECT_NE(readError(h + "1 2 3 4 5\n1  2  3  4\n")
                .find("line 6: point 1 of 2 has only 4 values; its FIELDS need 5"),
            std::string::npos);
  EXPECT_NE(readError(h + "1 2 3 4 5 6\n1 2 3 4 5\n")
                .find("line 5: point 0 of 2 has more than the 5 values of its FIELDS"),
            std::string::npos);
  EXPECT_NE(readError(h + "1 2 x 4 5\n1 2 3 4 5\n")
                .find("line 5: value 'x' of field z of point 0 of 2 is not a number"),
            std::string::npos);
  EXPECT_NE(
      readError(h + "1 2 3 4 5          \n").find("line 6: file ends after 1 of 2 points (truncated file?)"),
      std::string::npos);
}

TEST(PcdBadInput, TruncatedFilesFailAtEveryCutNamingThePlace) {
  for (const char* data : kData) {
    SCOPED_TRACE(data);
    const std::string file =
        pcdHeader(kSensorFields, 3, 1, data) + pcdBody(kSensorFields, kSensorPoints, data);
    ASSERT_EQ(readString(file).size(), 3u);
    const std::size_t bodyStart = file.find("DATA ") + file.substr(file.find("DATA ")).find('\n') + 1;
    for (std::size_t cut = 0; cut < file.size(); ++cut) {
      // Inside an ascii body, a cut in the middle of a number leaves a shorter valid number.
      if (data == std::string("ascii") && cut > bodyStart && file[cut - 1] != ' ' && file[cut - 1] != '\n')
        continue;
      const std::string what = readError(file.substr(0, cut), "cut.pcd");
      EXPECT_NE(what.find("pcd: cut.pcd: "), std::string::npos) << "cut at " << cut << ": " << what;
      EXPECT_TRUE(what.find(": line ") != std::string::npos || what.find(": byte ") != std::string::npos)
          << what;
    }
  }
}

TEST(PcdBadInput, StreamShorterThanItsAnnouncedSizeIsTruncatedNotGarbage) {
  const std::string file =
      pcdHeader(kSensorFields, 3, 1, "binary") + pcdBody(kSensorFields, kSensorPoints, "binary");
  std::istringstream in(file.substr(0, file.size() - 10));
  try {
    pave::readPcd(in, "short.pcd", file.size());
    FAIL() << "read a truncated stream";
  } catch (const pave::Error& e) {
    EXPECT_NE(std::string(e.what()).find("short.pcd: byte "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
}

TEST(PcdBadInput, CompressedBlocksWhoseSizesLieAreRefusedAtTheirByte) {
  const std::vector<Field> fields{{"x", 'F', 4}, {"y", 'F', 4}, {"z", 'F', 4}};
  const std::vector<std::vector<double>> pts{{1, 2, 3}, {1, 2, 3}, {1, 2, 3}, {4, 5, 6}};
  const std::string h = pcdHeader(fields, 4, 1, "binary_compressed");
  const std::string good = pcdBody(fields, pts, "binary_compressed");
  ASSERT_EQ(readString(h + good).size(), 4u);
  const std::uint64_t at = h.size();
  const auto withSizes = [&](std::uint32_t packed, std::uint32_t unpacked, std::string data) {
    char sizes[8];
    pave::io::storeLE(sizes, packed);
    pave::io::storeLE(sizes + 4, unpacked);
    return h + std::string(sizes, 8) + data;
  };
  const std::string lzf = good.substr(8);
  const auto n = static_cast<std::uint32_t>(lzf.size());
  const std::vector<std::pair<std::string, std::string>> cases{
      {withSizes(n + 1, 48, lzf), "byte " + std::to_string(at) + ": compressed size " +
                                      std::to_string(n + 1) + " runs past the end of the file"},
      {withSizes(n, 47, lzf),
       "byte " + std::to_string(at + 4) + ": uncompressed size 47 is not the 4 points of 12"},
      {withSizes(n, 4294967292u, lzf), "uncompressed size 4294967292 is not the 4 points"},
      {withSizes(n - 1, 48, lzf.substr(0, n - 1)), "LZF data end inside"},
      // A back-reference before the start of the output.
      {withSizes(2, 48, std::string("\x20\x00", 2)),
       "byte " + std::to_string(at + 8) + ": LZF data refer 1 bytes back"},
      // A literal run longer than the data left.
      {withSizes(3, 48, std::string("\x05\x01\x02", 3)), "LZF data end inside a run of 6 literal bytes"},
      // A back-reference missing its offset byte.
      {withSizes(3, 48, std::string("\x00\x01\x20", 3)), "LZF data end inside a back-reference"},
      // Data that give more than the block declares.
      {withSizes(n + 2, 48, lzf + std::string("\x00\x01", 2)), "bytes the block declares"},
  };
  for (const auto& [file, fragment] : cases) {
    const std::string what = readError(file);
    EXPECT_NE(what.find("pcd: bad.pcd: "), std::string::npos) << what;
    EXPECT_NE(what.find(fragment), std::string::npos) << what << "\nexpected: " << fragment;
  }
  // 1000 points (12000 bytes) cannot come from 100 bytes of LZF.
  const std::string many = pcdHeader(fields, 1000, 1, "binary_compressed");
  char sizes[8];
  pave::io::storeLE(sizes, std::uint32_t{100});
  pave::io::storeLE(sizes + 4, std::uint32_t{12000});
  const std::string lie = readError(many + std::string(sizes, 8) + std::string(100, '\0'));
  EXPECT_NE(
      lie.find("byte " + std::to_string(many.size()) + ": compressed size 100 cannot hold the 12000 bytes"),
      std::string::npos)
      << lie;
  // Data that give fewer bytes than declared: 36 of 48 (the compressed points of a 3-point file).
  const std::string three = pcdBody(fields, {{1, 2, 3}, {1, 2, 3}, {4, 5, 6}}, "binary_compressed").substr(8);
  const std::string what = readError(withSizes(static_cast<std::uint32_t>(three.size()), 48, three));
  EXPECT_NE(what.find("LZF data give 36 bytes, not the 48 the block declares"), std::string::npos) << what;
}

TEST(PcdBadInput, AbsurdPointCountsFailFastWithoutAllocating) {
  const std::vector<Field> fields{{"x", 'F', 4}, {"y", 'F', 4}, {"z", 'F', 4}};
  for (const char* data : kData) {
    SCOPED_TRACE(data);
    const auto t0 = std::chrono::steady_clock::now();
    const std::string what =
        readError(pcdHeader(fields, 1000000000000, 1, data) + pcdBody(fields, {{1, 2, 3}}, data));
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.5);
    EXPECT_NE(what.find("1000000000000"), std::string::npos) << what;
    EXPECT_TRUE(what.find(": line ") != std::string::npos || what.find(": byte ") != std::string::npos)
        << what;
  }
}
