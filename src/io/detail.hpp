// Private helpers shared by the readers and writers in src/io/.
#pragma once

#include "pave/core.hpp"
#include "pave/io.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <istream>
#include <string>
#include <string_view>
#include <vector>

namespace pave::io {

inline std::string bytePlace(std::uint64_t offset) { return "byte " + std::to_string(offset); }
inline std::string linePlace(std::uint64_t line) { return "line " + std::to_string(line); }

// What makes a point invalid, as sensors write "no return" (see PointCloud::dropped).
enum class Invalid { None, NonFinite, Zero };

inline Invalid invalidPoint(double wx, double wy, double wz) {
  if (!(std::isfinite(wx) && std::isfinite(wy) && std::isfinite(wz))) return Invalid::NonFinite;
  return wx == 0 && wy == 0 && wz == 0 ? Invalid::Zero : Invalid::None;
}

// "<what> has a NaN or infinite coordinate" or "<what> is at (0, 0, 0), a sensor's "no return"".
std::string invalidMessage(const std::string& what, Invalid kind);

// Records point `index` of the file (world coordinates as read) as dropped; indices must ascend.
void recordDropped(DroppedPoints& dropped, std::uint64_t index, const Eigen::Vector3d& xyz, Invalid kind);

// Keeps the first n values of each array but those at the ascending positions `drop`, in order;
// returns n − drop.size().
std::size_t removeEntries(const std::vector<double*>& arrays, std::size_t n,
                          const std::vector<std::size_t>& drop);

// Bytes of physical memory on this machine (used to refuse absurd point counts early).
std::uint64_t physicalMemoryBytes();

// Refuses a declared record count that the remaining bytes cannot back or that would need more
// memory than the machine has (`memoryPerRecord` bytes each once read).
void checkRecordCount(std::uint64_t count, std::uint64_t recordBytes, std::uint64_t bytesAvailable,
                      std::uint64_t memoryPerRecord, const std::string& stage, const std::string& name,
                      std::uint64_t offset);

// Reads exactly n bytes or throws "truncated" naming the offset reached.
void readExactly(std::istream& in, char* dst, std::size_t n, const std::string& stage,
                 const std::string& name, std::uint64_t offset, const std::string& what);

template <class T> T byteswapValue(T v) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  std::memcpy(&v, b, sizeof(T));
  return v;
}

// Value of type T at p, stored in little (or big) endian byte order.
template <class T> T loadLE(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  if constexpr (std::endian::native == std::endian::big && sizeof(T) > 1) v = byteswapValue(v);
  return v;
}

template <class T> T loadBE(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  if constexpr (std::endian::native == std::endian::little && sizeof(T) > 1) v = byteswapValue(v);
  return v;
}

template <class T> void storeLE(char* p, T v) {
  if constexpr (std::endian::native == std::endian::big && sizeof(T) > 1) v = byteswapValue(v);
  std::memcpy(p, &v, sizeof(T));
}

// Decodes one scalar of type t at p into a double.
double loadScalar(ScalarType t, const char* p, bool bigEndian);
// Encodes v as type t (little endian) at p; v is rounded and clamped for integer types.
void storeScalarLE(ScalarType t, double v, char* p);

// Resizes v to n values, first asking the kernel (Linux) to back the new storage with huge pages.
// A reader about to fill hundreds of MB would otherwise spend most of its time in 4 KiB page faults,
// which cost microseconds each on a virtual machine. Existing values are kept, new ones are zero.
void resizeForBulkFill(std::vector<double>& v, std::size_t n);
// The same for a vector that will be filled by push_back: capacity n, huge pages asked for.
void reserveForBulkFill(std::vector<double>& v, std::size_t n);

// ------------------------------------------------------------------------------- text headers and bodies

// '\r' counts as a blank so that CRLF headers and ascii bodies read like LF ones.
inline bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// The blank-separated words of a line.
std::vector<std::string_view> words(std::string_view line);

