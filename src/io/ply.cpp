// PLY (Stanford polygon file format) reader and writer.
//
// The reader keeps every scalar vertex property and skips everything else: list properties, other
// elements before the vertices (parsed only to find where the vertices start) and whatever follows
// them (never read). Binary vertex data are read in blocks of whole records and decoded one property
// column at a time, so the type switch runs once per block instead of once per value.
#include "pave/io.hpp"

#include "detail.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstring>
#include <istream>
#include <limits>
#include <memory>
#include <optional>
#include <ostream>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace pave {

namespace {

// No real scanner header comes near these; past them a header is corrupt or hostile.
constexpr std::uint64_t kMaxHeaderBytes = 1 << 20;
constexpr std::uint64_t kMaxHeaderLines = 10000;
constexpr std::size_t kMaxProperties = 1024; // per element
constexpr std::size_t kBlockBytes = 1 << 20; // binary read and write block

using io::asDeclared;
using io::isBlank;
using io::nextNumber;
using io::quote;
using io::Token;
using io::tokenAt;
using io::words;

enum class Encoding { Ascii, BinaryLittle, BinaryBig };

struct Property {
  std::string name;
  ScalarType type = ScalarType::Float32; // of the items, for a list
  bool list = false;
  ScalarType countType = ScalarType::UInt8; // lists only
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::uint64_t line = 0; // header line that declares it
  std::vector<Property> properties;

  bool fixedSize() const {
    return std::none_of(properties.begin(), properties.end(), [](const Property& p) { return p.list; });
  }
  // Bytes of the smallest binary record: every list empty.
  std::uint64_t minRecordBytes() const {
    std::uint64_t n = 0;
    for (const auto& p : properties) n += scalarTypeSize(p.list ? p.countType : p.type);
    return n;
  }
};

struct Header {
  Encoding encoding = Encoding::Ascii;
  std::vector<Element> elements;
  std::uint64_t bytes = 0; // through the end_header line
  std::uint64_t lines = 0; // the end_header line's number
};

[[noreturn]] void fail(const std::string& name, std::string place, std::string message) {
  throw Error("ply", name, std::move(place), std::move(message));
}

constexpr std::pair<std::string_view, ScalarType> kTypeNames[] = {
    {"char", ScalarType::Int8},      {"int8", ScalarType::Int8},       {"uchar", ScalarType::UInt8},
    {"uint8", ScalarType::UInt8},    {"short", ScalarType::Int16},     {"int16", ScalarType::Int16},
    {"ushort", ScalarType::UInt16},  {"uint16", ScalarType::UInt16},   {"int", ScalarType::Int32},
    {"int32", ScalarType::Int32},    {"uint", ScalarType::UInt32},     {"uint32", ScalarType::UInt32},
    {"float", ScalarType::Float32},  {"float32", ScalarType::Float32}, {"double", ScalarType::Float64},
    {"float64", ScalarType::Float64}};

std::optional<ScalarType> parseType(std::string_view word) {
  for (const auto& [n, t] : kTypeNames)
    if (n == word) return t;
  return std::nullopt;
}

// The original PLY spellings, which every reader knows. PLY has no 64-bit integers: those go as double.
std::string_view plyTypeName(ScalarType t) {
  switch (t) {
  case ScalarType::Int8: return "char";
  case ScalarType::UInt8: return "uchar";
  case ScalarType::Int16: return "short";
  case ScalarType::UInt16: return "ushort";
  case ScalarType::Int32: return "int";
  case ScalarType::UInt32: return "uint";
  case ScalarType::Float32: return "float";
  case ScalarType::Int64:
  case ScalarType::UInt64:
  case ScalarType::Float64: return "double";
  }
  return "double";
}

ScalarType plyWriteType(ScalarType t) {
  return t == ScalarType::Int64 || t == ScalarType::UInt64 ? ScalarType::Float64 : t;
}

// A name the header can carry and every reader can split: no blanks, no control bytes.
bool isPlyName(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(),
                                   [](char c) { return static_cast<unsigned char>(c) > 32 && c != 127; });
}

std::uint64_t parseCount(std::string_view word, const std::string& name, const std::string& place) {
  if (!word.empty() && word[0] == '-') fail(name, place, "element count " + quote(word) + " is negative");
  std::uint64_t n = 0;
  const auto [end, ec] = std::from_chars(word.data(), word.data() + word.size(), n);
  if (ec == std::errc::result_out_of_range)
    fail(name, place, "element count " + quote(word) + " is absurdly large");
  if (ec != std::errc() || end != word.data() + word.size())
    fail(name, place, "element count " + quote(word) + " is not a whole number");
  return n;
}

