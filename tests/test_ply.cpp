// PLY reader and writer: round trips, hand-built files of every format and type, and bad input.
#include "pave/io.hpp"

#include "invalid_oracle.hpp"
#include "io/detail.hpp"
#include "scratch.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace {

using pave::PointCloud;
using pave::ScalarType;

const char* const kFormats[] = {"ascii", "binary_little_endian", "binary_big_endian"};

PointCloud readString(const std::string& bytes, const std::string& name = "test.ply",
                      const pave::ReadOptions& options = {}) {
  std::istringstream in(bytes);
  return pave::readPly(in, name, bytes.size(), options);
}

std::string writeString(const PointCloud& cloud, const pave::PlyWriteOptions& options = {}) {
  std::ostringstream out;
  pave::writePly(cloud, out, options);
  return out.str();
}

// One record of a hand-built file: each value with the type it is stored as.
using Record = std::vector<std::pair<ScalarType, double>>;

// The body of a PLY file in `format`: text lines, or values packed little or big endian.
std::string body(const std::string& format, const std::vector<Record>& records) {
  std::string out;
  for (const Record& r : records) {
    for (std::size_t k = 0; k < r.size(); ++k) {
      const auto [type, value] = r[k];
      if (format == "ascii") {
        char text[40];
        const auto end = pave::isIntegral(type)
                             ? std::to_chars(text, text + 40, static_cast<long long>(value)).ptr
                             : std::to_chars(text, text + 40, value).ptr;
        out.append(k ? " " : "").append(text, end);
        continue;
      }
      char bytes[8];
      pave::io::storeScalarLE(type, value, bytes);
      const std::size_t n = pave::scalarTypeSize(type);
      if (format == "binary_big_endian") std::reverse(bytes, bytes + n);
      out.append(bytes, n);
    }
    if (format == "ascii") out += '\n';
  }
  return out;
}

PointCloud sampleCloud(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 5.0);
  PointCloud cloud;
  cloud.origin = {731000.0, 4561000.0, 0.0};
  for (std::size_t i = 0; i < n; ++i)
    cloud.push_back(731245.1234 + u(rng), 4561020.5678 + u(rng), 312.0 + u(rng));
  return cloud;
}

// Values that reach both ends of each type's range.
std::vector<double> extremes(ScalarType t) {
  switch (t) {
  case ScalarType::Int8: return {-128, 127, 5};
  case ScalarType::UInt8: return {0, 255, 7};
  case ScalarType::Int16: return {-32768, 32767, -3};
  case ScalarType::UInt16: return {0, 65535, 1234};
  case ScalarType::Int32: return {-2147483648.0, 2147483647.0, 42};
  case ScalarType::UInt32: return {0, 4294967295.0, 99};
  case ScalarType::Int64: return {-9007199254740992.0, 9007199254740992.0, 1};
  case ScalarType::UInt64: return {0, 9007199254740992.0, 2};
  case ScalarType::Float32: return {-2.25, 1048576.5, 0.1f};
  case ScalarType::Float64: return {731245.1234, 731246.5678, 731247.0625};
  }
  return {};
}

const std::pair<const char*, ScalarType> kPlyTypes[] = {
    {"char", ScalarType::Int8},      {"int8", ScalarType::Int8},       {"uchar", ScalarType::UInt8},
    {"uint8", ScalarType::UInt8},    {"short", ScalarType::Int16},     {"int16", ScalarType::Int16},
    {"ushort", ScalarType::UInt16},  {"uint16", ScalarType::UInt16},   {"int", ScalarType::Int32},
    {"int32", ScalarType::Int32},    {"uint", ScalarType::UInt32},     {"uint32", ScalarType::UInt32},
    {"float", ScalarType::Float32},  {"float32", ScalarType::Float32}, {"double", ScalarType::Float64},
    {"float64", ScalarType::Float64}};

std::string header(const std::string& format, const std::string& elements) {
  return "ply\nformat " + format + " 1.0\n" + elements + "end_header\n";
}

const std::string kXyzFloat = "property float x\nproperty float y\nproperty float z\n";

std::vector<Record> floatPoints(const std::vector<std::array<double, 3>>& pts) {
  std::vector<Record> out;
  for (const auto& p : pts)
    out.push_back({{ScalarType::Float32, p[0]}, {ScalarType::Float32, p[1]}, {ScalarType::Float32, p[2]}});
  return out;
}

