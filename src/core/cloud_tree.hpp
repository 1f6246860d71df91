// A nanoflann k-d tree over a point cloud's local coordinates (structure of arrays, no copy), the
// one adaptor the modules that search a cloud's 3-D neighbours share. Private to the library.
//
// Units: the cloud's local coordinates (metres). Queries on a built tree are thread-safe.
#pragma once

#include "pave/core.hpp"

#include <nanoflann.hpp>

#include <cstddef>
#include <cstdint>

namespace pave::detail {

// nanoflann's dataset concept over a cloud's local coordinates; the cloud must outlive it.
struct CloudSet {
  const PointCloud* cloud;
  std::size_t kdtree_get_point_count() const { return cloud->size(); }
  double kdtree_get_pt(std::size_t i, std::size_t d) const {
    return d == 0 ? cloud->x[i] : d == 1 ? cloud->y[i] : cloud->z[i];
  }
  template <class B> bool kdtree_get_bbox(B&) const { return false; }
};

// Squared Euclidean distances, 32-bit point indices.
using CloudTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, CloudSet, double>,
                                                      CloudSet, 3, std::uint32_t>;

} // namespace pave::detail