Property parseProperty(const std::vector<std::string_view>& w, const std::string& name,
                       const std::string& place) {
  const auto typeOf = [&](std::string_view word) {
    const auto t = parseType(word);
    if (!t) fail(name, place, "unknown property type " + quote(word));
    return *t;
  };
  Property p;
  if (w.size() == 5 && w[1] == "list") {
    p.list = true;
    p.countType = typeOf(w[2]);
    p.type = typeOf(w[3]);
    p.name = w[4];
    if (!isIntegral(p.countType))
      fail(name, place, "list count type " + quote(w[2]) + " is not an integer type");
  } else if (w.size() == 3) {
    p.type = typeOf(w[1]);
    p.name = w[2];
  } else {
    fail(name, place,
         "property line must read 'property <type> <name>' or 'property list <count type> <type> <name>'");
  }
  if (!isPlyName(p.name))
    fail(name, place, "property name " + quote(p.name) + " contains a control character");
  return p;
}

Header readHeader(std::istream& in, const std::string& name, std::uint64_t size) {
  Header h;
  io::HeaderLines lines(in);
  const std::uint64_t cap = std::min(size, kMaxHeaderBytes);
  if (!lines.next(std::min<std::uint64_t>(cap, 16)) ||
      words(lines.line()) != std::vector<std::string_view>{"ply"})
    fail(name, io::linePlace(1), "not a PLY file: the first line is not 'ply'");

  bool haveFormat = false;
  for (;;) {
    if (!lines.next(cap)) {
      if (lines.bytes() >= kMaxHeaderBytes)
        fail(name, io::linePlace(lines.lines() + 1), "header is longer than 1 MiB");
      fail(name, io::linePlace(lines.lines() + 1), "file ends before end_header");
    }
    const std::string place = io::linePlace(lines.lines());
    if (lines.lines() > kMaxHeaderLines) fail(name, place, "header has more than 10000 lines");
    const auto w = words(lines.line());
    if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") break;
    if (w[0] == "format") {
      if (haveFormat) fail(name, place, "second format line");
      if (w.size() != 3) fail(name, place, "format line must read 'format <encoding> 1.0'");
      if (w[1] == "ascii")
        h.encoding = Encoding::Ascii;
      else if (w[1] == "binary_little_endian")
        h.encoding = Encoding::BinaryLittle;
      else if (w[1] == "binary_big_endian")
        h.encoding = Encoding::BinaryBig;
      else
        fail(name, place,
             "unknown format " + quote(w[1]) +
                 " (expected ascii, binary_little_endian or binary_big_endian)");
      haveFormat = true;
    } else if (w[0] == "element") {
      if (!haveFormat) fail(name, place, "element before the format line");
      if (w.size() != 3) fail(name, place, "element line must read 'element <name> <count>'");
      if (!isPlyName(w[1]))
        fail(name, place, "element name " + quote(w[1]) + " contains a control character");
      h.elements.push_back({std::string(w[1]), parseCount(w[2], name, place), lines.lines(), {}});
    } else if (w[0] == "property") {
      if (h.elements.empty()) fail(name, place, "property before any element");
      Element& e = h.elements.back();
      if (e.properties.size() >= kMaxProperties) fail(name, place, "element has more than 1024 properties");
      Property p = parseProperty(w, name, place);
      for (const auto& q : e.properties)
        if (q.name == p.name)
          fail(name, place, "element " + e.name + " has two properties named " + quote(p.name));
      e.properties.push_back(std::move(p));
    } else {
      fail(name, place, "unknown header line starting with " + quote(w[0]));
    }
  }
  if (!haveFormat) fail(name, io::linePlace(lines.lines()), "header has no format line");
  h.bytes = lines.bytes();
  h.lines = lines.lines();
  return h;
}

// Where each vertex property goes: slot 0..2 the coordinates, 3 + j attribute j, -1 nowhere (lists).
struct VertexLayout {
  std::vector<int> slot;                   // per property
  std::array<std::size_t, 3> axisProperty; // property index of x, y, z
  std::array<ScalarType, 3> axisType;
};

