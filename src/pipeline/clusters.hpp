// Private to the pipeline (src/pipeline/*.cpp): the stage both detection methods share after
// DBSCAN: every cluster measured and classed, crack pieces linked, the points labelled.
#pragma once

#include "pave/measure.hpp"
#include "pave/pipeline.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace pave::detail {

// `candidates`: the candidates' point indices (ascending); `labels`: their DBSCAN labels (0 … k − 1
// or kNoise). Fills seg.distresses (ids 1, 2, … in cluster order, linked cracks where their first
// piece was), seg.rejected, seg.pointClass and seg.pointDistress (sized by the caller, every road
// point Intact, others NotRoad).
void measureClusters(const DistressScene& scene, std::span<const std::uint32_t> candidates,
                     std::span<const int> labels, int clusters, const MeasureParams& params,
                     RutSegmentation& seg);

} // namespace pave::detail