// The what() of the pave::Error that reading `bytes` raises, or "" when it reads.
// The error of a strict read (which refuses invalid points; every other error is the same either way).
std::string readError(const std::string& bytes, const std::string& name = "bad.ply") {
  try {
    readString(bytes, name, {.strict = true});
  } catch (const pave::Error& e) {
    return e.what();
  }
  return "";
}

} // namespace

TEST(PlyRead, CoordinatesAndAttributesOfEveryScalarTypeInEveryFormat) {
  for (const char* format : kFormats)
    for (const auto& [typeName, type] : kPlyTypes) {
      SCOPED_TRACE(std::string(format) + " " + typeName);
      const std::string t = typeName;
      const auto v = extremes(type);
      const std::string file = header(format, "element vertex 2\nproperty " + t + " x\nproperty " + t +
                                                  " y\nproperty " + t + " z\nproperty " + t + " value\n") +
                               body(format, {{{type, v[0]}, {type, v[1]}, {type, v[2]}, {type, v[0]}},
                                             {{type, v[2]}, {type, v[0]}, {type, v[1]}, {type, v[1]}}});
      const PointCloud c = readString(file);
      ASSERT_EQ(c.size(), 2u);
      EXPECT_EQ(c.world(0), Eigen::Vector3d(v[0], v[1], v[2]));
      EXPECT_EQ(c.world(1), Eigen::Vector3d(v[2], v[0], v[1]));
      ASSERT_EQ(c.attributes.size(), 1u);
      EXPECT_EQ(c.attributes[0].name, "value");
      EXPECT_EQ(c.attributes[0].type, type);
      EXPECT_EQ(c.attributes[0].values, (std::vector<double>{v[0], v[1]}));
      const ScalarType expected = type == ScalarType::Float32 ? ScalarType::Float32 : ScalarType::Float64;
      EXPECT_EQ(c.coordinateType, expected);
    }
}

TEST(PlyRead, MixedCoordinateTypesGiveAnExactCoordinateType) {
  const auto typeOf = [](const std::string& types) {
    std::istringstream names(types);
    std::string x, y, z;
    names >> x >> y >> z;
    return readString(header("ascii", "element vertex 0\nproperty " + x + " x\nproperty " + y +
                                          " y\nproperty " + z + " z\n"))
        .coordinateType;
  };
  EXPECT_EQ(typeOf("float float ushort"), ScalarType::Float32);
  EXPECT_EQ(typeOf("float float int"), ScalarType::Float64); // float cannot hold every int32
  EXPECT_EQ(typeOf("float double float"), ScalarType::Float64);
  EXPECT_EQ(typeOf("short short short"), ScalarType::Float64);
}

TEST(PlyRoundTrip, EveryAttributeTypeSurvivesBinaryAndAsciiWithFloatAndDoubleCoordinates) {
  PointCloud cloud = sampleCloud(3, 1);
  const ScalarType types[] = {ScalarType::Int8,    ScalarType::UInt8,  ScalarType::Int16, ScalarType::UInt16,
                              ScalarType::Int32,   ScalarType::UInt32, ScalarType::Int64, ScalarType::UInt64,
                              ScalarType::Float32, ScalarType::Float64};
  for (ScalarType t : types)
    cloud.attributes.push_back({"a_" + std::string(pave::scalarTypeName(t)), t, extremes(t)});
  for (bool ascii : {false, true})
    for (ScalarType ct : {ScalarType::Float32, ScalarType::Float64}) {
      SCOPED_TRACE(std::string(ascii ? "ascii " : "binary ") + std::string(pave::scalarTypeName(ct)));
      const PointCloud back = readString(writeString(cloud, {ct, ascii}));
      ASSERT_EQ(back.size(), cloud.size());
      EXPECT_EQ(back.coordinateType, ct);
      for (std::size_t i = 0; i < cloud.size(); ++i)
        for (int a = 0; a < 3; ++a) {
          const double w = cloud.world(i)[a];
          EXPECT_EQ(back.world(i)[a],
                    ct == ScalarType::Float32 ? static_cast<double>(static_cast<float>(w)) : w);
        }
      ASSERT_EQ(back.attributes.size(), cloud.attributes.size());
      for (std::size_t k = 0; k < cloud.attributes.size(); ++k) {
        const auto& a = cloud.attributes[k];
        const bool wide =
            a.type == ScalarType::Int64 || a.type == ScalarType::UInt64; // PLY has no 64-bit ints
        EXPECT_EQ(back.attributes[k].name, a.name);
        EXPECT_EQ(back.attributes[k].type, wide ? ScalarType::Float64 : a.type);
        EXPECT_EQ(back.attributes[k].values, a.values) << a.name;
      }
    }
}

