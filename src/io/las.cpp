// LAS 1.0–1.4 reader and writer, after the ASPRS LAS Specification 1.4 R15 (tables cited below) and
// the 1.0–1.3 specifications for the older headers, which share the first 227 bytes.
#include "pave/io.hpp"

#include "detail.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <istream>
#include <limits>
#include <optional>
#include <ostream>

namespace pave {

namespace {

const std::string kStage = "las";

// Public header block byte offsets (Table 3).
namespace hdr {
constexpr std::size_t globalEncoding = 6, versionMajor = 24, versionMinor = 25, systemId = 26, software = 58,
                      headerSize = 94, pointOffset = 96, vlrCount = 100, pointFormat = 104,
                      recordLength = 105, legacyCount = 107, legacyByReturn = 111, scale = 131, offset = 155,
                      max = 179, evlrStart = 235, evlrCount = 243, count = 247, byReturn = 255;
constexpr std::size_t size12 = 227, size13 = 235, size14 = 375; // minimum header size per version
} // namespace hdr
constexpr std::size_t kVlrHeader = 54, kEvlrHeader = 60, kExtraBytesDescriptor = 192;
constexpr std::uint16_t kWktRecord = 2112, kGeoKeyRecord = 34735, kExtraBytesRecord = 4;
constexpr std::uint16_t kWktEncodingBit = 1 << 4; // global encoding, 1.4
constexpr std::array<std::uint16_t, 11> kRecordSize{20, 28, 26, 34, 57, 63,
                                                    30, 36, 38, 59, 67}; // Tables 7–17
constexpr double kScanAngleStep = 0.006; // degrees per step of the 1.4 scan angle (Table 13)

// A value in a message, to 3 significant digits.
std::string shortNumber(double v) {
  std::array<char, 32> b{};
  const auto r = std::to_chars(b.data(), b.data() + b.size(), v, std::chars_format::general, 3);
  return {b.data(), r.ptr};
}

// m (or the CRS's unit): no coordinate a LAS file can hold reaches this (a planet's in millimetres
// is 10¹⁰); beyond it, differences, areas and bounds overflow.
constexpr double kMaxCoordinate = 1e15;

[[noreturn]] void fail(const std::string& name, std::uint64_t byte, const std::string& message) {
  throw Error(kStage, name, io::bytePlace(byte), message);
}

// One field of a point record kept as an attribute; `mask` != 0 marks a packed bit field.
struct Field {
  const char* name;
  ScalarType type;
  std::size_t offset;
  unsigned shift = 0, mask = 0;
};

std::vector<Field> recordFields(unsigned format) {
  using T = ScalarType;
  std::vector<Field> f{{"intensity", T::UInt16, 12}};
  if (format < 6) { // Table 7: 3 + 3 return bits in byte 14, class in the low 5 bits of byte 15
    f.insert(f.end(), {{"return_number", T::UInt8, 14, 0, 0x07},
                       {"number_of_returns", T::UInt8, 14, 3, 0x07},
                       {"classification", T::UInt8, 15, 0, 0x1F},
                       {"scan_angle", T::Int8, 16},
                       {"user_data", T::UInt8, 17},
                       {"point_source_id", T::UInt16, 18}});
    if (format == 1 || format >= 3) f.push_back({"gps_time", T::Float64, 20});
  } else { // Table 13: 4 + 4 return bits, a whole class byte, scan angle in 0.006° steps
    f.insert(f.end(), {{"return_number", T::UInt8, 14, 0, 0x0F},
                       {"number_of_returns", T::UInt8, 14, 4, 0x0F},
                       {"classification", T::UInt8, 16},
                       {"user_data", T::UInt8, 17},
                       {"scan_angle", T::Int16, 18},
                       {"point_source_id", T::UInt16, 20},
                       {"gps_time", T::Float64, 22}});
  }
  const bool rgbAt30 = format == 7 || format == 8 || format == 10;
  const std::size_t rgb = format == 2 ? 20 : format == 3 || format == 5 ? 28 : rgbAt30 ? 30 : 0;
  if (rgb != 0)
    f.insert(f.end(), {{"red", T::UInt16, rgb}, {"green", T::UInt16, rgb + 2}, {"blue", T::UInt16, rgb + 4}});
  if (format == 8 || format == 10) f.push_back({"nir", T::UInt16, 36});
  return f; // waveform packets (4, 5, 9, 10) are not kept
}

// ---------------------------------------------------------------------------------------------------
// Reading

// Forward-only reading that tracks the byte offset for error messages (EVLRs follow the points, so
// nothing needs a seek).
struct Source {
  std::istream& in;
  const std::string& name;
  std::uint64_t size;
  std::uint64_t pos = 0;

