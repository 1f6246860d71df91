// PCD (Point Cloud Library) reader, after PCL's "The PCD (Point Cloud Data) file format" (v0.7) and the
// older headers PCL still reads (.5, .6: COLUMNS for FIELDS, no VIEWPOINT, maybe no SIZE, TYPE, COUNT,
// WIDTH or HEIGHT).
//
// x, y, z may have any PCD type. Every other field of COUNT 1 is kept as an attribute of its type, but
// the padding fields "_" and a packed colour: rgb and rgba (four bytes 0xAARRGGBB, whatever TYPE says)
// unpack into red, green, blue (and alpha) uchar attributes, as PLY files name them. Fields of COUNT > 1
// (descriptors, histograms) are skipped. Binary data are little endian, as PCL writes them: `binary`
// holds the records one after another, `binary_compressed` one LZF block holding each field's values
// for every point, field after field. The VIEWPOINT (the sensor's pose) is not applied; one other than
// the identity is noted.
#include "pave/io.hpp"

#include "detail.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <istream>
#include <limits>
#include <optional>
#include <string_view>
#include <vector>

namespace pave {

namespace {

const std::string kStage = "pcd";

// No real header comes near these; past them a header is corrupt or hostile.
constexpr std::uint64_t kMaxHeaderBytes = 1 << 20;
constexpr std::uint64_t kMaxHeaderLines = 10000;
constexpr std::size_t kMaxFields = 1024;
constexpr std::uint64_t kMaxCount = 1 << 20; // values of one field (PCL's largest descriptor has 1980)
constexpr std::size_t kBlockBytes = 1 << 20; // points decoded at a time
// An LZF back-reference writes at most 264 bytes from 3 bytes of input (liblzf, lzf_d.c).
constexpr std::uint64_t kMaxLzfExpansion = 88;

[[noreturn]] void fail(const std::string& name, std::string place, std::string message) {
  throw Error(kStage, name, std::move(place), std::move(message));
}

enum class Data { Ascii, Binary, Compressed };

struct Field {
  std::string name;
  ScalarType type = ScalarType::Float32; // not for padding
  std::uint64_t size = 4, count = 1;     // bytes of a value, values
  std::uint64_t bytes() const { return size * count; }
  bool padding() const { return name == "_"; }
};

struct Header {
  std::vector<Field> fields;
  std::uint64_t width = 0, height = 0, points = 0;
  Data data = Data::Ascii;
  std::uint64_t fieldsLine = 0, pointsLine = 0;
  std::string viewpoint;              // the VIEWPOINT values when not the identity pose
  std::uint64_t bytes = 0, lines = 0; // through the DATA line
};

std::optional<ScalarType> pcdType(std::string_view type, std::uint64_t size) {
  using T = ScalarType;
  if (type == "F") return size == 4 ? T::Float32 : size == 8 ? std::optional(T::Float64) : std::nullopt;
  const bool u = type == "U";
  if (!u && type != "I") return std::nullopt;
  switch (size) {
  case 1: return u ? T::UInt8 : T::Int8;
  case 2: return u ? T::UInt16 : T::Int16;
  case 4: return u ? T::UInt32 : T::Int32;
  case 8: return u ? T::UInt64 : T::Int64;
  default: return std::nullopt;
  }
}

std::uint64_t parseWhole(std::string_view word, const std::string& what, const std::string& name,
                         const std::string& place) {
  std::uint64_t n = 0;
  const auto [end, ec] = std::from_chars(word.data(), word.data() + word.size(), n);
  if (ec == std::errc::result_out_of_range)
    fail(name, place, what + " " + io::quote(word) + " is absurdly large");
  if (ec != std::errc() || end != word.data() + word.size())
    fail(name, place, what + " " + io::quote(word) + " is not a whole number");
  return n;
}

// One keyword line of the header: its words, the keyword, and where it is.
struct KeywordLine {
  std::vector<std::string_view> w;
  std::string key;
  std::uint64_t number;
  std::string place;
};

// Reads the header a keyword line at a time through DATA, then checks the lines against one another.
class HeaderReader {
public:
  HeaderReader(std::istream& in, const std::string& name, std::uint64_t size)
      : lines_(in), name_(name), cap_(std::min(size, kMaxHeaderBytes)) {}

