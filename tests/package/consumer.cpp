#include <pave/io.hpp>

#include <sstream>

int main() {
  pave::PointCloud cloud;
  cloud.push_back(1, 2, 3);
  std::stringstream s;
  pave::writeXyz(cloud, s);
  return pave::readXyz(s, "memory", s.str().size()).size() == 1 ? 0 : 1;
}
