// Results' local coordinates (the levelled frame, world = Detection::origin + local) back to the
// input's own coordinates, as REPORT.json gives them.
#pragma once

#include "pave/pipeline.hpp"

#include <vector>

namespace pave::report {

inline Eigen::Vector3d toInput(const Detection& d, const Eigen::Vector3d& local) {
  return d.toLevelled.inverse() * (d.origin + local);
}

// A distress outline in the input's coordinates, each vertex on the reference surface.
inline std::vector<Eigen::Vector3d> outlineInInput(const Detection& d, const Distress& x) {
  std::vector<Eigen::Vector3d> out;
  for (const Eigen::Vector2d& q : x.polygon)
    out.push_back(toInput(d, {q.x(), q.y(), d.segmentation.reference.height(q.x(), q.y())}));
  return out;
}

// The same outline in the results' world xy (the frame of Detection::grid and the pictures).
inline std::vector<Eigen::Vector2d> outlineInGrid(const Detection& d, const Distress& x) {
  std::vector<Eigen::Vector2d> out;
  for (const Eigen::Vector2d& q : x.polygon) out.push_back(d.origin.head<2>() + q);
  return out;
}

inline Severity severityOf(const Detection& d, std::size_t k) {
  return k < d.severity.size() ? d.severity[k] : Severity::None;
}

} // namespace pave::report