  Header read() {
    while (!nextLine()) {
    }
    h_.bytes = lines_.bytes();
    h_.lines = lines_.lines();
    if (h_.fields.empty()) fail(name_, io::linePlace(h_.lines), "header has no FIELDS line");
    resolveFieldTypes();
    checkAxes();
    checkDimensions();
    return h_;
  }

private:
  // Reads the next line and takes in its keyword; true once it was DATA, the header's last line.
  bool nextLine() {
    if (!lines_.next(cap_)) {
      if (lines_.bytes() >= kMaxHeaderBytes)
        fail(name_, io::linePlace(lines_.lines() + 1), "header is longer than 1 MiB");
      fail(name_, io::linePlace(lines_.lines() + 1), "file ends before the DATA line");
    }
    const std::uint64_t lineNo = lines_.lines();
    const std::string place = io::linePlace(lineNo);
    if (lineNo > kMaxHeaderLines) fail(name_, place, "header has more than 10000 lines");
    auto w = io::words(lines_.line());
    if (w.empty() || w[0].front() == '#') return false;
    const std::string key(w[0]);
    return keyword({std::move(w), key, lineNo, place});
  }

  bool keyword(const KeywordLine& l) {
    const std::string& key = l.key;
    if (key == "VERSION") return false; // .5, .6 and 0.7 read alike
    if (key == "FIELDS" || key == "COLUMNS") {
      fieldNames(l);
    } else if (key == "SIZE") {
      perField(l, sizes_, sizeLine_);
    } else if (key == "TYPE") {
      perField(l, types_, typeLine_);
    } else if (key == "COUNT") {
      perField(l, counts_, countLine_);
    } else if (key == "WIDTH") {
      h_.width = oneValue(l);
      haveWidth_ = true;
      widthLine_ = l.number;
    } else if (key == "HEIGHT") {
      h_.height = oneValue(l);
      haveHeight_ = true;
      heightLine_ = l.number;
    } else if (key == "POINTS") {
      h_.points = oneValue(l);
      havePoints_ = true;
      h_.pointsLine = l.number;
    } else if (key == "VIEWPOINT") {
      viewpoint(l);
    } else if (key == "DATA") {
      data(l);
      return true;
    } else {
      fail(name_, l.place, "unknown header line starting with " + io::quote(l.w[0]));
    }
    return false;
  }

  std::uint64_t oneValue(const KeywordLine& l) const {
    if (l.w.size() != 2) fail(name_, l.place, l.key + " line must hold one value");
    return parseWhole(l.w[1], l.key, name_, l.place);
  }

  // SIZE, TYPE and COUNT list one value per field, as FIELDS named them.
  void perField(const KeywordLine& l, std::vector<std::string>& out, std::uint64_t& at) const {
    if (h_.fields.empty()) fail(name_, l.place, l.key + " before FIELDS");
    if (!out.empty()) fail(name_, l.place, "second " + l.key + " line");
    if (l.w.size() - 1 != h_.fields.size())
      fail(name_, l.place,
           l.key + " lists " + std::to_string(l.w.size() - 1) + " values for " +
               std::to_string(h_.fields.size()) + " FIELDS");
    out.assign(l.w.begin() + 1, l.w.end());
    at = l.number;
  }

  void fieldNames(const KeywordLine& l) {
    const auto& w = l.w;
    if (!h_.fields.empty()) fail(name_, l.place, "second FIELDS line");
    if (w.size() < 2) fail(name_, l.place, "FIELDS names no field");
    if (w.size() - 1 > kMaxFields) fail(name_, l.place, "more than 1024 FIELDS");
    for (std::size_t k = 1; k < w.size(); ++k) {
      for (const Field& f : h_.fields)
        if (f.name == w[k] && !f.padding()) fail(name_, l.place, "two fields named " + io::quote(w[k]));
      h_.fields.push_back({std::string(w[k])});
    }
    h_.fieldsLine = l.number;
  }

