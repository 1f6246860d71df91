// Standard RANSAC plane deviation, the first baseline of the structured-light paper §3.3.2: "fits a
// dominant plane to the pavement point cloud and detects rutting regions as deviations from the
// fitted surface".
#include "pave/segment.hpp"

#include <cmath>

namespace pave {

PlaneDeviation planeDeviation(const PointCloud& cloud, const PlaneDeviationParams& params) {
  const Stopwatch started;
  if (!(params.depthThreshold >= 0) || !std::isfinite(params.depthThreshold))
    throw Error("plane deviation", {}, {}, "depthThreshold must be a non-negative number of metres");
  PlaneDeviation out;
  ReferenceParams ransac;
  ransac.model = SurfaceModel::Plane;
  ransac.distanceThreshold = params.distanceThreshold;
  ransac.maxIterations = params.maxIterations;
  ransac.confidence = params.confidence;
  ransac.scoreSample = params.scoreSample;
  ransac.fitSample = 0; // the least-squares fit on every inlier
  ransac.refitIterations = 1;
  ransac.seed = params.seed;
  ransac.maxAboveFraction = 1; // the plain RANSAC plane: the most inliers
  ransac.intact.reset();       // and nothing but the plane
  out.plane = fitReferenceSurface(pointsView(cloud), ransac);
  out.pointClass.assign(cloud.size(), DistressClass::Intact);
  const auto threshold = static_cast<float>(params.depthThreshold);
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (out.plane.depth[i] >= threshold) {
      out.pointClass[i] = DistressClass::Rut;
      ++out.rutPoints;
    }
  out.seconds = started.seconds();
  return out;
}

} // namespace pave
