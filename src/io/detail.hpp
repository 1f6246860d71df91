// Private helpers shared by the readers and writers in src/io/.
#pragma once

#include "pave/core.hpp"
#include "pave/io.hpp"

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <istream>
#include <string>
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

} // namespace pave::io