VertexLayout planVertices(const Element& v, PointCloud& cloud, const std::string& name, bool attributes) {
  VertexLayout lay;
  std::array<bool, 3> seen{};
  for (std::size_t k = 0; k < v.properties.size(); ++k) {
    const Property& p = v.properties[k];
    const int axis = p.name == "x" ? 0 : p.name == "y" ? 1 : p.name == "z" ? 2 : -1;
    if (axis >= 0) {
      if (p.list)
        fail(name, io::linePlace(v.line), "vertex property " + p.name + " is a list, not a coordinate");
      seen[axis] = true;
      lay.axisProperty[axis] = k;
      lay.axisType[axis] = p.type;
      lay.slot.push_back(axis);
    } else if (p.list || !attributes) {
      lay.slot.push_back(-1);
    } else {
      lay.slot.push_back(3 + static_cast<int>(cloud.attributes.size()));
      cloud.attributes.push_back({p.name, p.type, {}});
    }
  }
  for (int a = 0; a < 3; ++a)
    if (!seen[a])
      fail(name, io::linePlace(v.line), std::string("element vertex has no '") + "xyz"[a] + "' property");
  cloud.coordinateType = io::coordinateTypeOf(lay.axisType);
  return lay;
}

void resizeCloud(PointCloud& cloud, std::uint64_t n) {
  const auto size = static_cast<std::size_t>(n);
  for (auto* v : {&cloud.x, &cloud.y, &cloud.z}) io::resizeForBulkFill(*v, size);
  for (auto& a : cloud.attributes) io::resizeForBulkFill(a.values, size);
}

// The arrays that the slots of a VertexLayout fill, once the cloud has its size.
std::vector<double*> slotArrays(PointCloud& cloud) {
  std::vector<double*> out{cloud.x.data(), cloud.y.data(), cloud.z.data()};
  for (auto& a : cloud.attributes) out.push_back(a.values.data());
  return out;
}

std::string vertexName(std::uint64_t index, std::uint64_t count) {
  return "vertex " + std::to_string(index) + " of " + std::to_string(count);
}

// One decoded record (values[k] per property) becomes point `kept` of the cloud, which then counts
// it, or is recorded as dropped when its coordinates are invalid (refused at place() when strict).
template <class Place>
void keepOrDrop(const std::vector<double>& values, const VertexLayout& lay,
                const std::vector<double*>& arrays, std::uint64_t index, std::uint64_t count,
                std::uint64_t& kept, PointCloud& cloud, const ReadOptions& options, const std::string& name,
                const Place& place) {
  const Eigen::Vector3d world(values[lay.axisProperty[0]], values[lay.axisProperty[1]],
                              values[lay.axisProperty[2]]);
  if (const io::Invalid kind = io::invalidPoint(world.x(), world.y(), world.z()); kind != io::Invalid::None) {
    if (options.strict) fail(name, place(), io::invalidMessage(vertexName(index, count), kind));
    return io::recordDropped(cloud.dropped, index, world, kind);
  }
  if (kept == 0) cloud.origin = suggestedOrigin(world);
  for (std::size_t k = 0; k < values.size(); ++k) {
    const int slot = lay.slot[k];
    if (slot >= 0) arrays[slot][kept] = values[k] - (slot < 3 ? cloud.origin[slot] : 0.0);
  }
  ++kept;
}

// ---------------------------------------------------------------------------------------------- binary

// The binary body, read from the stream in large blocks. Offsets count from the start of the header.
class ByteSource {
public:
  ByteSource(std::istream& in, std::uint64_t start, std::uint64_t limit)
      : in_(in), cap_(static_cast<std::size_t>(std::min<std::uint64_t>(limit, kBlockBytes))),
        buf_(new char[cap_]), start_(start), unread_(limit) {}