  void read(char* dst, std::size_t n, const std::string& what) {
    io::readExactly(in, dst, n, kStage, name, pos, what);
    pos += n;
  }
  std::string read(std::size_t n, const std::string& what) {
    std::string s(n, '\0');
    read(s.data(), n, what);
    return s;
  }
  void skipTo(std::uint64_t target, const std::string& what) {
    while (pos < target) {
      const auto step = std::min<std::uint64_t>(target - pos, 1 << 20);
      in.ignore(static_cast<std::streamsize>(step));
      const auto got = static_cast<std::uint64_t>(in.gcount());
      pos += got;
      if (got != step) fail(name, pos, "file ends inside " + what + " (truncated file?)");
    }
  }
};

// A stored value decoded into a cloud array: value = add + scale · stored.
struct Column {
  std::size_t offset;
  ScalarType type;
  unsigned shift, mask;
  double scale, add;
  std::vector<double>* values;
};

template <class T>
void decodeColumn(const char* p, std::size_t stride, std::size_t n, double scale, double add, double* dst) {
  for (std::size_t i = 0; i < n; ++i, p += stride)
    dst[i] = add + scale * static_cast<double>(io::loadLE<T>(p));
}

void decode(const Column& c, const char* records, std::size_t stride, std::size_t n, double* dst) {
  const char* p = records + c.offset;
  using T = ScalarType;
  if (c.mask != 0) {
    for (std::size_t i = 0; i < n; ++i, p += stride)
      dst[i] = (static_cast<unsigned char>(*p) >> c.shift) & c.mask;
    return;
  }
  switch (c.type) {
  case T::Int8: return decodeColumn<std::int8_t>(p, stride, n, c.scale, c.add, dst);
  case T::UInt8: return decodeColumn<std::uint8_t>(p, stride, n, c.scale, c.add, dst);
  case T::Int16: return decodeColumn<std::int16_t>(p, stride, n, c.scale, c.add, dst);
  case T::UInt16: return decodeColumn<std::uint16_t>(p, stride, n, c.scale, c.add, dst);
  case T::Int32: return decodeColumn<std::int32_t>(p, stride, n, c.scale, c.add, dst);
  case T::UInt32: return decodeColumn<std::uint32_t>(p, stride, n, c.scale, c.add, dst);
  case T::Int64: return decodeColumn<std::int64_t>(p, stride, n, c.scale, c.add, dst);
  case T::UInt64: return decodeColumn<std::uint64_t>(p, stride, n, c.scale, c.add, dst);
  case T::Float32: return decodeColumn<float>(p, stride, n, c.scale, c.add, dst);
  case T::Float64: return decodeColumn<double>(p, stride, n, c.scale, c.add, dst);
  }
}

// EPSG code of the top-level AUTHORITY["EPSG","n"] (WKT1) or ID["EPSG",n] (WKT2), else 0. Nested
// authorities name the datum, the units and so on, not the CRS itself.
int wktEpsg(std::string_view wkt) {
  int depth = 0, code = 0;
  bool quoted = false;
  for (std::size_t i = 0; i < wkt.size(); ++i) {
    const char c = wkt[i];
    if (c == '"') quoted = !quoted; // "" inside a string toggles twice
    if (quoted || c == '"') continue;
    if (c == ']' || c == ')') --depth;
    if (c != '[' && c != '(') continue;
    if (depth++ != 1) continue;
    std::size_t k = i;
    while (k > 0 && std::isalpha(static_cast<unsigned char>(wkt[k - 1]))) --k;
    std::string key(wkt.substr(k, i - k));
    std::transform(key.begin(), key.end(), key.begin(), [](unsigned char ch) { return std::toupper(ch); });
    if (key != "AUTHORITY" && key != "ID") continue;
    std::string body(wkt.substr(i + 1, 32));
    std::transform(body.begin(), body.end(), body.begin(), [](unsigned char ch) { return std::toupper(ch); });
    if (body.rfind("\"EPSG\"", 0) != 0) continue;
    std::size_t j = 6;
    while (j < body.size() && (body[j] == ',' || body[j] == ' ' || body[j] == '"')) ++j;
    int value = 0, digits = 0;
    for (; j < body.size() && std::isdigit(static_cast<unsigned char>(body[j])) && digits < 9; ++j, ++digits)
      value = value * 10 + (body[j] - '0');
    if (digits > 0) code = value;
  }
  return code;
}

// What the GeoTIFF keys name: the CRS, and its units where stated.
struct GeoKeys {
  int epsg = 0;       // ProjectedCSTypeGeoKey 3072, else GeographicTypeGeoKey 2048
  CrsUnitCodes units; // ProjLinearUnitsGeoKey 3076, VerticalCSTypeGeoKey 4096, VerticalUnitsGeoKey 4099
};

// GeoTIFF key directory (GeoTIFF 1.0 §2.4): four-short header, then {key, location, count, value};
// location 0 means the value is the code itself. 32767 is "user-defined", not an EPSG code.
GeoKeys geoKeys(std::string_view payload) {
  const std::size_t words = payload.size() / 2;
  const auto word = [&](std::size_t i) { return io::loadLE<std::uint16_t>(payload.data() + 2 * i); };
  GeoKeys out;
  if (words < 4) return out;
  const std::size_t keys = std::min<std::size_t>(word(3), (words - 4) / 4);
  int projected = 0, geographic = 0;
  for (std::size_t k = 0; k < keys; ++k) {
    const std::size_t e = 4 + 4 * k;
    const int value = word(e + 3);
    if (word(e + 1) != 0 || value == 0 || value == 32767) continue;
    switch (word(e)) {
    case 3072: projected = value; break;
    case 2048: geographic = value; break;
    case 3076: out.units.horizontalUnit = value; break;
    case 4096: out.units.verticalCrs = value; break;
    case 4099: out.units.verticalUnit = value; break;
    default: break;
    }
  }
  out.epsg = projected != 0 ? projected : geographic;
  return out;
}

struct ExtraByte {
  std::string name;
  ScalarType stored, type; // on disk; as an attribute (float64 once scaled)
  std::size_t offset;      // from the start of the extra bytes
  double scale, add;
};

// Extra Bytes VLR (§2.5, Table 24): 192-byte descriptors of the bytes after the standard record.
// Simple scalars (data types 1–10) become attributes; parsing stops at a type whose size is unknown.
std::vector<ExtraByte> parseExtraBytes(std::string_view payload, std::size_t extraBytes) {
  using T = ScalarType;
  constexpr std::array<T, 10> types{T::UInt8, T::Int8,   T::UInt16, T::Int16,   T::UInt32,
                                    T::Int32, T::UInt64, T::Int64,  T::Float32, T::Float64};
  std::vector<ExtraByte> out;
  std::size_t offset = 0;
  for (std::size_t d = 0; d + kExtraBytesDescriptor <= payload.size(); d += kExtraBytesDescriptor) {
    const char* p = payload.data() + d;
    const unsigned type = static_cast<unsigned char>(p[2]), options = static_cast<unsigned char>(p[3]);
    if (type > 30) break;
    // Types 11–30 are deprecated 2- and 3-element arrays of types 1–10; type 0 stores `options` bytes.
    const std::size_t base = type == 0 ? 0 : (type - 1) % 10, elements = type == 0 ? 1 : (type + 9) / 10;
    const std::size_t bytes = type == 0 ? options : scalarTypeSize(types[base]) * elements;
    if (offset + bytes > extraBytes) break;
    if (type >= 1 && type <= 10) {
      const bool scaled = options & 0x08, shifted = options & 0x10;
      out.push_back(
          {std::string(p + 4, strnlen(p + 4, 32)), types[base], scaled || shifted ? T::Float64 : types[base],
           offset, scaled ? io::loadLE<double>(p + 112) : 1.0, shifted ? io::loadLE<double>(p + 136) : 0.0});
    }
    offset += bytes;
  }
  return out;
}

// What the VLRs and EVLRs tell.
struct Records {
  std::string wkt;
  int wktEpsg = 0;
  GeoKeys geoKeys;
  std::string extraBytes; // Extra Bytes VLR payload
};

void readRecord(Source& src, Records& records, std::string_view user, std::uint16_t id, std::uint64_t length,
                bool extended) {
  const bool projection = user == "LASF_Projection" && (id == kWktRecord || id == kGeoKeyRecord);
  const bool extraBytes = !extended && user == "LASF_Spec" && id == kExtraBytesRecord;
  if (!projection && !extraBytes) return src.skipTo(src.pos + length, "a VLR");
  std::string payload = src.read(static_cast<std::size_t>(length), "a VLR");
  if (extraBytes) {
    records.extraBytes = std::move(payload);
  } else if (id == kWktRecord) {
    payload.erase(payload.find_last_not_of('\0') + 1);
    records.wktEpsg = wktEpsg(payload);
    records.wkt = std::move(payload);
  } else {
    records.geoKeys = geoKeys(payload);
  }
}

std::string_view recordUser(const char* header) { return {header + 2, strnlen(header + 2, 16)}; }

// ---------------------------------------------------------------------------------------------------
// Writing

// Rounds half away from zero; `v` must lie well inside the int64 range.
std::int64_t roundHalfAway(double v) {
  auto t = static_cast<std::int64_t>(v);
  const double frac = v - static_cast<double>(t);
  if (frac >= 0.5) ++t;
  if (frac <= -0.5) --t;
  return t;
}

std::int64_t clampRound(double v, double lo, double hi) {
  if (std::isnan(v)) return 0;
  return roundHalfAway(std::clamp(v, lo, hi));
}

template <class T>
void encodeColumn(char* p, std::size_t stride, std::size_t n, const double* v, double scale) {
  constexpr double lo = std::numeric_limits<T>::lowest(), hi = std::numeric_limits<T>::max();
  for (std::size_t i = 0; i < n; ++i, p += stride) {
    if constexpr (std::is_floating_point_v<T>)
      io::storeLE(p, static_cast<T>(v[i] * scale));
    else
      io::storeLE(p, static_cast<T>(clampRound(v[i] * scale, lo, hi)));
  }
}

// A record field and the values that fill it; only a missing return field has no values and is
// written as `fill` (1: a single return).
struct Sink {
  Field field;
  const double* values;
  double fill, scale;
};

void encode(const Sink& s, char* records, std::size_t stride, std::size_t first, std::size_t n) {
  char* p = records + s.field.offset;
  const double* v = s.values ? s.values + first : nullptr;
  if (s.field.mask != 0) {
    for (std::size_t i = 0; i < n; ++i, p += stride) {
      const auto bits = static_cast<unsigned>(clampRound(v ? v[i] : s.fill, 0, s.field.mask));
      *p = static_cast<char>(static_cast<unsigned char>(*p) | (bits << s.field.shift));
    }
    return;
  }
  using T = ScalarType;
  switch (s.field.type) {
  case T::Int8: return encodeColumn<std::int8_t>(p, stride, n, v, s.scale);
  case T::UInt8: return encodeColumn<std::uint8_t>(p, stride, n, v, s.scale);
  case T::Int16: return encodeColumn<std::int16_t>(p, stride, n, v, s.scale);
  case T::UInt16: return encodeColumn<std::uint16_t>(p, stride, n, v, s.scale);
  case T::Float64: return encodeColumn<double>(p, stride, n, v, s.scale);
  default: return; // no other type occurs in a standard record
  }
}

std::string vlr(std::uint16_t id, const std::string& payload, const char* description) {
  std::string r(kVlrHeader, '\0');
  std::memcpy(r.data() + 2, "LASF_Projection", 15);
  io::storeLE<std::uint16_t>(r.data() + 18, id);
  io::storeLE<std::uint16_t>(r.data() + 20, static_cast<std::uint16_t>(payload.size()));
  std::memcpy(r.data() + 22, description, std::min<std::size_t>(std::strlen(description), 32));
  return r + payload;
}

// GeoKeyDirectory naming an EPSG code. EPSG keeps geographic 2D CRSs at 4000–4999 (4326, 4258, ...);
// everything else is written as a projected CRS, the usual case for surveys.
std::string geoKeyDirectory(int epsg) {
  if (epsg <= 0 || epsg > 65535)
    throw Error(kStage, {}, {}, "EPSG code " + std::to_string(epsg) + " does not fit a GeoTIFF key");
  const bool geographic = epsg >= 4000 && epsg < 5000;
  const std::uint16_t model = geographic ? 2 : 1, key = geographic ? 2048 : 3072;
  const auto code = static_cast<std::uint16_t>(epsg);
  // Header {directory version 1, revision 1.0, 2 keys}, GTModelTypeGeoKey, then the CRS key.
  const std::array<std::uint16_t, 12> words{1, 1, 0, 2, 1024, 0, 1, model, key, 0, 1, code};
  std::string payload(words.size() * 2, '\0');
  for (std::size_t i = 0; i < words.size(); ++i) io::storeLE(payload.data() + 2 * i, words[i]);
  return payload;
}

// ---------------------------------------------------------------------------------------------------
// Reading, step by step: the public header, the VLRs, the point records, the EVLRs, the CRS.

// The public header block as read and checked (Table 3), with what the later steps take from it.
struct LasHeader {
  std::array<char, hdr::size14> bytes{};
  unsigned minor = 0, format = 0;
  std::uint16_t headerSize = 0, recordLength = 0;
  std::uint32_t pointOffset = 0;
  Eigen::Vector3d scale, offset;             // stored X → world x = offset + scale · X
  std::uint64_t count = 0;                   // point records declared
  std::size_t countPlace = hdr::legacyCount; // the field that declares them
};

// Phone apps (libLAS 1.2) write the header's bounds as zeros. Bounds off the records' (dropped ones
// included, as a writer counts them) by more than half a scale step are not refused, only noted with
// the bounds of the points kept: nothing here reads them, every user computes its own.
void checkHeaderBounds(const LasHeader& lh, const std::array<std::int32_t, 3>& lo,
                       const std::array<std::int32_t, 3>& hi, PointCloud& cloud) {
  const char* h = lh.bytes.data();
  const Eigen::Vector3d &scale = lh.scale, &offset = lh.offset;
  Bounds header, records;
  bool agree = true;
  for (int k = 0; k < 3; ++k) {
    header.max[k] = io::loadLE<double>(h + hdr::max + 16 * k);
    header.min[k] = io::loadLE<double>(h + hdr::max + 16 * k + 8);
    const double a = offset[k] + scale[k] * lo[k], b = offset[k] + scale[k] * hi[k];
    records.min[k] = std::min(a, b);
    records.max[k] = std::max(a, b);
    const double slack = 0.5 * std::abs(scale[k]) * (1 + 1e-9);
    agree = agree && std::abs(header.min[k] - records.min[k]) <= slack &&
            std::abs(header.max[k] - records.max[k]) <= slack;
  }
  if (agree) return;
  const auto range = [](const Bounds& r) {
    return fmt::format("x {:.4f} .. {:.4f}, y {:.4f} .. {:.4f}, z {:.4f} .. {:.4f}", r.min.x(), r.max.x(),
                       r.min.y(), r.max.y(), r.min.z(), r.max.z());
  };
  const Bounds kept = cloud.empty() ? records : bounds(cloud);
  cloud.notes.push_back("header bounds (" + range(header) + ") disagree with the points' (" + range(kept) +
                        "): recomputed from the points");
}

// LAZ's mark and the version (1.0–1.4), from the first 227 bytes every version shares.
void checkVersion(const std::string& name, LasHeader& lh) {
  const auto& h = lh.bytes;
  const auto formatByte = static_cast<unsigned char>(h[hdr::pointFormat]);
  if ((formatByte & 0xC0) != 0) // LASzip marks its compressed point formats with bit 7 (or 6)
    fail(name, hdr::pointFormat,
         "point format byte " + std::to_string(formatByte) +
             " marks LAZ (compressed LAS), which is not read; decompress it first, e.g. "
             "`laszip -i in.laz -o out.las` or `pdal translate in.laz out.las`");
  const unsigned major = static_cast<unsigned char>(h[hdr::versionMajor]);
  const unsigned minor = static_cast<unsigned char>(h[hdr::versionMinor]);
  if (major != 1 || minor > 4)
    fail(name, major != 1 ? hdr::versionMajor : hdr::versionMinor,
         "LAS version " + std::to_string(major) + "." + std::to_string(minor) +
             " is not supported (1.0–1.4 are)");
  lh.minor = minor;
  lh.format = formatByte;
}

// The header's size and the point data's offset, then the rest of a 1.3 or 1.4 header.
void readHeaderLayout(Source& src, LasHeader& lh) {
  const auto& h = lh.bytes;
  const unsigned minor = lh.minor;
  const std::uint64_t minHeader = minor >= 4 ? hdr::size14 : minor == 3 ? hdr::size13 : hdr::size12;
  lh.headerSize = io::loadLE<std::uint16_t>(&h[hdr::headerSize]);
  lh.pointOffset = io::loadLE<std::uint32_t>(&h[hdr::pointOffset]);
  if (lh.headerSize < minHeader)
    fail(src.name, hdr::headerSize,
         "header size " + std::to_string(lh.headerSize) + " is smaller than the " +
             std::to_string(minHeader) + " bytes LAS 1." + std::to_string(minor) + " needs");
  if (lh.pointOffset < lh.headerSize)
    fail(src.name, hdr::pointOffset,
         "offset to point data " + std::to_string(lh.pointOffset) + " lies inside the " +
             std::to_string(lh.headerSize) + "-byte header");
  if (lh.pointOffset > src.size)
    fail(src.name, hdr::pointOffset,
         "offset to point data " + std::to_string(lh.pointOffset) + " lies beyond the end of the file (" +
             std::to_string(src.size) + " bytes)");
  if (minHeader > hdr::size12)
    src.read(lh.bytes.data() + hdr::size12, minHeader - hdr::size12, "the public header");
}

// Point data format (Tables 7–17) and its record length.
void readRecordLayout(const std::string& name, LasHeader& lh) {
  const auto& h = lh.bytes;
  const unsigned format = lh.format;
  if (format > 10)
    fail(name, hdr::pointFormat, "point data format " + std::to_string(format) + " does not exist (0–10)");
  lh.recordLength = io::loadLE<std::uint16_t>(&h[hdr::recordLength]);
  if (lh.recordLength < kRecordSize[format])
    fail(name, hdr::recordLength,
         "point record length " + std::to_string(lh.recordLength) + " is shorter than the " +
             std::to_string(kRecordSize[format]) + " bytes of point format " + std::to_string(format));
}

void readScaleAndOffset(const std::string& name, LasHeader& lh) {
  const auto& h = lh.bytes;
  Eigen::Vector3d &scale = lh.scale, &offset = lh.offset;
  for (int k = 0; k < 3; ++k) {
    const std::string axis(1, static_cast<char>('x' + k));
    scale[k] = io::loadLE<double>(&h[hdr::scale + 8 * k]);
    offset[k] = io::loadLE<double>(&h[hdr::offset + 8 * k]);
    if (!std::isfinite(scale[k]) || scale[k] == 0)
      fail(name, hdr::scale + 8 * k, axis + " scale factor is zero or not finite");
    if (!std::isfinite(offset[k])) fail(name, hdr::offset + 8 * k, axis + " offset is not finite");
    // Every int32 then maps to a coordinate within ±2·kMaxCoordinate.
    if (2147483648.0 * std::abs(scale[k]) > kMaxCoordinate)
      fail(name, hdr::scale + 8 * k,
           axis + " scale factor " + shortNumber(scale[k]) + " is absurd: int32 coordinates would reach " +
               shortNumber(2147483648.0 * std::abs(scale[k])) + ", beyond ±" + shortNumber(kMaxCoordinate));
    if (std::abs(offset[k]) > kMaxCoordinate)
      fail(name, hdr::offset + 8 * k,
           axis + " offset " + shortNumber(offset[k]) + " is absurd: beyond ±" + shortNumber(kMaxCoordinate));
  }
}

LasHeader readPublicHeader(Source& src) {
  LasHeader lh;
  auto& h = lh.bytes;
  src.in.read(h.data(), static_cast<std::streamsize>(std::min<std::uint64_t>(src.size, hdr::size12)));
  src.pos = static_cast<std::uint64_t>(src.in.gcount());
  if (src.pos < 4 || std::memcmp(h.data(), "LASF", 4) != 0)
    fail(src.name, 0, "not a LAS file (no \"LASF\" signature)");
  if (src.pos < hdr::size12) fail(src.name, src.pos, "file ends inside the public header (truncated file?)");
  checkVersion(src.name, lh);
  readHeaderLayout(src, lh);
  readRecordLayout(src.name, lh);
  readScaleAndOffset(src.name, lh);
  // 1.4 declares the count in 64 bits; a zero there leaves the legacy count.
  lh.count = io::loadLE<std::uint32_t>(&h[hdr::legacyCount]);
  if (lh.minor >= 4 && io::loadLE<std::uint64_t>(&h[hdr::count]) != 0) {
    lh.count = io::loadLE<std::uint64_t>(&h[hdr::count]);
    lh.countPlace = hdr::count;
  }
  return lh;
}

// The VLRs between the header and the point data (§2.5).
Records readVlrs(Source& src, const LasHeader& lh) {
  const std::uint32_t pointOffset = lh.pointOffset;
  src.skipTo(lh.headerSize, "the public header");
  const auto vlrCount = io::loadLE<std::uint32_t>(&lh.bytes[hdr::vlrCount]);
  if (vlrCount > (pointOffset - lh.headerSize) / kVlrHeader)
    fail(src.name, hdr::vlrCount,
         std::to_string(vlrCount) + " VLRs cannot fit between the header and the point data at byte " +
             std::to_string(pointOffset));
  Records records;
  for (std::uint32_t k = 0; k < vlrCount; ++k) {
    const std::uint64_t start = src.pos;
    const auto pastPoints = [&] {
      fail(src.name, start,
           "VLR " + std::to_string(k + 1) + " of " + std::to_string(vlrCount) +
               " runs past the offset to point data " + std::to_string(pointOffset));
    };
    if (start + kVlrHeader > pointOffset) pastPoints();
    std::array<char, kVlrHeader> v{};
    src.read(v.data(), v.size(), "a VLR header");
    const auto length = io::loadLE<std::uint16_t>(&v[20]);
    if (start + kVlrHeader + length > pointOffset) pastPoints();
    readRecord(src, records, recordUser(v.data()), io::loadLE<std::uint16_t>(&v[18]), length, false);
  }
  return records;
}

// Columns: x, y, z, then the format's fields, then described extra bytes; the cloud gets an attribute
// for each column past z.
std::vector<Column> planColumns(const LasHeader& lh, const Records& records, PointCloud& cloud,
                                bool attributes) {
  const unsigned format = lh.format;
  cloud.coordinateType = ScalarType::Int32;
  std::vector<Column> columns;
  for (int k = 0; k < 3; ++k)
    columns.push_back({std::size_t(4 * k), ScalarType::Int32, 0, 0, lh.scale[k], 0, nullptr});
  for (const Field& f : recordFields(format)) {
    if (!attributes) break;
    cloud.attributes.push_back({f.name, f.type, {}});
    columns.push_back({f.offset, f.type, f.shift, f.mask, 1, 0, nullptr});
  }
  for (auto& e : parseExtraBytes(records.extraBytes, lh.recordLength - kRecordSize[format])) {
    if (!attributes) break;
    if (e.name.empty() || e.name == "x" || e.name == "y" || e.name == "z" || cloud.attribute(e.name))
      continue;
    cloud.attributes.push_back({e.name, e.type, {}});
    columns.push_back({kRecordSize[format] + e.offset, e.stored, 0, 0, e.scale, e.add, nullptr});
  }
  columns[0].values = &cloud.x;
  columns[1].values = &cloud.y;
  columns[2].values = &cloud.z;
  for (std::size_t a = 0; a < cloud.attributes.size(); ++a)
    columns[3 + a].values = &cloud.attributes[a].values;
  return columns;
}

std::int32_t storedAxis(const char* record, int k) { return io::loadLE<std::int32_t>(record + 4 * k); }

// The point records, read a block at a time: each block's stored bounds taken, its (0, 0, 0) records
// dropped (or refused), and the rest decoded into the columns past the points kept.
class PointRecords {
public:
  PointRecords(Source& src, const LasHeader& lh, std::vector<Column>& columns, PointCloud& cloud,
               const ReadOptions& options)
      : src_(src), lh_(lh), columns_(columns), cloud_(cloud), options_(options), at_(columns.size()) {
    lo.fill(std::numeric_limits<std::int32_t>::max());
    hi.fill(std::numeric_limits<std::int32_t>::min());
    // The stored integers that encode world 0 on each axis (within half a scale step), where one
    // does: a depth camera's (0, 0, 0) "no return" written through scale and offset.
    for (int k = 0; k < 3; ++k) {
      const double q = std::round(-lh.offset[k] / lh.scale[k]);
      const bool encodes = std::abs(q) <= 2147483647.0 &&
                           std::abs(lh.offset[k] + lh.scale[k] * q) <= 0.5 * std::abs(lh.scale[k]);
      zero_[k] = encodes ? static_cast<std::int64_t>(q) : std::numeric_limits<std::int64_t>::max();
    }
  }

