// The levelling rotation: a normal taken onto +z.
#include "pave/geometry.hpp"

#include <Eigen/Geometry>

namespace pave {

Eigen::Matrix3d rotationToZ(const Eigen::Vector3d& up) {
  return Eigen::Quaterniond::FromTwoVectors(up, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

} // namespace pave
