// Private to src/synth/: the pieces of the truth documents and files that every generator writes.
#pragma once

#include "pave/synth.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace pave::synth::detail {

nlohmann::json vec(const Eigen::Vector2d& v);
nlohmann::json vec(const Eigen::Vector3d& v);
nlohmann::json matrix(const RigidTransform& T); // 4 × 4, row by row
nlohmann::json matrix(const Eigen::Affine3d& T);
nlohmann::json polyline(const std::vector<Eigen::Vector2d>& pts);
// A distress's measures, positions mapped by `T` (identity for the lane frame; road → CRS for a road),
// with its shape's parameters (in the surface's own frame).
nlohmann::json distressJson(const SurfaceParams& p, const DistressTruth& t, const RigidTransform& T);
// Manholes and markings, positions mapped by T; `every` adds what the frames' and roads' documents do not
// hold (cover shape and pattern, rib line and angle, a marking's edge and smoothing).
nlohmann::json featuresJson(const SurfaceParams& p, const Eigen::Affine3d& T, bool every = false);
// The surface's slopes, sag, swell (waves and bumps), footprint depth and texture.
nlohmann::json surfaceJson(const SurfaceParams& p);
nlohmann::json textureJson(const TextureParams& t);
// {"intact": n, "rut": n, ...} over per-point classes.
nlohmann::json classCounts(const std::vector<double>& cls);
nlohmann::json classCounts(const std::vector<PointClass>& cls);

void writeText(const std::filesystem::path& file, const std::string& text); // atomically
void makeDir(const std::filesystem::path& dir); // throws pave::Error when it cannot

} // namespace pave::synth::detail