  void read() {
    const std::uint64_t count = lh_.count;
    const std::size_t recordLength = lh_.recordLength;
    // Refuse counts the bytes or the memory cannot back before allocating anything.
    io::checkRecordCount(count, recordLength, src_.size - lh_.pointOffset, sizeof(double) * columns_.size(),
                         kStage, src_.name, lh_.countPlace);
    src_.skipTo(lh_.pointOffset, "the VLRs");
    const std::size_t perBlock = std::max<std::size_t>(1, (std::size_t{1} << 20) / recordLength);
    std::vector<char> block(static_cast<std::size_t>(std::min<std::uint64_t>(count, perBlock)) *
                            recordLength);
    if (!options_.window) // a window's points are not known ahead: the arrays grow block by block
      for (auto& c : columns_) io::reserveForBulkFill(*c.values, static_cast<std::size_t>(count));
    const std::string what = "the point data (" + std::to_string(count) + " points declared)";
    for (std::size_t done = 0; done < count;) {
      const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(perBlock, count - done));
      src_.read(block.data(), n * recordLength, what);
      scan(block.data(), done, n);
      if (done == 0) placeOrigin(block.data(), n); // of the file's first point, window or none
      // A window drops most of a block: its records are moved together before they are decoded.
      decodeBlock(block.data(), options_.window ? keepUndropped(block.data(), n) : n);
      done += n;
    }
  }