  // Makes at least n bytes available at data(); false when the data end first.
  bool fill(std::size_t n) {
    if (len_ - pos_ >= n) return true;
    if (n > cap_) return false;
    std::memmove(buf_.get(), buf_.get() + pos_, len_ - pos_);
    len_ -= pos_;
    pos_ = 0;
    while (len_ < n && unread_ > 0) {
      const auto want = static_cast<std::size_t>(std::min<std::uint64_t>(cap_ - len_, unread_));
      in_.read(buf_.get() + len_, static_cast<std::streamsize>(want));
      const auto got = static_cast<std::size_t>(in_.gcount());
      len_ += got;
      fetched_ += got;
      unread_ = got < want ? 0 : unread_ - got; // a stream shorter than announced ends here
    }
    return len_ >= n;
  }
  bool skip(std::uint64_t n) {
    while (n > 0) {
      if (pos_ == len_ && !fill(1)) return false;
      const auto step = static_cast<std::size_t>(std::min<std::uint64_t>(n, len_ - pos_));
      pos_ += step;
      n -= step;
    }
    return true;
  }
  const char* data() const { return buf_.get() + pos_; }
  std::size_t available() const { return len_ - pos_; }
  void consume(std::size_t n) { pos_ += n; }
  std::uint64_t offset() const { return start_ + fetched_ - available(); }
  std::uint64_t end() const { return start_ + fetched_; } // as far as the data went, once fill failed
  std::uint64_t remaining() const { return available() + unread_; }

private:
  std::istream& in_;
  std::size_t cap_, pos_ = 0, len_ = 0;
  std::unique_ptr<char[]> buf_;
  std::uint64_t start_, fetched_ = 0, unread_;
};

[[noreturn]] void truncated(const ByteSource& src, const Element& e, std::uint64_t index,
                            const std::string& name) {
  fail(name, io::bytePlace(src.end()),
       "file ends inside " + e.name + " " + std::to_string(index) + " of " + std::to_string(e.count) +
           " (truncated file?)");
}

// Reads one binary record of `e` into values[k] per scalar property k, or skips it when values is
// null. Lists are always skipped.
void readRecord(ByteSource& src, const Element& e, std::uint64_t index, bool big, double* values,
                const std::string& name) {
  for (std::size_t k = 0; k < e.properties.size(); ++k) {
    const Property& p = e.properties[k];
    const ScalarType t = p.list ? p.countType : p.type;
    const std::size_t bytes = scalarTypeSize(t);
    if (!src.fill(bytes)) truncated(src, e, index, name);
    const double v = io::loadScalar(t, src.data(), big);
    const std::uint64_t at = src.offset();
    src.consume(bytes);
    if (!p.list) {
      if (values) values[k] = v;
      continue;
    }
    const std::string what = "list " + p.name + " of " + e.name + " " + std::to_string(index);
    if (v < 0)
      fail(name, io::bytePlace(at), what + " has a negative count " + std::to_string(std::int64_t(v)));
    const std::uint64_t itemBytes = static_cast<std::uint64_t>(v) * scalarTypeSize(p.type);
    if (itemBytes > src.remaining())
      fail(name, io::bytePlace(at),
           what + " of " + std::to_string(std::uint64_t(v)) + " items runs past the end of the file");
    if (!src.skip(itemBytes)) truncated(src, e, index, name);
  }
}

void skipBinaryElement(ByteSource& src, const Element& e, bool big, const std::string& name) {
  const std::uint64_t minBytes = e.minRecordBytes();
  if (e.count == 0 || minBytes == 0) return; // an element without properties occupies no bytes
  if (e.count > src.remaining() / minBytes)
    fail(name, io::bytePlace(src.offset()),
         "element " + e.name + " declares " + std::to_string(e.count) + " records of at least " +
             std::to_string(minBytes) + " bytes but only " + std::to_string(src.remaining()) +
             " bytes follow (truncated file?)");
  if (e.fixedSize()) {
    const std::uint64_t start = src.offset();
    if (!src.skip(e.count * minBytes)) truncated(src, e, (src.end() - start) / minBytes, name);
    return;
  }
  for (std::uint64_t i = 0; i < e.count; ++i) readRecord(src, e, i, big, nullptr, name);
}

// Decodes a column; true when a value is NaN or infinite (checked while the value is in a register:
// a later pass over the arrays costs a tenth of the read).
using ColumnDecoder = bool (*)(const char* p, std::size_t stride, std::size_t n, double shift, double* out);

template <class T, bool Big>
bool decodeColumn(const char* p, std::size_t stride, std::size_t n, double shift, double* out) {
  bool nonFinite = false;
  for (std::size_t i = 0; i < n; ++i, p += stride) {
    const auto v = static_cast<double>(Big ? io::loadBE<T>(p) : io::loadLE<T>(p));
    out[i] = v - shift;
    if constexpr (std::is_floating_point_v<T>)
      nonFinite |= !(std::abs(v) <= std::numeric_limits<double>::max());
  }
  return nonFinite;
}

