#include "detail.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <unistd.h>

#ifdef __linux__
#include <sys/mman.h>
#endif

namespace pave::io {

std::uint64_t physicalMemoryBytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), pageSize = ::sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || pageSize <= 0) return std::uint64_t{1} << 34;
  return static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(pageSize);
}

void checkRecordCount(std::uint64_t count, std::uint64_t recordBytes, std::uint64_t bytesAvailable,
                      std::uint64_t memoryPerRecord, const std::string& stage, const std::string& name,
                      std::uint64_t offset) {
  if (recordBytes > 0 && count > bytesAvailable / recordBytes)
    throw Error(stage, name, bytePlace(offset),
                "header declares " + std::to_string(count) + " points of " + std::to_string(recordBytes) +
                    " bytes but only " + std::to_string(bytesAvailable) + " bytes follow (truncated file?)");
  const std::uint64_t memory = physicalMemoryBytes();
  if (memoryPerRecord > 0 && count > memory / memoryPerRecord)
    throw Error(stage, name, bytePlace(offset),
                "header declares " + std::to_string(count) + " points, which would need more than the " +
                    std::to_string(memory >> 20) + " MiB of memory this machine has");
}

std::string invalidMessage(const std::string& what, Invalid kind) {
  return what + (kind == Invalid::Zero ? " is at (0, 0, 0), a sensor's \"no return\""
                                       : " has a NaN or infinite coordinate");
}

void recordDropped(DroppedPoints& dropped, std::uint64_t index, const Eigen::Vector3d& xyz, Invalid kind) {
  ++(kind == Invalid::Zero ? dropped.zero : dropped.nonFinite);
  dropped.index.push_back(index);
  dropped.xyz.push_back(xyz);
}

std::size_t removeEntries(const std::vector<double*>& arrays, std::size_t n,
                          const std::vector<std::size_t>& drop) {
  if (drop.empty()) return n;
  for (double* a : arrays) {
    std::size_t out = drop.front();
    for (std::size_t d = 0; d < drop.size(); ++d) {
      const std::size_t end = d + 1 < drop.size() ? drop[d + 1] : n;
      for (std::size_t i = drop[d] + 1; i < end; ++i) a[out++] = a[i];
    }
  }
  return n - drop.size();
}

void readExactly(std::istream& in, char* dst, std::size_t n, const std::string& stage,
                 const std::string& name, std::uint64_t offset, const std::string& what) {
  in.read(dst, static_cast<std::streamsize>(n));
  const auto got = static_cast<std::uint64_t>(in.gcount());
  if (got != n)
    throw Error(stage, name, bytePlace(offset + got), "file ends inside " + what + " (truncated file?)");
}

double loadScalar(ScalarType t, const char* p, bool big) {
  switch (t) {
  case ScalarType::Int8: return static_cast<std::int8_t>(*p);
  case ScalarType::UInt8: return static_cast<std::uint8_t>(*p);
  case ScalarType::Int16: return big ? loadBE<std::int16_t>(p) : loadLE<std::int16_t>(p);
  case ScalarType::UInt16: return big ? loadBE<std::uint16_t>(p) : loadLE<std::uint16_t>(p);
  case ScalarType::Int32: return big ? loadBE<std::int32_t>(p) : loadLE<std::int32_t>(p);
  case ScalarType::UInt32: return big ? loadBE<std::uint32_t>(p) : loadLE<std::uint32_t>(p);
  case ScalarType::Int64: return static_cast<double>(big ? loadBE<std::int64_t>(p) : loadLE<std::int64_t>(p));
  case ScalarType::UInt64:
    return static_cast<double>(big ? loadBE<std::uint64_t>(p) : loadLE<std::uint64_t>(p));
  case ScalarType::Float32: return big ? loadBE<float>(p) : loadLE<float>(p);
  case ScalarType::Float64: return big ? loadBE<double>(p) : loadLE<double>(p);
  }
  return 0;
}

namespace {
template <class I> I toIntegral(double v) {
  if (std::isnan(v)) return 0;
  const double r = std::round(v);
  constexpr double lo = static_cast<double>(std::numeric_limits<I>::lowest());
  constexpr double hi = static_cast<double>(std::numeric_limits<I>::max());
  if (r <= lo) return std::numeric_limits<I>::lowest();
  if (r >= hi) return std::numeric_limits<I>::max();
  return static_cast<I>(r);
}
} // namespace