TEST(PlyRoundTrip, UtmCoordinatesWithDoublesAreExactThroughReadWriteRead) {
  PointCloud cloud;
  cloud.push_back(731245.1234, 4561020.5678, 312.0123);
  cloud.push_back(731245.1235, 4561020.5679, 312.0124);
  for (bool ascii : {false, true}) {
    const PointCloud once = readString(writeString(cloud, {ScalarType::Float64, ascii}));
    EXPECT_EQ(once.origin, Eigen::Vector3d(731000.0, 4561000.0, 0.0));
    const PointCloud twice = readString(writeString(once, {ScalarType::Float64, ascii}));
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      EXPECT_EQ(once.world(i), cloud.world(i));
      EXPECT_EQ(twice.world(i), cloud.world(i));
    }
  }
}

TEST(PlyWrite, AsciiUsesShortestRoundTripText) {
  PointCloud cloud;
  cloud.push_back(731245.1234, 0.1, 312.5);
  cloud.attributes.push_back({"red", ScalarType::UInt8, {300}}); // clamped, as the binary writer does
  const std::string text = writeString(cloud, {ScalarType::Float64, true});
  EXPECT_NE(text.find("end_header\n731245.1234 0.1 312.5 255\n"), std::string::npos) << text;
  EXPECT_EQ(readString(writeString(cloud)).attribute("red")->values[0], 255);
}

TEST(PlyRead, BlocksOfManyRecordsDecodeLikeOneByOne) {
  // 23-byte records, so the 1 MiB read blocks end in the middle of a record.
  const std::size_t n = 120000;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-50.0, 50.0);
  std::vector<Record> records;
  for (std::size_t i = 0; i < n; ++i)
    records.push_back({{ScalarType::Float32, static_cast<float>(u(rng))},
                       {ScalarType::Float32, static_cast<float>(u(rng))},
                       {ScalarType::Float32, static_cast<float>(u(rng))},
                       {ScalarType::UInt8, static_cast<double>(rng() % 256)},
                       {ScalarType::UInt16, static_cast<double>(rng() % 65536)},
                       {ScalarType::Float64, u(rng)}});
  for (const char* format : kFormats) {
    SCOPED_TRACE(format);
    const PointCloud c = readString(
        header(format, "element vertex " + std::to_string(n) + "\n" + kXyzFloat +
                           "property uchar class\nproperty ushort intensity\nproperty double gps_time\n") +
        body(format, records));
    ASSERT_EQ(c.size(), n);
    for (std::size_t i = 0; i < n; i += 997) {
      EXPECT_EQ(c.world(i),
                Eigen::Vector3d(records[i][0].second, records[i][1].second, records[i][2].second));
      EXPECT_EQ(c.attribute("class")->values[i], records[i][3].second);
      EXPECT_EQ(c.attribute("intensity")->values[i], records[i][4].second);
      EXPECT_EQ(c.attribute("gps_time")->values[i], records[i][5].second);
    }
    EXPECT_EQ(c.world(n - 1).x(), records[n - 1][0].second);
  }
}

TEST(PlyRead, OriginComesFromTheFirstPointAndLocalsAreWorldMinusOrigin) {
  const PointCloud c =
      readString(header("binary_little_endian",
                        "element vertex 2\nproperty double x\nproperty double y\nproperty double z\n") +
                 body("binary_little_endian", {{{ScalarType::Float64, 731245.1234},
                                                {ScalarType::Float64, 4561020.5678},
                                                {ScalarType::Float64, 12.5}},
                                               {{ScalarType::Float64, 731246.0},
                                                {ScalarType::Float64, 4561021.0},
                                                {ScalarType::Float64, 13.0}}}));
  EXPECT_EQ(c.origin, Eigen::Vector3d(731000.0, 4561000.0, 0.0));
  EXPECT_EQ(c.x[1], 246.0);
  EXPECT_EQ(c.y[1], 21.0);
  EXPECT_EQ(c.z[1], 13.0);
}