  std::array<std::int32_t, 3> lo{}, hi{}; // of every record, for the header bounds

private:
  // The records not in drop_ moved to the block's front, in order; drop_ emptied. Their number.
  std::size_t keepUndropped(char* block, std::size_t n) {
    const std::size_t recordLength = lh_.recordLength;
    std::size_t kept = 0, d = 0;
    for (std::size_t j = 0; j < n; ++j) {
      if (d < drop_.size() && drop_[d] == j) {
        ++d;
        continue;
      }
      if (kept != j) std::memmove(block + kept * recordLength, block + j * recordLength, recordLength);
      ++kept;
    }
    drop_.clear();
    return kept;
  }

  bool inWindow(const char* r) const {
    const double wx = lh_.offset[0] + lh_.scale[0] * storedAxis(r, 0);
    const double wy = lh_.offset[1] + lh_.scale[1] * storedAxis(r, 1);
    const Eigen::AlignedBox2d& w = *options_.window;
    return wx >= w.min().x() && wx < w.max().x() && wy >= w.min().y() && wy < w.max().y();
  }

  bool isZero(const char* r) const {
    return storedAxis(r, 0) == zero_[0] && storedAxis(r, 1) == zero_[1] && storedAxis(r, 2) == zero_[2];
  }

  // Bounds, and the records at (0, 0, 0) into drop_.
  void scan(const char* block, std::size_t done, std::size_t n) {
    const std::size_t recordLength = lh_.recordLength;
    drop_.clear();
    for (std::size_t j = 0; j < n; ++j) {
      const char* r = block + j * recordLength;
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], storedAxis(r, k));
        hi[k] = std::max(hi[k], storedAxis(r, k));
      }
      if (options_.window && !inWindow(r)) {
        drop_.push_back(j);
        continue;
      }
      if (!isZero(r)) continue;
      const std::uint64_t index = done + j;
      if (options_.strict)
        fail(src_.name, lh_.pointOffset + index * recordLength,
             io::invalidMessage("point " + std::to_string(index) + " of " + std::to_string(lh_.count),
                                io::Invalid::Zero));
      Eigen::Vector3d w;
      for (int k = 0; k < 3; ++k) w[k] = lh_.offset[k] + lh_.scale[k] * storedAxis(r, k);
      io::recordDropped(cloud_.dropped, index, w, io::Invalid::Zero);
      drop_.push_back(j);
    }
  }

  // Local coordinates keep precision as (offset − origin) + X·scale, around the first valid point.
  void placeOrigin(const char* block, std::size_t n) {
    const std::size_t recordLength = lh_.recordLength;
    std::size_t j = 0;
    while (j + 1 < n && isZero(block + j * recordLength)) ++j;
    Eigen::Vector3d first;
    for (int k = 0; k < 3; ++k)
      first[k] = lh_.offset[k] + lh_.scale[k] * storedAxis(block + j * recordLength, k);
    cloud_.origin = suggestedOrigin(first);
    for (int k = 0; k < 3; ++k) columns_[k].add = lh_.offset[k] - cloud_.origin[k];
  }

  // Growing each array by one block just before filling it keeps the zero-fill in cache.
  void decodeBlock(const char* block, std::size_t n) {
    for (std::size_t c = 0; c < columns_.size(); ++c) {
      columns_[c].values->resize(kept_ + n);
      at_[c] = columns_[c].values->data() + kept_;
      decode(columns_[c], block, lh_.recordLength, n, at_[c]);
    }
    kept_ += io::removeEntries(at_, n, drop_);
    if (!drop_.empty())
      for (const Column& c : columns_) c.values->resize(kept_);
  }

  Source& src_;
  const LasHeader& lh_;
  std::vector<Column>& columns_;
  PointCloud& cloud_;
  const ReadOptions& options_;
  std::array<std::int64_t, 3> zero_{};
  std::vector<double*> at_;
  std::vector<std::size_t> drop_;
  std::size_t kept_ = 0;
};