void storeScalarLE(ScalarType t, double v, char* p) {
  switch (t) {
  case ScalarType::Int8: storeLE(p, toIntegral<std::int8_t>(v)); break;
  case ScalarType::UInt8: storeLE(p, toIntegral<std::uint8_t>(v)); break;
  case ScalarType::Int16: storeLE(p, toIntegral<std::int16_t>(v)); break;
  case ScalarType::UInt16: storeLE(p, toIntegral<std::uint16_t>(v)); break;
  case ScalarType::Int32: storeLE(p, toIntegral<std::int32_t>(v)); break;
  case ScalarType::UInt32: storeLE(p, toIntegral<std::uint32_t>(v)); break;
  case ScalarType::Int64: storeLE(p, toIntegral<std::int64_t>(v)); break;
  case ScalarType::UInt64: storeLE(p, toIntegral<std::uint64_t>(v)); break;
  case ScalarType::Float32: storeLE(p, static_cast<float>(v)); break;
  case ScalarType::Float64: storeLE(p, v); break;
  }
}

void reserveForBulkFill(std::vector<double>& v, std::size_t n) {
  if (n > v.capacity()) {
    v.reserve(n);
#ifdef __linux__
    // Only the huge-page-aligned interior: the allocation's edges may share pages with other data.
    constexpr std::uintptr_t huge = std::uintptr_t{2} << 20;
    const auto begin = (reinterpret_cast<std::uintptr_t>(v.data()) + huge - 1) & ~(huge - 1);
    const auto end = reinterpret_cast<std::uintptr_t>(v.data() + v.capacity()) & ~(huge - 1);
    if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE); // a hint only
#endif
  }
}

void resizeForBulkFill(std::vector<double>& v, std::size_t n) {
  reserveForBulkFill(v, n);
  v.resize(n);
}

std::vector<std::string_view> words(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && isBlank(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !isBlank(line[i])) ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

std::string quote(std::string_view s) {
  std::string out(1, '\'');
  out.append(s.substr(0, 40)).append(s.size() > 40 ? "...'" : "'");
  return out;
}

bool HeaderLines::next(std::uint64_t maxBytes) {
  line_.clear();
  while (bytes_ < maxBytes) {
    const auto c = in_.get();
    if (c == std::char_traits<char>::eof()) return false;
    ++bytes_;
    if (c == '\n') return ++lines_, true;
    line_.push_back(static_cast<char>(c));
  }
  return false;
}

void LineSource::refill() {
  std::memmove(buf_.data(), buf_.data() + pos_, len_ - pos_);
  len_ -= pos_;
  pos_ = 0;
  if (len_ == buf_.size()) {
    if (buf_.size() >= kMaxLineBytes)
      throw Error(stage_, name_, linePlace(line_ + 1), "line is longer than 16 MiB");
    buf_.resize(std::min(buf_.size() * 2, kMaxLineBytes));
  }
  const auto want = static_cast<std::size_t>(std::min<std::uint64_t>(buf_.size() - len_, unread_));
  in_.read(buf_.data() + len_, static_cast<std::streamsize>(want));
  const auto got = static_cast<std::size_t>(in_.gcount());
  len_ += got;
  unread_ -= got;
  if (got < want || unread_ == 0) eof_ = true;
}

std::string tokenAt(std::string_view text, std::size_t pos) {
  while (pos < text.size() && isBlank(text[pos])) ++pos;
  std::size_t end = pos;
  while (end < text.size() && !isBlank(text[end])) ++end;
  return quote(text.substr(pos, end - pos));
}

double asDeclared(ScalarType t, double v) {
  if (t == ScalarType::Float64) return v;
  if (t == ScalarType::Float32) return static_cast<float>(v);
  char bytes[8];
  storeScalarLE(t, v, bytes);
  return loadScalar(t, bytes, false);
}

ScalarType coordinateTypeOf(const std::array<ScalarType, 3>& t) {
  const auto fitsFloat = [](ScalarType s) {
    return s == ScalarType::Float32 || (isIntegral(s) && scalarTypeSize(s) <= 2);
  };
  const bool anyFloat = std::find(t.begin(), t.end(), ScalarType::Float32) != t.end();
  return anyFloat && std::all_of(t.begin(), t.end(), fitsFloat) ? ScalarType::Float32 : ScalarType::Float64;
}

} // namespace pave::io