TEST(PlyRead, CrlfHeaderAndCrlfAsciiLinesReadLikeLf) {
  for (const char* format : kFormats) {
    SCOPED_TRACE(format);
    std::string h =
        "ply\r\nformat " + std::string(format) +
        " 1.0\r\ncomment RealSense viewer\r\nobj_info camera D435\r\nelement vertex 2\r\n"
        "property float x\r\nproperty float y\r\nproperty float z\r\nproperty uchar red\r\nend_header\r\n";
    std::string b = body(format, {{{ScalarType::Float32, 1},
                                   {ScalarType::Float32, 2},
                                   {ScalarType::Float32, 3},
                                   {ScalarType::UInt8, 200}},
                                  {{ScalarType::Float32, 4},
                                   {ScalarType::Float32, 5},
                                   {ScalarType::Float32, 6},
                                   {ScalarType::UInt8, 100}}});
    if (std::string(format) == "ascii") b = "1 2 3 200\r\n4 5 6 100\r\n";
    const PointCloud c = readString(h + b);
    ASSERT_EQ(c.size(), 2u);
    EXPECT_EQ(c.world(1), Eigen::Vector3d(4, 5, 6));
    EXPECT_EQ(c.attribute("red")->values, (std::vector<double>{200, 100}));
  }
}

TEST(PlyRead, FacesBeforeAndAfterVerticesAndVertexListsAreSkipped) {
  using S = ScalarType;
  for (const char* format : kFormats) {
    SCOPED_TRACE(format);
    const std::string h =
        header(format, "element camera 1\nproperty float view_px\nproperty uchar id\n"
                       "element face 2\nproperty list uchar int vertex_indices\nproperty uchar flag\n"
                       "element vertex 2\nproperty float x\nproperty list ushort float normal\n"
                       "property float y\nproperty float z\nproperty short label\n"
                       "element face2 1\nproperty list uint int vertex_indices\n");
    const std::vector<Record> camera = {{{S::Float32, 1.5}, {S::UInt8, 3}}};
    const std::vector<Record> faces = {
        {{S::UInt8, 3}, {S::Int32, 0}, {S::Int32, 1}, {S::Int32, 2}, {S::UInt8, 9}},
        {{S::UInt8, 0}, {S::UInt8, 8}}};
    const std::vector<Record> vertices = {
        {{S::Float32, 1},
         {S::UInt16, 2},
         {S::Float32, 0.5},
         {S::Float32, -0.5},
         {S::Float32, 2},
         {S::Float32, 3},
         {S::Int16, -7}},
        {{S::Float32, 4}, {S::UInt16, 0}, {S::Float32, 5}, {S::Float32, 6}, {S::Int16, 8}}};
    const std::vector<Record> after = {{{S::UInt32, 2}, {S::Int32, 0}, {S::Int32, 1}}};
    const PointCloud c = readString(h + body(format, camera) + body(format, faces) + body(format, vertices) +
                                    body(format, after));
    ASSERT_EQ(c.size(), 2u);
    EXPECT_EQ(c.world(0), Eigen::Vector3d(1, 2, 3));
    EXPECT_EQ(c.world(1), Eigen::Vector3d(4, 5, 6));
    ASSERT_EQ(c.attributes.size(), 1u); // the normal list is not kept
    EXPECT_EQ(c.attributes[0].name, "label");
    EXPECT_EQ(c.attributes[0].values, (std::vector<double>{-7, 8}));
  }
}

TEST(PlyRead, ElementsAfterTheVerticesAreNeverRead) {
  for (const char* format : kFormats) {
    SCOPED_TRACE(format);
    const std::string file =
        header(format, "element vertex 1\n" + kXyzFloat +
                           "element face 1000\nproperty list uchar int vertex_indices\n") +
        body(format, floatPoints({{1, 2, 3}})) + "\xff\xff";
    EXPECT_EQ(readString(file).size(), 1u);
  }
}

TEST(PlyRead, EmptyVertexElementGivesAnEmptyCloudWithItsProperties) {
  for (const char* format : kFormats) {
    const PointCloud c =
        readString(header(format, "element vertex 0\n" + kXyzFloat + "property uchar red\n"));
    EXPECT_TRUE(c.empty());
    ASSERT_NE(c.attribute("red"), nullptr);
    EXPECT_EQ(c.attribute("red")->type, ScalarType::UInt8);
  }
}

