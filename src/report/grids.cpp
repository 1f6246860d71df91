// The height raster and the depth below the reference surface, in the input's coordinates.
#include "pave/report.hpp"

#include <tbb/parallel_for.h>

#include <cmath>

namespace pave {

namespace {

// A detection that kept no raster (a method without transverse profiles) is drawn from its input,
// levelled as the detection was.
HeightGrid gridOf(const PointCloud& input, const Detection& d) {
  if (!d.grid.empty()) return d.grid;
  if (input.empty()) return {};
  if (d.toLevelled.isApprox(Eigen::Affine3d::Identity())) return profileGrid(input);
  PointCloud levelled = transformed(input, d.toLevelled);
  levelled.setOrigin(d.origin);
  return profileGrid(levelled);
}

// The detection's reference surface, or, when its method has none (no inliers), a plane fitted to the
// grid's cells by RANSAC as detect's (fit–reject–refit), in the same local frame.
ReferenceSurface referenceOf(const Detection& d, const HeightGrid& g) {
  if (d.segmentation.reference.inliers > 0) return d.segmentation.reference;
  std::vector<double> x, y, z;
  // at most about 200 000 cells, evenly spread
  const int step = std::max(1, static_cast<int>(std::sqrt(g.z.size() / 200000.0)));
  for (int r = 0; r < g.rows; r += step)
    for (int c = 0; c < g.cols; c += step)
      if (g.filled(r, c)) {
        const Eigen::Vector2d p = g.cellCentre(r, c) - d.origin.head<2>();
        x.push_back(p.x());
        y.push_back(p.y());
        z.push_back(g.at(r, c));
      }
  if (x.size() < 3) return {};
  return fitReferenceSurface(PointsView{x, y, z});
}

} // namespace

ReportGrids reportGrids(const PointCloud& input, const Detection& d) {
  ReportGrids out;
  out.levelled = !d.toLevelled.isApprox(Eigen::Affine3d::Identity());
  const HeightGrid g = gridOf(input, d);
  const ReferenceSurface ref = referenceOf(d, g);
  out.fittedReference = d.segmentation.reference.inliers == 0;
  out.height = g;
  out.depth = g;
  tbb::parallel_for(0, g.rows, [&](int r) {
    for (int c = 0; c < g.cols; ++c) {
      const float z = g.at(r, c); // local
      if (std::isnan(z)) continue;
      const Eigen::Vector2d local = g.cellCentre(r, c) - d.origin.head<2>();
      out.height.at(r, c) = static_cast<float>(d.origin.z() + z);
      out.depth.at(r, c) =
          ref.coefficients.size() > 0 ? static_cast<float>(ref.height(local.x(), local.y()) - z) : NAN;
    }
  });
  return out;
}

} // namespace pave