template <bool Big> ColumnDecoder decoderFor(ScalarType t) {
  switch (t) {
  case ScalarType::Int8: return decodeColumn<std::int8_t, Big>;
  case ScalarType::UInt8: return decodeColumn<std::uint8_t, Big>;
  case ScalarType::Int16: return decodeColumn<std::int16_t, Big>;
  case ScalarType::UInt16: return decodeColumn<std::uint16_t, Big>;
  case ScalarType::Int32: return decodeColumn<std::int32_t, Big>;
  case ScalarType::UInt32: return decodeColumn<std::uint32_t, Big>;
  case ScalarType::Int64: return decodeColumn<std::int64_t, Big>;
  case ScalarType::UInt64: return decodeColumn<std::uint64_t, Big>;
  case ScalarType::Float32: return decodeColumn<float, Big>;
  case ScalarType::Float64: return decodeColumn<double, Big>;
  }
  return decodeColumn<double, Big>;
}

// Whether any of the n points lies exactly at `zero` (where world (0, 0, 0) lands in local
// coordinates): one well-predicted branch a point. A hit is confirmed on the raw values (a tiny
// coordinate can round onto `zero`).
bool anyAt(const double* x, const double* y, const double* z, std::size_t n, const Eigen::Vector3d& zero) {
  for (std::size_t i = 0; i < n; ++i)
    if (x[i] == zero.x() && y[i] == zero.y() && z[i] == zero.z()) return true;
  return false;
}

// The common case: no list in the vertex record, so every record has the same layout.
void readFixedVertices(ByteSource& src, const Element& v, const VertexLayout& lay, bool big,
                       PointCloud& cloud, const std::string& name, const ReadOptions& options) {
  struct Column {
    std::size_t offset;
    ColumnDecoder decode;
    int slot;
  };
  std::vector<double*> arrays = slotArrays(cloud);
  std::vector<Column> columns;
  std::array<std::size_t, 3> axisOffset{};
  std::size_t stride = 0;
  for (std::size_t k = 0; k < v.properties.size(); ++k) {
    const ScalarType t = v.properties[k].type;
    const int slot = lay.slot[k];
    if (slot >= 0 && slot < 3) axisOffset[slot] = stride;
    if (slot >= 0) columns.push_back({stride, big ? decoderFor<true>(t) : decoderFor<false>(t), slot});
    stride += scalarTypeSize(t);
  }
  const auto rawPoint = [&](const char* record) {
    Eigen::Vector3d w;
    for (int a = 0; a < 3; ++a) w[a] = io::loadScalar(lay.axisType[a], record + axisOffset[a], big);
    return w;
  };
  // The origin from the first valid point that the first fill brought (invalid points often lead).
  if (!src.fill(stride)) truncated(src, v, 0, name);
  Eigen::Vector3d first = rawPoint(src.data());
  const std::uint64_t scan = std::min<std::uint64_t>(v.count, src.available() / stride);
  for (std::uint64_t j = 1;
       j < scan && io::invalidPoint(first.x(), first.y(), first.z()) != io::Invalid::None; ++j)
    first = rawPoint(src.data() + j * stride);
  cloud.origin = suggestedOrigin(first);
  const Eigen::Vector3d zero = -cloud.origin;

  const std::size_t perBlock = std::max<std::size_t>(1, kBlockBytes / stride);
  std::uint64_t kept = 0;
  std::vector<std::size_t> drop;
  std::vector<double*> at(arrays.size());
  for (std::uint64_t i = 0; i < v.count;) {
    const auto n = static_cast<std::size_t>(std::min<std::uint64_t>(v.count - i, perBlock));
    if (!src.fill(n * stride)) truncated(src, v, i + src.available() / stride, name);
    for (std::size_t s = 0; s < arrays.size(); ++s) at[s] = arrays[s] + kept;
    bool nonFinite = false;
    for (const Column& c : columns)
      nonFinite |=
          c.decode(src.data() + c.offset, stride, n, c.slot < 3 ? cloud.origin[c.slot] : 0.0, at[c.slot]) &&
          c.slot < 3;
    drop.clear();
    if (nonFinite || anyAt(at[0], at[1], at[2], n, zero)) {
      for (std::size_t j = 0; j < n; ++j) {
        const Eigen::Vector3d w = rawPoint(src.data() + j * stride);
        const io::Invalid kind = io::invalidPoint(w.x(), w.y(), w.z());
        if (kind == io::Invalid::None) continue;
        if (options.strict)
          fail(name, io::bytePlace(src.offset() + j * stride),
               io::invalidMessage(vertexName(i + j, v.count), kind));
        io::recordDropped(cloud.dropped, i + j, w, kind);
        drop.push_back(j);
      }
    }
    kept += io::removeEntries(at, n, drop);
    src.consume(n * stride);
    i += n;
  }
  if (kept < v.count) cloud.resize(static_cast<std::size_t>(kept));
}