TEST(PlyRead, BadHeadersNameTheFileAndLine) {
  const std::string vtx = "element vertex 1\n" + kXyzFloat;
  const std::string data = "1 2 3\n";
  const std::pair<std::string, std::string> cases[] = {
      {"plx\nformat ascii 1.0\n" + vtx + "end_header\n" + data, "line 1: not a PLY file"},
      {"", "line 1: not a PLY file"},
      {"ply\n" + vtx + "end_header\n" + data, "line 2: element before the format line"},
      {"ply\nend_header\n", "line 2: header has no format line"},
      {"ply\nformat binary 1.0\n" + vtx + "end_header\n", "line 2: unknown format 'binary'"},
      {"ply\nformat\n", "line 2: format line must read"},
      {header("ascii", "element vertex 1\nproperty float3 x\n") + data,
       "line 4: unknown property type 'float3'"},
      {header("ascii", "element vertex 1\nproperty list float int x\n"), "line 4: list count type 'float'"},
      {header("ascii", "element face 1\nproperty list uchar int vertex_indices\n") + "0\n",
       "line 5: header declares no vertex element"},
      {header("ascii", "element vertex 1\nproperty float x\nproperty float y\n") + "1 2\n",
       "line 3: element vertex has no 'z' property"},
      {header("ascii", "element vertex 1\nproperty list uchar float x\nproperty float y\nproperty float z\n"),
       "line 3: vertex property x is a list"},
      {header("ascii", "element vertex abc\n" + kXyzFloat),
       "line 3: element count 'abc' is not a whole number"},
      {header("ascii", "element vertex 1e6\n" + kXyzFloat),
       "line 3: element count '1e6' is not a whole number"},
      {header("ascii", "element vertex -5\n" + kXyzFloat), "line 3: element count '-5' is negative"},
      {header("ascii", "element vertex 99999999999999999999999\n" + kXyzFloat), "line 3: element count"},
      {"ply\nformat ascii 1.0\n" + vtx, "line 7: file ends before end_header"},
      {"ply\nformat ascii 1.0\nproperty float x\n", "line 3: property before any element"},
      {header("ascii", vtx + "property float x\n"), "line 7: element vertex has two properties named 'x'"},
      {header("ascii", "banana split\n"), "line 3: unknown header line starting with 'banana'"},
      {"ply\nformat ascii 1.0\nformat ascii 1.0\n", "line 3: second format line"},
      {"ply\nformat ascii 1.0\n" + std::string(1100000, 'c') + "\n", "line 3: header is longer than 1 MiB"},
  };
  for (const auto& [file, expected] : cases) {
    const std::string what = readError(file);
    EXPECT_NE(what.find("bad.ply"), std::string::npos) << what;
    EXPECT_NE(what.find(expected), std::string::npos) << "expected '" << expected << "' in: " << what;
  }
}

// Fuzz finding: the reader kept a name the writer then refused, so a readable file was not writable.
TEST(PlyFuzzRegression, PropertyNameWithControlBytesIsRefusedByTheReader) {
  const std::string what = readError(header("ascii", "element vertex 1\n" + kXyzFloat +
                                                         "property ushort in\x1f"
                                                         "ten\n") +
                                     "1 2 3 4\n");
  EXPECT_NE(what.find("line 7: property name"), std::string::npos) << what;
  const std::string element = readError(header("ascii", "element ver\x7f"
                                                        "tex 0\n"));
  EXPECT_NE(element.find("line 3: element name"), std::string::npos) << element;
}

TEST(PlyRead, HeaderLineAndPropertyCountsAreCapped) {
  std::string manyLines = "ply\nformat ascii 1.0\n";
  for (int i = 0; i < 10001; ++i) manyLines += "comment x\n";
  EXPECT_NE(readError(manyLines).find("line 10001: header has more than 10000 lines"), std::string::npos);
  std::string manyProps = "ply\nformat ascii 1.0\nelement vertex 0\n";
  for (int i = 0; i < 1025; ++i) manyProps += "property uchar p" + std::to_string(i) + "\n";
  EXPECT_NE(readError(manyProps).find("line 1028: element has more than 1024 properties"), std::string::npos);
}