// Bounded, so that a hostile token cannot flood an error message.
std::string quote(std::string_view s);

// The lines of a text header, read one byte at a time so that the stream is left exactly where the
// data start. Line numbers count from 1, bytes from the start of the header.
class HeaderLines {
public:
  explicit HeaderLines(std::istream& in) : in_(in) {}
  // Reads the next line (without its '\n'); false at the end of the data or once `maxBytes` bytes of
  // header are read.
  bool next(std::uint64_t maxBytes);
  const std::string& line() const { return line_; }
  std::uint64_t bytes() const { return bytes_; } // read so far, through the last '\n'
  std::uint64_t lines() const { return lines_; } // the number of the last whole line read

private:
  std::istream& in_;
  std::string line_;
  std::uint64_t bytes_ = 0, lines_ = 0;
};

// The lines of an ascii body, read in large chunks; line numbers continue the header's. A line longer
// than 16 MiB is refused (stage: file: line N).
class LineSource {
public:
  LineSource(std::istream& in, std::uint64_t limit, std::uint64_t linesBefore, const std::string& stage,
             const std::string& name)
      : in_(in), stage_(stage), name_(name),
        buf_(std::max<std::size_t>(64, std::min<std::uint64_t>(limit, kChunkBytes))), unread_(limit),
        line_(linesBefore) {}

  // The next line that is not blank (without its newline); false at the end of the data.
  bool next(std::string_view& out) {
    for (;;) {
      const char* b = buf_.data() + pos_;
      const auto* nl = static_cast<const char*>(std::memchr(b + scanned_, '\n', len_ - pos_ - scanned_));
      if (nl || (eof_ && pos_ < len_)) {
        const std::size_t end = nl ? static_cast<std::size_t>(nl - buf_.data()) : len_;
        out = std::string_view(b, end - pos_);
        pos_ = nl ? end + 1 : len_;
        scanned_ = 0;
        ++line_;
        if (!std::all_of(out.begin(), out.end(), isBlank)) return true;
        continue;
      }
      if (eof_) return false;
      scanned_ = len_ - pos_;
      refill();
    }
  }
  std::uint64_t line() const { return line_; } // of the line last returned

private:
  static constexpr std::size_t kChunkBytes = 1 << 20, kMaxLineBytes = 16u << 20;
  void refill();

  std::istream& in_;
  const std::string &stage_, &name_;
  std::vector<char> buf_;
  std::size_t pos_ = 0, len_ = 0, scanned_ = 0;
  std::uint64_t unread_, line_;
  bool eof_ = false;
};

enum class Token { Value, End, Bad };

// Parses the number starting at the next non-blank of `text` from `pos` ("nan" and "inf" included).
inline Token nextNumber(std::string_view text, std::size_t& pos, double& v) {
  while (pos < text.size() && isBlank(text[pos])) ++pos;
  if (pos == text.size()) return Token::End;
  const char* b = text.data() + pos;
  const char* e = text.data() + text.size();
  if (*b == '+' && e - b > 1 && b[1] != '-') ++b; // from_chars refuses the '+' some writers emit
  const auto [p, ec] = std::from_chars(b, e, v);
  if (ec != std::errc() || (p != e && !isBlank(*p))) return Token::Bad;
  pos = static_cast<std::size_t>(p - text.data());
  return Token::Value;
}

// The token at the next non-blank of `text` from `pos`, quoted for a message.
std::string tokenAt(std::string_view text, std::size_t pos);

// What a binary file of the declared type would hold: floats rounded to float, integers rounded and
// clamped as the writer does, so that ascii and binary copies of a file read the same.
double asDeclared(ScalarType t, double v);

// Float32 only when float holds every coordinate exactly (floats, integers of at most 16 bits) and one
// is float; otherwise Float64, which is exact for every stored type, int32 and uint32 included.
ScalarType coordinateTypeOf(const std::array<ScalarType, 3>& t);

} // namespace pave::io
