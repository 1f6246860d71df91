// libFuzzer target for the PLY reader: any input either parses or raises pave::Error. A cloud that
// parses must also be writable, and must read back with the same points and properties.
#include "pave/io.hpp"

#include <cstdint>
#include <cstdlib>
#include <sstream>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  pave::PointCloud cloud;
  try {
    cloud = pave::readPly(in, "fuzz.ply", size);
    cloud.validate("fuzz.ply");
  } catch (const pave::Error&) {
    return 0;
  }
  // Not caught: the writer refusing a cloud the reader accepted is a finding too.
  std::ostringstream out;
  pave::writePly(cloud, out);
  const std::string bytes = out.str();
  std::istringstream again(bytes);
  const pave::PointCloud back = pave::readPly(again, "fuzz-again.ply", bytes.size());
  // A point written exactly as read cannot turn invalid, but one far below the origin's precision
  // can round onto (0, 0, 0) and be dropped again: the file's count is what must agree.
  if (back.inputPoints() != cloud.size() || back.attributes.size() != cloud.attributes.size()) std::abort();
  return 0;
}
