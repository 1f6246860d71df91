// libFuzzer target for the XYZ/TXT/CSV reader: any input either parses or raises pave::Error.
#include "pave/io.hpp"

#include <cstdint>
#include <sstream>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const pave::PointCloud cloud = pave::readXyz(in, "fuzz.xyz", size);
    cloud.validate("fuzz.xyz");
  } catch (const pave::Error&) {
  }
  return 0;
}
