// Pair registration inside the stitch (pave/registration.hpp): a frame of the sweep as the stages see it,
// and the registration of one frame onto its predecessor (pair.cpp). The sweep and the section
// merge are stitch.cpp's.
#pragma once

#include "pave/registration.hpp"

#include <optional>

namespace pave::stitch {

// One frame of the sweep, levelled, rasterised and described for its registration.
struct Frame {
  Levelling levelling;
  PointCloud cloud; // levelled
  Raster raster;
  double noiseFloor = 0; // m, of raster.grid (pave::noiseFloor)
  GridPyramid pyramid;   // of raster.grid, at StitchParams::icp's factors
  CellPoints points; // of cloud by raster's cells: the fit's last refinement (RegistrationMethod::Wavelet)
  HeightGrid bands;  // correlationBands of its texture features (these are dropped once described)
  FrameFeatures features;
  FpfhFrame fpfh;              // RegistrationMethod::Fpfh
  std::optional<CoverRim> rim; // StitchParams::coverRims
};

// `source` (frame i) onto `target` (frame i − 1): a coarse estimate (both cover rims, wavelet
// feature matches, the dense correlation of the band images; or the method's baseline) refined by
// point-to-plane ICP, and judged.
PairRegistration registerPair(const Frame& source, const Frame& target, const StitchParams& p,
                              StageTimes& times);

} // namespace pave::stitch