  // The sensor's pose, kept only to be noted when it is not the identity.
  void viewpoint(const KeywordLine& l) {
    const auto& w = l.w;
    constexpr std::array<double, 7> identity{0, 0, 0, 1, 0, 0, 0}; // tx ty tz qw qx qy qz
    if (w.size() != 8) fail(name_, l.place, "VIEWPOINT must hold 7 values (tx ty tz qw qx qy qz)");
    bool moved = false;
    for (std::size_t k = 1; k < w.size(); ++k) {
      std::size_t pos = 0;
      double v = 0;
      if (io::nextNumber(w[k], pos, v) != io::Token::Value || !std::isfinite(v))
        fail(name_, l.place, "VIEWPOINT value " + io::quote(w[k]) + " is not a finite number");
      moved = moved || v != identity[k - 1];
    }
    h_.viewpoint.clear();
    for (std::size_t k = 1; moved && k < w.size(); ++k) h_.viewpoint.append(k > 1 ? " " : "").append(w[k]);
  }

  void data(const KeywordLine& l) {
    const auto& w = l.w;
    if (w.size() != 2) fail(name_, l.place, "DATA line must read 'DATA ascii|binary|binary_compressed'");
    if (w[1] == "ascii")
      h_.data = Data::Ascii;
    else if (w[1] == "binary")
      h_.data = Data::Binary;
    else if (w[1] == "binary_compressed")
      h_.data = Data::Compressed;
    else
      fail(name_, l.place,
           "unknown DATA " + io::quote(w[1]) + " (expected ascii, binary or binary_compressed)");
  }

  // Old headers may leave out SIZE, TYPE and COUNT: float fields of one value, as PCL reads them.
  void resolveFieldTypes() {
    for (std::size_t k = 0; k < h_.fields.size(); ++k) {
      Field& f = h_.fields[k];
      f.size = sizes_.empty() ? 4 : parseWhole(sizes_[k], "SIZE", name_, io::linePlace(sizeLine_));
      const std::string type = types_.empty() ? "F" : types_[k];
      // Padding is bytes, whatever its TYPE (PCL writes "_" as F of SIZE 1).
      const auto t = f.padding() && f.size >= 1 && f.size <= 8 ? std::optional(ScalarType::UInt8)
                                                               : pcdType(type, f.size);
      if (!t)
        fail(name_, io::linePlace(types_.empty() ? sizeLine_ : typeLine_),
             "field " + io::quote(f.name) + " has TYPE " + io::quote(type) + " of SIZE " +
                 std::to_string(f.size) + ", which is not a PCD type (F 4 or 8, I or U 1, 2, 4 or 8)");
      f.type = *t;
      if (!counts_.empty()) {
        f.count = parseWhole(counts_[k], "COUNT", name_, io::linePlace(countLine_));
        if (f.count == 0 || f.count > kMaxCount)
          fail(name_, io::linePlace(countLine_),
               "field " + io::quote(f.name) + " has COUNT " + std::to_string(f.count) +
                   " (1 to 1048576 read)");
      }
    }
  }

  void checkAxes() const {
    for (const char* axis : {"x", "y", "z"}) {
      const auto f =
          std::find_if(h_.fields.begin(), h_.fields.end(), [&](const Field& g) { return g.name == axis; });
      if (f == h_.fields.end())
        fail(name_, io::linePlace(h_.fieldsLine), std::string("FIELDS has no '") + axis + "'");
      if (f->count != 1)
        fail(name_, io::linePlace(countLine_),
             std::string("coordinate ") + axis + " has COUNT " + std::to_string(f->count) + ", not 1");
    }
  }

  // WIDTH × HEIGHT (an organised cloud's columns and rows) must be POINTS; old headers give only one.
  void checkDimensions() {
    const std::string dataPlace = io::linePlace(h_.lines);
    if (haveHeight_ && !haveWidth_) fail(name_, io::linePlace(heightLine_), "HEIGHT without WIDTH");
    if (!haveWidth_ && !havePoints_) fail(name_, dataPlace, "header has neither POINTS nor WIDTH");
    if (!haveWidth_) h_.width = h_.points;
    if (!haveHeight_) h_.height = 1;
    if (h_.height != 0 && h_.width > std::numeric_limits<std::uint64_t>::max() / h_.height)
      fail(name_, io::linePlace(widthLine_), "WIDTH × HEIGHT is absurdly large");
    if (!havePoints_) {
      h_.points = h_.width * h_.height;
      h_.pointsLine = widthLine_;
    }
    if (h_.width * h_.height != h_.points)
      fail(name_, io::linePlace(h_.pointsLine),
           "POINTS " + std::to_string(h_.points) + " is not WIDTH × HEIGHT = " + std::to_string(h_.width) +
               " × " + std::to_string(h_.height));
  }

