// libFuzzer target for the PCD reader: any input either parses or raises pave::Error, and a cloud that
// parses is valid and accounts for every point the file holds.
#include "pave/io.hpp"

#include <cstdint>
#include <cstdlib>
#include <sstream>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const pave::PointCloud cloud = pave::readPcd(in, "fuzz.pcd", size);
    cloud.validate("fuzz.pcd");
    const pave::DroppedPoints& d = cloud.dropped;
    if (d.nonFinite + d.zero != d.count() || d.xyz.size() != d.count()) std::abort();
  } catch (const pave::Error&) {
  }
  return 0;
}