// EVLRs (1.4) follow the point data.
void readEvlrs(Source& src, const LasHeader& lh, Records& records) {
  const std::uint64_t size = src.size;
  const auto evlrCount = lh.minor >= 4 ? io::loadLE<std::uint32_t>(&lh.bytes[hdr::evlrCount]) : 0;
  const auto evlrStart = io::loadLE<std::uint64_t>(&lh.bytes[hdr::evlrStart]);
  if (evlrCount > 0) {
    if (evlrStart < src.pos || evlrStart > size)
      fail(src.name, hdr::evlrStart,
           "start of the first EVLR " + std::to_string(evlrStart) +
               " lies inside the header or point data or beyond the end of the file");
    if (evlrCount > (size - evlrStart) / kEvlrHeader)
      fail(src.name, hdr::evlrCount,
           std::to_string(evlrCount) + " EVLRs cannot fit between byte " + std::to_string(evlrStart) +
               " and the end of the file");
    src.skipTo(evlrStart, "the data before the EVLRs");
  }
  for (std::uint32_t k = 0; k < evlrCount; ++k) {
    const std::uint64_t start = src.pos;
    std::array<char, kEvlrHeader> v{};
    src.read(v.data(), v.size(), "an EVLR header");
    const auto length = io::loadLE<std::uint64_t>(&v[20]);
    if (length > size - src.pos)
      fail(src.name, start,
           "EVLR " + std::to_string(k + 1) + " of " + std::to_string(evlrCount) +
               " runs past the end of the file");
    readRecord(src, records, recordUser(v.data()), io::loadLE<std::uint16_t>(&v[18]), length, true);
  }
}