// Vertex records with a list property: walked one property at a time.
void readVariableVertices(ByteSource& src, const Element& v, const VertexLayout& lay, bool big,
                          PointCloud& cloud, const std::string& name, const ReadOptions& options) {
  const std::vector<double*> arrays = slotArrays(cloud);
  std::vector<double> values(v.properties.size());
  std::uint64_t kept = 0;
  for (std::uint64_t i = 0; i < v.count; ++i) {
    const std::uint64_t start = src.offset();
    readRecord(src, v, i, big, values.data(), name);
    keepOrDrop(values, lay, arrays, i, v.count, kept, cloud, options, name,
               [&] { return io::bytePlace(start); });
  }
  if (kept < v.count) cloud.resize(static_cast<std::size_t>(kept));
}

void readBinary(std::istream& in, const Header& h, std::size_t vi, const VertexLayout& lay, PointCloud& cloud,
                const std::string& name, std::uint64_t size, const ReadOptions& options) {
  ByteSource src(in, h.bytes, size - h.bytes);
  const bool big = h.encoding == Encoding::BinaryBig;
  for (std::size_t k = 0; k < vi; ++k) skipBinaryElement(src, h.elements[k], big, name);
  const Element& v = h.elements[vi];
  io::checkRecordCount(v.count, v.minRecordBytes(), src.remaining(), 8 * (3 + cloud.attributes.size()), "ply",
                       name, src.offset());
  resizeCloud(cloud, v.count);
  if (v.count == 0) return;
  if (v.fixedSize())
    readFixedVertices(src, v, lay, big, cloud, name, options);
  else
    readVariableVertices(src, v, lay, big, cloud, name, options);
}

// ----------------------------------------------------------------------------------------------- ascii

// Parses one ascii record of `e` into values[k] per scalar property k (when values is not null).
void parseAsciiRecord(std::string_view text, std::uint64_t lineNo, const Element& e, std::uint64_t index,
                      double* values, const std::string& name) {
  const auto record = [&] { return e.name + " " + std::to_string(index); };
  std::size_t pos = 0;
  double v = 0;
  const auto next = [&](const Property& p) {
    const Token t = nextNumber(text, pos, v);
    if (t == Token::End)
      fail(name, io::linePlace(lineNo),
           record() + " has too few values (property " + p.name + " is missing)");
    if (t == Token::Bad)
      fail(name, io::linePlace(lineNo),
           "value " + tokenAt(text, pos) + " of property " + p.name + " of " + record() +
               " is not a number (or is out of range)");
  };
  for (std::size_t k = 0; k < e.properties.size(); ++k) {
    const Property& p = e.properties[k];
    next(p);
    if (!p.list) {
      if (values) values[k] = asDeclared(p.type, v);
      continue;
    }
    if (!(v >= 0 && v == std::floor(v)))
      fail(name, io::linePlace(lineNo),
           "list " + p.name + " of " + record() + " has a count that is not a whole number >= 0");
    // Each item takes at least one character, so a huge count ends at the end of the line.
    for (double item = 0, n = v; item < n; ++item) next(p);
  }
  while (pos < text.size() && isBlank(text[pos])) ++pos;
  if (pos < text.size())
    fail(name, io::linePlace(lineNo),
         record() + " has more values than its " + std::to_string(e.properties.size()) + " properties");
}