TEST(PlyRead, BadAsciiDataNamesTheFileAndLine) {
  const std::string h = header("ascii", "element vertex 2\n" + kXyzFloat + "property uchar red\n"); // 8 lines
  const std::string faceFirst = header("ascii", "element face 1\nproperty list uchar int vertex_indices\n"
                                                "element vertex 1\n" +
                                                    kXyzFloat);
  const std::pair<std::string, std::string> cases[] = {
      {h + "1.5 2.5 3.5 4\n5.5 6.5 7.5\n", "line 10: vertex 1 has too few values (property red is missing)"},
      {h + "1 2 3 4\n5 6 7 8 9\n", "line 10: vertex 1 has more values than its 4 properties"},
      {h + "1 2 3 4\n5 6 abc 8\n", "line 10: value 'abc' of property z of vertex 1 is not a number"},
      {h + "1 2 3 4\n5 6 7,5 8\n", "line 10: value '7,5' of property z"},
      {h + "1 2 3 4\n5 1e999 7 8\n", "line 10: value '1e999' of property y of vertex 1 is not a number"},
      {h + "1 2 3 4\n5 nan 7 8\n", "line 10: vertex 1 of 2 has a NaN or infinite coordinate"},
      {h + "inf 2 3 4\n5 6 7 8\n", "line 9: vertex 0 of 2 has a NaN or infinite coordinate"},
      {h + "1.000000 2.000000 3.000000 4\n", "line 10: file ends after 1 of 2 vertex records"},
      {header("ascii", "element vertex 1000\n" + kXyzFloat) + "1 2 3\n4 5 6\n",
       "line 3: element vertex declares 1000 records but the 12 bytes after the header can hold at most 2"},
      {faceFirst + "-1 4 5\n1 2 3\n",
       "line 10: list vertex_indices of face 0 has a count that is not a whole number"},
      {faceFirst + "2.5 4 5\n1 2 3\n",
       "line 10: list vertex_indices of face 0 has a count that is not a whole number"},
      {faceFirst + "4 1 2 3\n1 2 3\n",
       "line 10: face 0 has too few values (property vertex_indices is missing)"},
  };
  for (const auto& [file, expected] : cases) {
    const std::string what = readError(file);
    EXPECT_NE(what.find("bad.ply"), std::string::npos) << what;
    EXPECT_NE(what.find(expected), std::string::npos) << "expected '" << expected << "' in: " << what;
  }
}

TEST(PlyRead, BadBinaryDataNamesTheFileAndByte) {
  using S = ScalarType;
  const std::string le = "binary_little_endian";
  const std::string h = header(le, "element vertex 2\n" + kXyzFloat);
  const auto faces = [&](const std::string& countType, const std::vector<Record>& records) {
    return header(le, "element face " + std::to_string(records.size()) + "\nproperty list " + countType +
                          " int vertex_indices\nelement vertex 1\n" + kXyzFloat) +
           body(le, records) + body(le, floatPoints({{1, 2, 3}}));
  };
  const std::pair<std::string, std::string> cases[] = {
      {h + body(le, floatPoints({{1, 2, 3}})),
       "byte " + std::to_string(h.size()) +
           ": header declares 2 points of 12 bytes but only 12 bytes follow"},
      {h + body(le, floatPoints({{1, 2, 3}, {4, NAN, 6}})),
       "byte " + std::to_string(h.size() + 12) + ": vertex 1 of 2 has a NaN or infinite coordinate"},
      {h + body(le, floatPoints({{1, 2, INFINITY}, {4, 5, 6}})),
       "byte " + std::to_string(h.size()) + ": vertex 0 of 2 has a NaN or infinite coordinate"},
      {faces("char", {{{S::Int8, -1}}}), "list vertex_indices of face 0 has a negative count -1"},
      {faces("uchar", {{{S::UInt8, 200}, {S::Int32, 1}}}),
       "list vertex_indices of face 0 of 200 items runs past the end"},
      {faces("uint", {{{S::UInt32, 4294967295.0}}}), "of 4294967295 items runs past the end"},
      {header(le, "element face 100\nproperty float a\nelement vertex 1\n" + kXyzFloat) +
           std::string(24, '\0'),
       "element face declares 100 records of at least 4 bytes but only 24 bytes follow"},
  };
  for (const auto& [file, expected] : cases) {
    const std::string what = readError(file);
    EXPECT_NE(what.find("bad.ply"), std::string::npos) << what;
    EXPECT_NE(what.find("byte "), std::string::npos) << what;
    EXPECT_NE(what.find(expected), std::string::npos) << "expected '" << expected << "' in: " << what;
  }
}