void setCrs(const LasHeader& lh, const Records& records, PointCloud& cloud) {
  cloud.crs.wkt = records.wkt;
  // 1.4 sets the WKT bit when the WKT is the authoritative description.
  const bool wktFirst =
      lh.minor >= 4 && (io::loadLE<std::uint16_t>(&lh.bytes[hdr::globalEncoding]) & kWktEncodingBit);
  const int preferred = wktFirst ? records.wktEpsg : records.geoKeys.epsg;
  const int other = wktFirst ? records.geoKeys.epsg : records.wktEpsg;
  cloud.crs.epsg = preferred != 0 ? preferred : other;
  // The keys' units count where the keys are the CRS (before 1.4, or without the WKT bit).
  if (!setCrsUnits(cloud.crs, wktFirst ? CrsUnitCodes{} : records.geoKeys.units) && cloud.crs.known())
    cloud.notes.push_back("GDAL cannot read the CRS: its units are taken as metres");
}

} // namespace

PointCloud readLas(std::istream& in, const std::string& name, std::uint64_t size,
                   const ReadOptions& options) {
  Source src{in, name, size};
  const LasHeader header = readPublicHeader(src);
  Records records = readVlrs(src, header);
  PointCloud cloud;
  std::vector<Column> columns = planColumns(header, records, cloud, options.attributes);
  PointRecords points(src, header, columns, cloud, options);
  points.read();
  if (header.count > 0) checkHeaderBounds(header, points.lo, points.hi, cloud);
  readEvlrs(src, header, records);
  setCrs(header, records, cloud);
  return cloud;
}

