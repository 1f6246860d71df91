// libFuzzer target for the LAS reader: any input either parses into a well-formed cloud or raises
// pave::Error. Any other exception, a crash, a sanitizer report, a hang or an out-of-memory is a
// finding; so is a parsed cloud that fails validate() (NaN coordinates, ragged attributes).
#include "pave/io.hpp"

#include <cstdint>
#include <sstream>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  pave::PointCloud cloud;
  try {
    cloud = pave::readLas(in, "fuzz.las", size);
  } catch (const pave::Error&) {
    return 0;
  }
  cloud.validate("fuzz.las"); // outside the try: throwing here aborts the run
  return 0;
}