TEST(PlyRead, StreamShorterThanItsAnnouncedSizeIsTruncatedNotGarbage) {
  PointCloud cloud = sampleCloud(50, 3);
  const std::string file = writeString(cloud);
  std::istringstream in(file.substr(0, file.size() - 30));
  try {
    pave::readPly(in, "short.ply", file.size());
    FAIL() << "read a truncated stream";
  } catch (const pave::Error& e) {
    EXPECT_NE(std::string(e.what()).find("short.ply: byte "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("file ends inside vertex 48 of 50"), std::string::npos) << e.what();
  }
}

TEST(PlyRead, TruncatedBinaryFileFailsAtEveryCutPoint) {
  using S = ScalarType;
  for (const char* format : {"binary_little_endian", "binary_big_endian"}) {
    SCOPED_TRACE(format);
    const std::string file =
        header(format, "element face 2\nproperty list uchar int vertex_indices\nelement vertex 3\n" +
                           kXyzFloat + "property list uchar uchar tags\nproperty ushort intensity\n") +
        body(format,
             {{{S::UInt8, 3}, {S::Int32, 0}, {S::Int32, 1}, {S::Int32, 2}}, {{S::UInt8, 1}, {S::Int32, 0}}}) +
        body(format, {{{S::Float32, 1},
                       {S::Float32, 2},
                       {S::Float32, 3},
                       {S::UInt8, 2},
                       {S::UInt8, 7},
                       {S::UInt8, 8},
                       {S::UInt16, 9}},
                      {{S::Float32, 4}, {S::Float32, 5}, {S::Float32, 6}, {S::UInt8, 0}, {S::UInt16, 10}},
                      {{S::Float32, 7},
                       {S::Float32, 8},
                       {S::Float32, 9},
                       {S::UInt8, 1},
                       {S::UInt8, 5},
                       {S::UInt16, 11}}});
    ASSERT_EQ(readString(file).size(), 3u);
    for (std::size_t cut = 0; cut < file.size(); ++cut) {
      const std::string what = readError(file.substr(0, cut), "cut.ply");
      EXPECT_NE(what.find("cut.ply: "), std::string::npos) << "cut at " << cut << ": " << what;
      EXPECT_TRUE(what.find("line ") != std::string::npos || what.find("byte ") != std::string::npos) << what;
    }
  }
}

TEST(PlyRead, TruncatedAsciiFileFailsWhereverAWholeValueIsLost) {
  const std::string file = writeString(sampleCloud(4, 5), {ScalarType::Float64, true});
  ASSERT_EQ(readString(file).size(), 4u);
  const std::size_t bodyStart = file.find("end_header\n") + 11;
  for (std::size_t cut = 0; cut < file.size(); ++cut) {
    // Inside the body, a cut in the middle of a number leaves a shorter valid number.
    if (cut > bodyStart && file[cut - 1] != ' ' && file[cut - 1] != '\n') continue;
    const std::string what = readError(file.substr(0, cut), "cut.ply");
    EXPECT_NE(what.find("cut.ply: line "), std::string::npos) << "cut at " << cut << ": " << what;
  }
}

TEST(PlyRead, HeaderClaimingATrillionVerticesFailsFastWithoutAllocating) {
  for (const char* format : kFormats) {
    SCOPED_TRACE(format);
    const auto t0 = std::chrono::steady_clock::now();
    const std::string what = readError(header(format, "element vertex 1000000000000\n" + kXyzFloat) +
                                       body(format, floatPoints({{1, 2, 3}})));
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.5);
    EXPECT_NE(what.find("declares 1000000000000"), std::string::npos) << what;
  }
}

TEST(PlyRead, ReadCloudDetectsPlyByContent) {
  const pave::test::Scratch dir;
  const PointCloud cloud = sampleCloud(10, 9);
  pave::writePly(cloud, dir / "scan.dat");
  const PointCloud back = pave::readCloud(dir / "scan.dat");
  ASSERT_EQ(back.size(), cloud.size());
  EXPECT_EQ(back.world(9), cloud.world(9));
}

TEST(PlyWrite, RefusesPropertyNamesThatWouldBreakTheHeaderAndLeavesNoFile) {
  const pave::test::Scratch dir;
  PointCloud cloud = sampleCloud(2, 11);
  for (const char* bad : {"two words", "", "x", "line\nbreak"}) {
    cloud.attributes = {{bad, ScalarType::UInt8, {1, 2}}};
    try {
      pave::writePly(cloud, dir / "out.ply");
      FAIL() << "wrote attribute '" << bad << "'";
    } catch (const pave::Error& e) {
      EXPECT_NE(std::string(e.what()).find("out.ply"), std::string::npos) << e.what();
    }
    EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
  }
}

TEST(PlyWrite, RefusesNonFiniteCoordinatesUnlessAskedAndTheReaderDropsThem) {
  PointCloud cloud;
  cloud.push_back(1, NAN, 3);
  cloud.push_back(4, 5, 6);
  EXPECT_THROW(writeString(cloud), pave::Error);
  const PointCloud back = readString(writeString(cloud, {.nonFiniteCoordinates = true}));
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back.world(0), Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(back.dropped.index, std::vector<std::uint64_t>{0});
}