namespace {

// ---------------------------------------------------------------------------------------------------
// Writing, step by step: the origin, the options, the stored bounds, the fields, the CRS, the header,
// the point records.

// The offset is the origin. A cloud holding large coordinates around a far origin (UTM values pushed
// into a zero-origin cloud) is written around the origin a reader would have chosen: that origin, or
// none when the cloud's own will do.
std::optional<Eigen::Vector3d> originNearPoints(const PointCloud& cloud, const LasWriteOptions& options) {
  if (cloud.empty() || !(options.scale > 0) || !cloud.origin.allFinite()) return std::nullopt;
  const Eigen::Vector3d chosen = suggestedOrigin(cloud.world(0));
  const Bounds b = bounds(cloud);
  const double reach =
      std::max((b.min - cloud.origin).cwiseAbs().maxCoeff(), (b.max - cloud.origin).cwiseAbs().maxCoeff());
  if (chosen != cloud.origin && std::isfinite(reach) && reach / options.scale > 2e9) return chosen;
  return std::nullopt;
}

void checkWritable(const PointCloud& cloud, const LasWriteOptions& options) {
  const int minor = options.minorVersion, format = options.pointFormat;
  if (minor != 2 && minor != 4)
    throw Error(kStage, {}, {}, "LAS 1." + std::to_string(minor) + " is not written (minorVersion 2 or 4)");
  if (format < 0 || format > (minor == 2 ? 3 : 10))
    throw Error(kStage, {}, {},
                "point format " + std::to_string(format) + " does not exist in LAS 1." +
                    std::to_string(minor));
  if (format == 4 || format == 5 || format == 9 || format == 10)
    throw Error(kStage, {}, {},
                "writing point format " + std::to_string(format) + " (waveform packets) is unsupported");
  if (!std::isfinite(options.scale) || !(options.scale > 0))
    throw Error(kStage, {}, {}, "scale must be positive and finite");
  if (!cloud.origin.allFinite()) throw Error(kStage, {}, {}, "cloud origin is not finite");
  cloud.validate();
  const std::size_t n = cloud.size();
  if (minor == 2 && n > std::numeric_limits<std::uint32_t>::max())
    throw Error(kStage, {}, {}, std::to_string(n) + " points need LAS 1.4 (minorVersion 4)");
}

// What the header states of the points and the VLRs that follow it.
struct WrittenHeader {
  std::size_t points = 0;
  std::array<std::int64_t, 3> lo{}, hi{}; // stored integers' bounds (0 for no point)
  std::array<std::uint64_t, 16> byReturn{};
  std::string vlrs;
  std::uint16_t encoding = 0; // global encoding
};

// Offset = origin, so X = round(local / scale). A first pass checks the range and finds the bounds.
void findStoredBounds(const PointCloud& cloud, double scale, WrittenHeader& w) {
  const std::array<const std::vector<double>*, 3> local{&cloud.x, &cloud.y, &cloud.z};
  const std::size_t n = cloud.size();
  constexpr double int32Lo = -2147483648.5, int32Hi = 2147483647.5;
  for (int k = 0; k < 3; ++k) {
    w.lo[k] = std::numeric_limits<std::int64_t>::max();
    w.hi[k] = std::numeric_limits<std::int64_t>::min();
    for (std::size_t i = 0; i < n; ++i) {
      const double q = (*local[k])[i] / scale;
      if (!(q > int32Lo && q < int32Hi))
        throw Error(kStage, {}, "point " + std::to_string(i),
                    std::string(1, static_cast<char>('x' + k)) + " = " + std::to_string(cloud.world(i)[k]) +
                        " m does not fit a 32-bit integer at scale " + std::to_string(scale) +
                        " around offset " + std::to_string(cloud.origin[k]));
      const std::int64_t X = roundHalfAway(q);
      w.lo[k] = std::min(w.lo[k], X);
      w.hi[k] = std::max(w.hi[k], X);
    }
    if (n == 0) w.lo[k] = w.hi[k] = 0;
  }
}

// The format's fields the cloud's attributes fill, and the points counted by return number.
std::vector<Sink> planSinks(const PointCloud& cloud, int format, WrittenHeader& w) {
  std::vector<Sink> sinks;
  for (const Field& f : recordFields(static_cast<unsigned>(format))) {
    const Attribute* a = cloud.attribute(f.name);
    const bool returns =
        f.name == std::string_view("return_number") || f.name == std::string_view("number_of_returns");
    // Scan angle: an int16 attribute holds 0.006° steps (formats 6–10), any other whole degrees (0–5).
    double scale = 1;
    if (a && f.name == std::string_view("scan_angle")) {
      const bool steps = a->type == ScalarType::Int16, wantSteps = f.type == ScalarType::Int16;
      scale = steps == wantSteps ? 1 : wantSteps ? 1 / kScanAngleStep : kScanAngleStep;
    }
    if (a || returns) sinks.push_back({f, a ? a->values.data() : nullptr, returns ? 1.0 : 0.0, scale});
    if (f.name != std::string_view("return_number")) continue;
    if (!a)
      w.byReturn[1] = w.points;
    else
      for (double v : a->values) ++w.byReturn[static_cast<std::size_t>(clampRound(v, 0, f.mask))];
  }
  return sinks;
}

// The CRS as one VLR: the WKT when the cloud has one (flagged in 1.4's global encoding), else the
// GeoTIFF keys of its EPSG code.
void describeCrs(const PointCloud& cloud, bool extended, WrittenHeader& w) {
  if (!cloud.crs.wkt.empty()) {
    if (cloud.crs.wkt.size() + 1 > 65535) throw Error(kStage, {}, {}, "CRS WKT is too long for a VLR");
    w.vlrs = vlr(kWktRecord, cloud.crs.wkt + '\0', "OGC coordinate system WKT");
    w.encoding = extended ? kWktEncodingBit : 0;
  } else if (cloud.crs.epsg != 0) {
    w.vlrs = vlr(kGeoKeyRecord, geoKeyDirectory(cloud.crs.epsg), "GeoTIFF GeoKeyDirectoryTag");
  }
}

std::array<char, hdr::size14> publicHeader(const PointCloud& cloud, const LasWriteOptions& options,
                                           const WrittenHeader& w) {
  const int minor = options.minorVersion, format = options.pointFormat;
  const bool extended = minor >= 4;
  const std::size_t n = w.points;
  std::array<char, hdr::size14> h{};
  const std::size_t headerSize = extended ? hdr::size14 : hdr::size12;
  std::memcpy(h.data(), "LASF", 4);
  io::storeLE(&h[hdr::globalEncoding], w.encoding);
  h[hdr::versionMajor] = 1;
  h[hdr::versionMinor] = static_cast<char>(minor);
  if (options.systemIdentifier.size() > 32 || options.generatingSoftware.size() > 32)
    throw Error(kStage, {}, {}, "system identifier and generating software are at most 32 characters");
  std::memcpy(&h[hdr::systemId], options.systemIdentifier.data(), options.systemIdentifier.size());
  // Creation day and year stay 0 so output is reproducible.
  std::memcpy(&h[hdr::software], options.generatingSoftware.data(), options.generatingSoftware.size());
  io::storeLE(&h[hdr::headerSize], static_cast<std::uint16_t>(headerSize));
  io::storeLE(&h[hdr::pointOffset], static_cast<std::uint32_t>(headerSize + w.vlrs.size()));
  io::storeLE(&h[hdr::vlrCount], std::uint32_t{w.vlrs.empty() ? 0u : 1u});
  h[hdr::pointFormat] = static_cast<char>(format);
  const std::size_t recordLength = kRecordSize[static_cast<std::size_t>(format)];
  io::storeLE(&h[hdr::recordLength], static_cast<std::uint16_t>(recordLength));
  // 1.4 keeps the legacy counts zero for formats 6–10 and for counts beyond 32 bits (§2.4).
  if (!extended || (format < 6 && n <= std::numeric_limits<std::uint32_t>::max())) {
    io::storeLE(&h[hdr::legacyCount], static_cast<std::uint32_t>(n));
    for (int r = 0; r < 5; ++r)
      io::storeLE(&h[hdr::legacyByReturn + 4 * r], static_cast<std::uint32_t>(w.byReturn[r + 1]));
  }
  for (int k = 0; k < 3; ++k) {
    io::storeLE(&h[hdr::scale + 8 * k], options.scale);
    io::storeLE(&h[hdr::offset + 8 * k], cloud.origin[k]);
    if (options.zeroBounds) continue;
    io::storeLE(&h[hdr::max + 16 * k], cloud.origin[k] + static_cast<double>(w.hi[k]) * options.scale);
    io::storeLE(&h[hdr::max + 16 * k + 8], cloud.origin[k] + static_cast<double>(w.lo[k]) * options.scale);
  }
  if (extended) {
    io::storeLE(&h[hdr::count], static_cast<std::uint64_t>(n));
    for (int r = 0; r < 15; ++r) io::storeLE(&h[hdr::byReturn + 8 * r], w.byReturn[r + 1]);
  }
  return h;
}

// The point records, a block of about 1 MiB at a time; stops at the stream's first failure.
void writeRecords(const PointCloud& cloud, const std::vector<Sink>& sinks, std::size_t recordLength,
                  double scale, std::ostream& out) {
  const std::array<const std::vector<double>*, 3> local{&cloud.x, &cloud.y, &cloud.z};
  const std::size_t n = cloud.size();
  const std::size_t perBlock = std::max<std::size_t>(1, (std::size_t{1} << 20) / recordLength);
  std::vector<char> block(std::min(n, perBlock) * recordLength);
  for (std::size_t done = 0; done < n && out; done += perBlock) {
    const std::size_t m = std::min(perBlock, n - done);
    std::fill(block.begin(), block.end(), '\0');
    for (int k = 0; k < 3; ++k) {
      char* p = block.data() + 4 * k;
      const double* v = local[k]->data() + done;
      for (std::size_t i = 0; i < m; ++i, p += recordLength)
        io::storeLE(p, static_cast<std::int32_t>(roundHalfAway(v[i] / scale)));
    }
    for (const Sink& s : sinks) encode(s, block.data(), recordLength, done, m);
    out.write(block.data(), static_cast<std::streamsize>(m * recordLength));
  }
}

} // namespace