  io::HeaderLines lines_;
  const std::string& name_;
  const std::uint64_t cap_;
  Header h_;
  std::vector<std::string> sizes_, types_, counts_; // as listed, one per field
  std::uint64_t sizeLine_ = 0, typeLine_ = 0, countLine_ = 0, widthLine_ = 0, heightLine_ = 0;
  bool haveWidth_ = false, haveHeight_ = false, havePoints_ = false;
};

Header readHeader(std::istream& in, const std::string& name, std::uint64_t size) {
  return HeaderReader(in, name, size).read();
}

// Where a kept field's values go.
struct Target {
  std::size_t field;    // in Header::fields
  std::size_t column;   // the first array it fills: 0..2 x, y, z, 3 + j attribute j
  unsigned colours = 0; // packed rgb / rgba: 3 or 4 uchar arrays from the field's four bytes
};

std::vector<Target> planFields(const Header& h, PointCloud& cloud) {
  static constexpr std::array<const char*, 4> kColours{"red", "green", "blue", "alpha"};
  const auto isField = [&](std::string_view n) {
    return std::any_of(h.fields.begin(), h.fields.end(), [&](const Field& f) { return f.name == n; });
  };
  std::vector<Target> out;
  std::array<ScalarType, 3> axisType{};
  for (std::size_t k = 0; k < h.fields.size(); ++k) {
    const Field& f = h.fields[k];
    const int axis = f.name == "x" ? 0 : f.name == "y" ? 1 : f.name == "z" ? 2 : -1;
    if (axis >= 0) {
      axisType[axis] = f.type;
      out.push_back({k, static_cast<std::size_t>(axis)});
      continue;
    }
    if (f.padding() || f.count != 1) continue;
    const std::size_t column = 3 + cloud.attributes.size();
    if ((f.name == "rgb" || f.name == "rgba") && scalarTypeSize(f.type) == 4) {
      const unsigned n = f.name == "rgba" ? 4 : 3;
      const bool taken = std::any_of(kColours.begin(), kColours.begin() + n,
                                     [&](const char* c) { return isField(c) || cloud.attribute(c); });
      if (taken) {
        cloud.notes.push_back("field " + f.name +
                              " not unpacked: the file has red, green, blue or alpha too");
        continue;
      }
      for (unsigned c = 0; c < n; ++c) cloud.attributes.push_back({kColours[c], ScalarType::UInt8, {}});
      out.push_back({k, column, n});
    } else {
      cloud.attributes.push_back({f.name, f.type, {}});
      out.push_back({k, column});
    }
  }
  cloud.coordinateType = io::coordinateTypeOf(axisType);
  return out;
}

void unpackColour(std::uint32_t bits, unsigned colours, double* const* at, std::size_t i) {
  at[0][i] = (bits >> 16) & 0xFF;
  at[1][i] = (bits >> 8) & 0xFF;
  at[2][i] = bits & 0xFF;
  if (colours == 4) at[3][i] = bits >> 24;
}

// The four bytes of a packed colour written as text: PCL writes an F rgb field as the integer of its
// bytes ("4278190080"), older writers as the float ("9.18355e-39"); I and U fields as their integer.
std::uint32_t colourBits(ScalarType t, std::string_view token, double v) {
  if (isIntegral(t) || token.find_first_of(".eEnN") == std::string_view::npos)
    return static_cast<std::uint32_t>(
        static_cast<std::int64_t>(io::asDeclared(isIntegral(t) ? t : ScalarType::UInt32, v)));
  return std::bit_cast<std::uint32_t>(static_cast<float>(v));
}

// Where field k's value of point i lies in a run of binary data: start + i · step.
struct Stride {
  std::uint64_t start = 0, step = 0;
};

// The points being read: each run decoded into the cloud's arrays past those kept, then its invalid
// points dropped.
class Points {
public:
  Points(const Header& h, const std::vector<Target>& targets, PointCloud& cloud, const ReadOptions& options,
         const std::string& name)
      : h_(h), targets_(targets), cloud_(cloud), options_(options), name_(name) {}

  // Bytes of memory a point takes once read.
  std::uint64_t memoryPerPoint() const { return sizeof(double) * (3 + cloud_.attributes.size()); }