// Sensors write NaN (organised clouds) and (0, 0, 0) ("no return"); the reader drops them, in every
// encoding and through both the fixed-record and the list-walking paths.
TEST(PlyRead, InvalidPointsAreDroppedCountedAndIndexedInEveryFormat) {
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<std::array<double, 4>> pts{{NAN, 1, 2, 10}, {1, 2, 3, 11},    {0, 0, 0, 12},
                                               {4, 5, 6, 13},   {7, -inf, 8, 14}, {0, 0, 1, 15},
                                               {-0.0, 0, 0, 16}};
  for (const bool list : {false, true})
    for (const char* format : kFormats) {
      std::vector<Record> records;
      for (const auto& p : pts) {
        Record r{{ScalarType::Float32, p[0]},
                 {ScalarType::Float32, p[1]},
                 {ScalarType::Float32, p[2]},
                 {ScalarType::UInt16, p[3]}};
        if (list) r.push_back({ScalarType::UInt8, 0});
        records.push_back(r);
      }
      const std::string props = kXyzFloat + "property ushort intensity\n" +
                                (list ? "property list uchar int vertex_indices\n" : "");
      const std::string file = header(format, "element vertex 7\n" + props) + body(format, records);
      const PointCloud c = readString(file);
      SCOPED_TRACE(std::string(format) + (list ? " with a list" : ""));
      ASSERT_EQ(c.size(), 3u);
      EXPECT_EQ(c.inputPoints(), 7u);
      EXPECT_EQ(c.dropped.index, (std::vector<std::uint64_t>{0, 2, 4, 6}));
      EXPECT_EQ(c.dropped.nonFinite, 2u);
      EXPECT_EQ(c.dropped.zero, 2u);
      ASSERT_EQ(c.dropped.xyz.size(), 4u);
      EXPECT_TRUE(std::isnan(c.dropped.xyz[0].x()));
      EXPECT_EQ(c.dropped.xyz[1], Eigen::Vector3d::Zero());
      EXPECT_EQ(c.dropped.xyz[2].y(), -inf);
      EXPECT_EQ(c.world(0), Eigen::Vector3d(1, 2, 3));
      EXPECT_EQ(c.world(1), Eigen::Vector3d(4, 5, 6));
      EXPECT_EQ(c.world(2), Eigen::Vector3d(0, 0, 1)); // one zero coordinate is a point
      EXPECT_EQ(c.attribute("intensity")->values, (std::vector<double>{11, 13, 15}));
      EXPECT_NO_THROW(c.validate());
    }
}

// The fixed-record path drops in blocks: against a one-by-one oracle, invalid points across block
// edges, a leading run of them (the origin comes from the first valid point) and UTM coordinates.
TEST(PlyRead, InvalidPointsAcrossBlocksMatchAOneByOneOracle) {
  // 20-byte records: 52429 to a 1 MiB block
  const pave::test::InvalidOracle o = pave::test::invalidOracle(17, 200000, 52430);
  std::vector<Record> records;
  for (std::size_t i = 0; i < o.points.size(); ++i)
    records.push_back({{ScalarType::Float64, o.points[i].x()},
                       {ScalarType::Float64, o.points[i].y()},
                       {ScalarType::Float32, o.points[i].z()},
                       {ScalarType::UInt32, static_cast<double>(i)}});
  const std::string props = "property double x\nproperty double y\nproperty float z\nproperty uint index\n";
  const PointCloud c = readString(
      header("binary_little_endian", "element vertex " + std::to_string(o.points.size()) + "\n" + props) +
      body("binary_little_endian", records));
  pave::test::expectAsOracle(c, o);
}

TEST(PlyRead, StrictRefusesTheFirstInvalidPointNamingItsPlace) {
  const std::string h = header("binary_little_endian", "element vertex 3\n" + kXyzFloat);
  const std::string what =
      readError(h + body("binary_little_endian", floatPoints({{1, 2, 3}, {0, 0, 0}, {4, 5, 6}})));
  EXPECT_NE(what.find("byte " + std::to_string(h.size() + 12) + ": vertex 1 of 3 is at (0, 0, 0)"),
            std::string::npos)
      << what;
  const std::string ascii = readError(header("ascii", "element vertex 2\n" + kXyzFloat) + "1 2 3\n0 0 0\n");
  EXPECT_NE(ascii.find("line 9: vertex 1 of 2 is at (0, 0, 0)"), std::string::npos) << ascii;
}