void writeLas(const PointCloud& cloud, std::ostream& out, const LasWriteOptions& options) {
  if (const auto origin = originNearPoints(cloud, options)) {
    PointCloud shifted = cloud;
    shifted.setOrigin(*origin);
    return writeLas(shifted, out, options);
  }
  checkWritable(cloud, options);
  const bool extended = options.minorVersion >= 4;
  WrittenHeader w;
  w.points = cloud.size();
  findStoredBounds(cloud, options.scale, w);
  const std::vector<Sink> sinks = planSinks(cloud, options.pointFormat, w);
  describeCrs(cloud, extended, w);
  const std::array<char, hdr::size14> h = publicHeader(cloud, options, w);
  const std::size_t headerSize = extended ? hdr::size14 : hdr::size12;
  out.write(h.data(), static_cast<std::streamsize>(headerSize));
  out.write(w.vlrs.data(), static_cast<std::streamsize>(w.vlrs.size()));
  writeRecords(cloud, sinks, kRecordSize[static_cast<std::size_t>(options.pointFormat)], options.scale, out);
  if (!out) throw Error(kStage, {}, {}, "write failed (disk full?)");
}

void writeLas(const PointCloud& cloud, const std::filesystem::path& file, const LasWriteOptions& options) {
  try {
    writeAtomically(file, [&](std::ostream& out) { writeLas(cloud, out, options); });
  } catch (const Error& e) {
    if (!e.file().empty()) throw;
    throw Error(e.stage(), file.string(), e.place(), e.message());
  }
}

} // namespace pave