// A record takes at least one character and one separator per property (the last newline may be missing).
void checkAsciiCount(const Element& e, std::uint64_t bytes, std::uint64_t memoryPerRecord,
                     const std::string& name) {
  const std::uint64_t most = (bytes + 1) / (2 * e.properties.size());
  if (e.count > most)
    fail(name, io::linePlace(e.line),
         "element " + e.name + " declares " + std::to_string(e.count) + " records but the " +
             std::to_string(bytes) + " bytes after the header can hold at most " + std::to_string(most) +
             " (truncated file?)");
  const std::uint64_t memory = io::physicalMemoryBytes();
  if (memoryPerRecord > 0 && e.count > memory / memoryPerRecord)
    fail(name, io::linePlace(e.line),
         "element " + e.name + " declares " + std::to_string(e.count) + " records, more than the " +
             std::to_string(memory >> 20) + " MiB of memory this machine has can hold");
}

void readAscii(std::istream& in, const Header& h, std::size_t vi, const VertexLayout& lay, PointCloud& cloud,
               const std::string& name, std::uint64_t size, const ReadOptions& options) {
  const std::uint64_t bytes = size - h.bytes;
  io::LineSource lines(in, bytes, h.lines, "ply", name);
  std::string_view text;
  const auto nextRecord = [&](const Element& e, std::uint64_t i) {
    if (!lines.next(text))
      fail(name, io::linePlace(lines.line() + 1),
           "file ends after " + std::to_string(i) + " of " + std::to_string(e.count) + " " + e.name +
               " records (truncated file?)");
  };
  for (std::size_t k = 0; k < vi; ++k) {
    const Element& e = h.elements[k];
    if (e.properties.empty()) continue; // an element without properties occupies no text
    checkAsciiCount(e, bytes, 0, name);
    for (std::uint64_t i = 0; i < e.count; ++i) {
      nextRecord(e, i);
      parseAsciiRecord(text, lines.line(), e, i, nullptr, name);
    }
  }
  const Element& v = h.elements[vi];
  checkAsciiCount(v, bytes, 8 * (3 + cloud.attributes.size()), name);
  resizeCloud(cloud, v.count);
  const std::vector<double*> arrays = slotArrays(cloud);
  std::vector<double> values(v.properties.size());
  std::uint64_t kept = 0;
  for (std::uint64_t i = 0; i < v.count; ++i) {
    nextRecord(v, i);
    parseAsciiRecord(text, lines.line(), v, i, values.data(), name);
    keepOrDrop(values, lay, arrays, i, v.count, kept, cloud, options, name,
               [&] { return io::linePlace(lines.line()); });
  }
  if (kept < v.count) cloud.resize(static_cast<std::size_t>(kept));
}

// ---------------------------------------------------------------------------------------------- writer

// One property the writer emits; coordinates get the origin added back (world = origin + local).
struct OutColumn {
  std::string_view name;
  ScalarType type;
  const double* values;
  std::optional<double> origin; // set for coordinates
};

std::vector<OutColumn> outColumns(const PointCloud& cloud, const PlyWriteOptions& options) {
  // Double for anything but Float32: exact for every integer coordinate type a reader may have set.
  const ScalarType ct =
      options.coordinates == ScalarType::Float32 ? ScalarType::Float32 : ScalarType::Float64;
  std::vector<OutColumn> cols{{"x", ct, cloud.x.data(), cloud.origin.x()},
                              {"y", ct, cloud.y.data(), cloud.origin.y()},
                              {"z", ct, cloud.z.data(), cloud.origin.z()}};
  for (const auto& a : cloud.attributes) {
    if (!isPlyName(a.name))
      fail({}, {}, "attribute name " + quote(a.name) + " cannot be a PLY property name");
    for (const auto& c : cols)
      if (c.name == a.name) fail({}, {}, "two properties named " + quote(a.name));
    cols.push_back({a.name, plyWriteType(a.type), a.values.data(), std::nullopt});
  }
  return cols;
}

template <class T>
void encodeWorld(char* p, std::size_t stride, const double* local, std::size_t n, double origin) {
  for (std::size_t i = 0; i < n; ++i, p += stride) io::storeLE<T>(p, static_cast<T>(origin + local[i]));
}

void writeBinaryBody(const PointCloud& cloud, const std::vector<OutColumn>& cols, std::ostream& out) {
  std::size_t stride = 0;
  for (const auto& c : cols) stride += scalarTypeSize(c.type);
  const std::size_t perBlock = std::max<std::size_t>(1, kBlockBytes / stride);
  const std::size_t count = cloud.size();
  const std::unique_ptr<char[]> block(new char[std::min(perBlock, count) * stride]);
  for (std::size_t i = 0; i < count;) {
    const std::size_t n = std::min(count - i, perBlock);
    char* p = block.get();
    for (const auto& c : cols) {
      if (c.origin && c.type == ScalarType::Float32)
        encodeWorld<float>(p, stride, c.values + i, n, *c.origin);
      else if (c.origin)
        encodeWorld<double>(p, stride, c.values + i, n, *c.origin);
      else
        for (std::size_t j = 0; j < n; ++j) io::storeScalarLE(c.type, c.values[i + j], p + j * stride);
      p += scalarTypeSize(c.type);
    }
    out.write(block.get(), static_cast<std::streamsize>(n * stride));
    i += n;
  }
}