  void allocate() {
    const auto n = static_cast<std::size_t>(h_.points);
    for (auto* v : {&cloud_.x, &cloud_.y, &cloud_.z}) io::resizeForBulkFill(*v, n);
    for (auto& a : cloud_.attributes) io::resizeForBulkFill(a.values, n);
    arrays_ = {cloud_.x.data(), cloud_.y.data(), cloud_.z.data()};
    for (auto& a : cloud_.attributes) arrays_.push_back(a.values.data());
    at_ = arrays_;
  }

  // The arrays the next run is decoded into: x, y, z, then each attribute (world coordinates).
  double* const* at() const { return at_.data(); }

  // Decodes points first .. first + n of binary data at `base` into at().
  void decode(const char* base, const std::vector<Stride>& strides, std::uint64_t first, std::size_t n) {
    for (const Target& t : targets_) {
      const Field& f = h_.fields[t.field];
      const std::size_t step = static_cast<std::size_t>(strides[t.field].step);
      const char* p = base + strides[t.field].start + first * step;
      double* const* out = at_.data() + t.column;
      if (t.colours != 0)
        for (std::size_t i = 0; i < n; ++i, p += step)
          unpackColour(io::loadLE<std::uint32_t>(p), t.colours, out, i);
      else
        for (std::size_t i = 0; i < n; ++i, p += step) out[0][i] = io::loadScalar(f.type, p, false);
    }
  }

  // Keeps the valid points of the n just decoded (points first .. first + n of the file), recording the
  // others as dropped, or refusing the first at place(j) when strict.
  template <class Place> void keep(std::uint64_t first, std::size_t n, const Place& place) {
    drop_.clear();
    for (std::size_t j = 0; j < n; ++j) {
      const Eigen::Vector3d w(at_[0][j], at_[1][j], at_[2][j]);
      const io::Invalid kind = io::invalidPoint(w.x(), w.y(), w.z());
      if (kind == io::Invalid::None) continue;
      if (options_.strict) fail(name_, place(j), io::invalidMessage(pointName(first + j), kind));
      io::recordDropped(cloud_.dropped, first + j, w, kind);
      drop_.push_back(j);
    }
    kept_ += io::removeEntries(at_, n, drop_);
    for (std::size_t c = 0; c < at_.size(); ++c) at_[c] = arrays_[c] + kept_;
  }

  std::string pointName(std::uint64_t i) const {
    std::string s = "point " + std::to_string(i) + " of " + std::to_string(h_.points);
    if (h_.height > 1)
      s += " (row " + std::to_string(i / h_.width) + ", column " + std::to_string(i % h_.width) + ")";
    return s;
  }

