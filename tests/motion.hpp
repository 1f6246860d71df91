// A rigid motion from yaw (about z), roll (about x), pitch (about y), then a translation; radians, metres.
#pragma once

#include "pave/core.hpp"

namespace pave::test {

inline RigidTransform motion(double yaw, double roll, double pitch, const Eigen::Vector3d& t) {
  RigidTransform T = RigidTransform::Identity();
  T.rotate(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
           Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()) *
           Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()));
  T.pretranslate(t);
  return T;
}

} // namespace pave::test