// Shortest text that reads back to the same value of the written type.
void appendAscii(std::string& s, ScalarType t, double v) {
  char text[48];
  std::to_chars_result r{};
  if (t == ScalarType::Float32) {
    r = std::to_chars(text, text + sizeof text, static_cast<float>(v));
  } else if (t == ScalarType::Float64) {
    r = std::to_chars(text, text + sizeof text, v);
  } else { // as the binary writer would round and clamp it
    char bytes[8];
    io::storeScalarLE(t, v, bytes);
    r = std::to_chars(text, text + sizeof text, static_cast<std::int64_t>(io::loadScalar(t, bytes, false)));
  }
  s.append(text, r.ptr);
}

void writeAsciiBody(const PointCloud& cloud, const std::vector<OutColumn>& cols, std::ostream& out) {
  std::string buf;
  buf.reserve(kBlockBytes + 64 * cols.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    for (std::size_t k = 0; k < cols.size(); ++k) {
      if (k > 0) buf += ' ';
      const OutColumn& c = cols[k];
      appendAscii(buf, c.type, c.origin ? *c.origin + c.values[i] : c.values[i]);
    }
    buf += '\n';
    if (buf.size() >= kBlockBytes) {
      out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
      buf.clear();
    }
  }
  out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
}

} // namespace

PointCloud readPly(std::istream& in, const std::string& name, std::uint64_t size,
                   const ReadOptions& options) {
  const Header h = readHeader(in, name, size);
  const auto vertex =
      std::find_if(h.elements.begin(), h.elements.end(), [](const Element& e) { return e.name == "vertex"; });
  if (vertex == h.elements.end()) fail(name, io::linePlace(h.lines), "header declares no vertex element");
  PointCloud cloud;
  const VertexLayout lay = planVertices(*vertex, cloud, name, options.attributes);
  const auto vi = static_cast<std::size_t>(vertex - h.elements.begin());
  if (h.encoding == Encoding::Ascii)
    readAscii(in, h, vi, lay, cloud, name, size, options);
  else
    readBinary(in, h, vi, lay, cloud, name, size, options);
  return cloud;
}

void writePly(const PointCloud& cloud, std::ostream& out, const PlyWriteOptions& options) {
  if (!options.nonFiniteCoordinates) {
    cloud.validate(); // the reader drops NaN coordinates, so never write them unasked
  } else if (cloud.y.size() != cloud.x.size() || cloud.z.size() != cloud.x.size() ||
             std::any_of(cloud.attributes.begin(), cloud.attributes.end(),
                         [&](const Attribute& a) { return a.values.size() != cloud.x.size(); })) {
    fail({}, {}, "coordinate and attribute arrays differ in length");
  }
  const std::vector<OutColumn> cols = outColumns(cloud, options);
  std::string header = std::string("ply\nformat ") + (options.ascii ? "ascii" : "binary_little_endian") +
                       " 1.0\ncomment pavecloud\nelement vertex " + std::to_string(cloud.size()) + "\n";
  for (const auto& c : cols)
    header += "property " + std::string(plyTypeName(c.type)) + " " + std::string(c.name) + "\n";
  header += "end_header\n";
  out.write(header.data(), static_cast<std::streamsize>(header.size()));
  if (options.ascii)
    writeAsciiBody(cloud, cols, out);
  else
    writeBinaryBody(cloud, cols, out);
  if (!out) fail({}, {}, "write failed (disk full?)");
}

void writePly(const PointCloud& cloud, const std::filesystem::path& file, const PlyWriteOptions& options) {
  try {
    writeAtomically(file, [&](std::ostream& out) { writePly(cloud, out, options); });
  } catch (const Error& e) {
    if (!e.file().empty()) throw;
    throw Error(e.stage(), file.string(), e.place(), e.message());
  }
}

} // namespace pave