  // The cloud of the points kept, around the origin its first point suggests.
  void finish() {
    cloud_.resize(static_cast<std::size_t>(kept_));
    if (!cloud_.empty()) cloud_.setOrigin(suggestedOrigin(cloud_.local(0)));
  }

private:
  const Header& h_;
  const std::vector<Target>& targets_;
  PointCloud& cloud_;
  const ReadOptions& options_;
  const std::string& name_;
  std::vector<double*> arrays_, at_;
  std::vector<std::size_t> drop_;
  std::uint64_t kept_ = 0;
};

void readAscii(std::istream& in, const Header& h, const std::vector<Target>& targets, Points& points,
               const std::string& name, std::uint64_t size) {
  std::uint64_t values = 0;
  for (const Field& f : h.fields) values += f.count;
  // A value takes at least one character and one separator (the last newline may be missing).
  const std::uint64_t bytes = size - h.bytes, most = (bytes + 1) / (2 * values);
  if (h.points > most)
    fail(name, io::linePlace(h.pointsLine),
         "header declares " + std::to_string(h.points) + " points of " + std::to_string(values) +
             " values but the " + std::to_string(bytes) + " bytes after it can hold at most " +
             std::to_string(most) + " (truncated file?)");
  io::checkRecordCount(h.points, 0, bytes, points.memoryPerPoint(), kStage, name, h.bytes);
  points.allocate();
  std::vector<const Target*> targetOf(h.fields.size(), nullptr);
  for (const Target& t : targets) targetOf[t.field] = &t;

  io::LineSource lines(in, bytes, h.lines, kStage, name);
  std::string_view text;
  for (std::uint64_t i = 0; i < h.points; ++i) {
    if (!lines.next(text))
      fail(name, io::linePlace(lines.line() + 1),
           "file ends after " + std::to_string(i) + " of " + std::to_string(h.points) +
               " points (truncated file?)");
    const auto place = [&](std::size_t = 0) { return io::linePlace(lines.line()); };
    std::size_t pos = 0, seen = 0;
    for (std::size_t k = 0; k < h.fields.size(); ++k) {
      const Field& f = h.fields[k];
      for (std::uint64_t c = 0; c < f.count; ++c, ++seen) {
        while (pos < text.size() && io::isBlank(text[pos])) ++pos;
        const std::size_t start = pos;
        double v = 0;
        const io::Token token = io::nextNumber(text, pos, v);
        if (token == io::Token::End)
          fail(name, place(),
               points.pointName(i) + " has only " + std::to_string(seen) + " values; its FIELDS need " +
                   std::to_string(values));
        if (token == io::Token::Bad)
          fail(name, place(),
               "value " + io::tokenAt(text, pos) + " of field " + f.name + " of " + points.pointName(i) +
                   " is not a number (or is out of range)");
        const Target* t = c == 0 ? targetOf[k] : nullptr;
        if (!t) continue;
        double* const* out = points.at() + t->column;
        if (t->colours != 0)
          unpackColour(colourBits(f.type, text.substr(start, pos - start), v), t->colours, out, 0);
        else
          out[0][0] = io::asDeclared(f.type, v);
      }
    }
    while (pos < text.size() && io::isBlank(text[pos])) ++pos;
    if (pos < text.size())
      fail(name, place(),
           points.pointName(i) + " has more than the " + std::to_string(values) + " values of its FIELDS");
    points.keep(i, 1, place);
  }
}

void readBinary(std::istream& in, const Header& h, Points& points, const std::string& name,
                std::uint64_t size) {
  std::vector<Stride> strides;
  std::uint64_t record = 0;
  for (const Field& f : h.fields) {
    strides.push_back({record, 0});
    record += f.bytes();
  }
  for (Stride& s : strides) s.step = record;
  io::checkRecordCount(h.points, record, size - h.bytes, points.memoryPerPoint(), kStage, name, h.bytes);
  points.allocate();
  const std::size_t perBlock = std::max<std::size_t>(1, kBlockBytes / record);
  std::vector<char> block(static_cast<std::size_t>(std::min<std::uint64_t>(h.points, perBlock) * record));
  const std::string what = "the point data (" + std::to_string(h.points) + " points declared)";
  for (std::uint64_t i = 0; i < h.points;) {
    const auto n = static_cast<std::size_t>(std::min<std::uint64_t>(h.points - i, perBlock));
    const std::uint64_t offset = h.bytes + i * record;
    io::readExactly(in, block.data(), n * record, kStage, name, offset, what);
    points.decode(block.data(), strides, 0, n);
    points.keep(i, n, [&](std::size_t j) { return io::bytePlace(offset + j * record); });
    i += n;
  }
}

// LZF (liblzf's lzf_d.c): a control byte c < 32 starts a run of c + 1 literal bytes; any other is a
// back-reference copying (c >> 5) + 2 bytes (a length field of 7 takes a further byte onto it) from
// ((c & 31) << 8 | next byte) + 1 bytes back in the output. Fills `out` from the start and returns the
// bytes written; throws at the file's byte (`offset` + position in `in`) where the data go wrong.
std::size_t lzfDecompress(const std::vector<char>& in, std::vector<char>& out, const std::string& name,
                          std::uint64_t offset) {
  const std::size_t n = in.size(), cap = out.size();
  std::size_t i = 0, o = 0;
  const auto bad = [&](std::size_t at, const std::string& what) {
    fail(name, io::bytePlace(offset + at), "LZF data " + what + " (corrupt or lying compressed block?)");
  };
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(in[k]); };
  while (i < n) {
    const std::size_t at = i;
    const unsigned c = byte(i++);
    if (c < 32) {
      const std::size_t len = c + 1;
      if (len > n - i) bad(at, "end inside a run of " + std::to_string(len) + " literal bytes");
      if (len > cap - o) bad(at, "give more than the " + std::to_string(cap) + " bytes the block declares");
      std::memcpy(out.data() + o, in.data() + i, len);
      i += len;
      o += len;
      continue;
    }
    std::size_t len = c >> 5;
    if (len == 7 && i < n) len += byte(i++);
    if (i == n) bad(at, "end inside a back-reference");
    const std::size_t back = ((c & 31u) << 8 | byte(i++)) + 1;
    len += 2;
    if (back > o)
      bad(at, "refer " + std::to_string(back) + " bytes back from output byte " + std::to_string(o) +
                  ", before the start");
    if (len > cap - o) bad(at, "give more than the " + std::to_string(cap) + " bytes the block declares");
    for (std::size_t k = 0; k < len; ++k, ++o) out[o] = out[o - back]; // may overlap: byte by byte
  }
  return o;
}

void readCompressed(std::istream& in, const Header& h, Points& points, const std::string& name,
                    std::uint64_t size) {
  const std::uint64_t start = h.bytes;
  char sizes[8];
  io::readExactly(in, sizes, sizeof sizes, kStage, name, start, "the compressed block's sizes");
  const std::uint64_t packed = io::loadLE<std::uint32_t>(sizes),
                      unpacked = io::loadLE<std::uint32_t>(sizes + 4);
  const std::uint64_t follow = size > start + 8 ? size - start - 8 : 0;
  if (packed > follow)
    fail(name, io::bytePlace(start),
         "compressed size " + std::to_string(packed) + " runs past the end of the file (" +
             std::to_string(follow) + " bytes follow)");
  // Each field's values for every point, field after field; the padding fields "_" are not stored.
  std::vector<Stride> strides;
  std::uint64_t record = 0;
  for (const Field& f : h.fields) {
    strides.push_back({record, f.padding() ? 0 : f.bytes()});
    if (!f.padding()) record += f.bytes();
  }
  if (h.points > std::numeric_limits<std::uint32_t>::max() / record || h.points * record != unpacked)
    fail(name, io::bytePlace(start + 4),
         "uncompressed size " + std::to_string(unpacked) + " is not the " + std::to_string(h.points) +
             " points of " + std::to_string(record) + " bytes the header declares");
  for (Stride& s : strides) s.start *= h.points;
  if (unpacked > packed * kMaxLzfExpansion)
    fail(name, io::bytePlace(start),
         "compressed size " + std::to_string(packed) + " cannot hold the " + std::to_string(unpacked) +
             " bytes declared (LZF expands at most 88 times)");
  io::checkRecordCount(h.points, 0, follow, points.memoryPerPoint() + record, kStage, name, start);
  std::vector<char> raw(static_cast<std::size_t>(unpacked));
  {
    std::vector<char> data(static_cast<std::size_t>(packed));
    io::readExactly(in, data.data(), data.size(), kStage, name, start + 8, "the compressed data");
    const std::size_t got = lzfDecompress(data, raw, name, start + 8);
    if (got != unpacked)
      fail(name, io::bytePlace(start + 8 + packed),
           "LZF data give " + std::to_string(got) + " bytes, not the " + std::to_string(unpacked) +
               " the block declares");
  }
  points.allocate();
  const std::size_t perBlock = std::max<std::size_t>(1, kBlockBytes / record);
  const std::string place = io::bytePlace(start);
  for (std::uint64_t i = 0; i < h.points;) {
    const auto n = static_cast<std::size_t>(std::min<std::uint64_t>(h.points - i, perBlock));
    points.decode(raw.data(), strides, i, n);
    points.keep(i, n, [&](std::size_t) { return place; });
    i += n;
  }
}

} // namespace

PointCloud readPcd(std::istream& in, const std::string& name, std::uint64_t size,
                   const ReadOptions& options) {
  const Header h = readHeader(in, name, size);
  PointCloud cloud;
  const std::vector<Target> targets = planFields(h, cloud);
  if (!h.viewpoint.empty())
    cloud.notes.push_back("VIEWPOINT " + h.viewpoint +
                          " (the sensor's pose) is not applied: points as stored");
  Points points(h, targets, cloud, options, name);
  if (h.points > 0) {
    if (h.data == Data::Ascii)
      readAscii(in, h, targets, points, name, size);
    else if (h.data == Data::Binary)
      readBinary(in, h, points, name, size);
    else
      readCompressed(in, h, points, name, size);
  }
  points.finish();
  return cloud;
}

} // namespace pave
