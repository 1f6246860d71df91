// Transverse profiles and rut depth (issue 5 item 4): profiles across the lane taken from a
// HeightGrid; rut depth per wheel path by the straightedge (ASTM E1703/E1703M, done on a measured
// profile; the 1.8 m straightedge of the LTPP transverse-profile indices, FHWA-RD-01-024) and by the
// wire line, a taut string over the whole profile (FHWA-RD-01-024; AASHTO R 48); interval summaries
// rated by the rutting severity bands of the Pavement Condition Index (ASTM D6433).
//
// Units: metres. Frame: a profile's stations u run across the lane, its heights z are up (take
// profiles from a levelled, z-up grid); positions run along the lane. Seen facing along the lane,
// u grows to the right, so the left wheel path has the smaller stations. Depths are vertical.
// Thread-safety: pure functions of their arguments, safe to call concurrently. transverseProfiles
// and profileRuts run in parallel on TBB's default arena; results do not depend on the thread count.
#pragma once

#include "pave/core.hpp"
#include "pave/severity.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

namespace pave {

// Heights sampled at stations across the lane.
struct TransverseProfile {
  double position = 0;   // m, along the lane from ProfileParams::origin
  std::vector<double> u; // m, stations across the lane, strictly increasing
  std::vector<double> z; // m, one height per station, NaN = no sample
};

struct ProfileParams {
  // The lane frame: world xy = origin + position·along + u·across, where across is `along` turned
  // 90° clockwise (along +y gives across +x). Any orientation; `along` is normalised here.
  std::optional<Eigen::Vector2d> origin;         // m, world xy; default the grid corner (x0, y0)
  Eigen::Vector2d along = Eigen::Vector2d(0, 1); // direction of the lane
  double spacing = 0.1;                          // m, between profiles, at whole multiples of it
  double step = 0; // m, between stations (at multiples of it) and band lines; 0 = the cell
  double band = 0; // m, length along the lane averaged into each profile; 0 = one line
};

// Profiles every `spacing` along the lane over the grid, each sampled by bilinear interpolation
// (HeightGrid::bilinear) as the mean over the band's lines; a station where a line of the band has
// no sample (off the grid, next to an empty cell) is NaN. Each profile is cut to its first and
// last sample; profiles without any are left out. Throws pave::Error for a zero or non-finite
// direction, spacing ≤ 0, step or band < 0, or more than 10⁹ samples.
std::vector<TransverseProfile> transverseProfiles(const HeightGrid& grid, const ProfileParams& params = {});

// Stations [begin, end] across the lane.
struct StationRange {
  double begin = 0, end = 0; // m
};

struct RutDepthParams {
  double straightedge = 1.8; // m, straightedge length (FHWA-RD-01-024: 1.8 m)
  // m, the widest gap between samples a straightedge may rest across (5 % of 1.8 m): a longer gap
  // splits the profile, and next to it, as at the profile's ends, the straightedge rests on the
  // shorter span that has data. The wire spans every gap.
  double maxGap = 0.09;
  // The wheel paths; nullopt: the left and the right half of the span of the samples.
  std::optional<StationRange> left, right;
};

// The rut depth in one wheel path.
struct RutDepth {
  double depth = std::numeric_limits<double>::quiet_NaN();   // m, ≥ 0; NaN: no sample in the path
  double station = std::numeric_limits<double>::quiet_NaN(); // m, the deepest point
  // m, the samples the straightedge (wire) rests on either side of the deepest point; both equal
  // `station` when that is itself the highest point around
  double supportLeft = std::numeric_limits<double>::quiet_NaN();
  double supportRight = std::numeric_limits<double>::quiet_NaN();

  bool measured() const { return !std::isnan(depth); }
};

struct WheelPathRuts {
  RutDepth left, right;
};

// Straightedge rut depth: the largest vertical distance from a straightedge of the given length,
// resting on two samples with no sample above it between them, down to a sample under it in the
// wheel path, over every position of the straightedge. Exact; O(n log² n) for n samples. Throws
// pave::Error for u and z of different lengths, u not finite and strictly increasing, z infinite,
// straightedge ≤ 0, maxGap < 0 or a wheel path with end < begin.
WheelPathRuts straightedgeRuts(const TransverseProfile& profile, const RutDepthParams& params = {});

// The wire line: the upper convex hull of the samples, held on the highest points like a taut
// string; its rut depth is the largest vertical distance from the wire down to a sample in the path.
struct Wire {
  std::vector<double> u, z; // m, the wire's vertices (samples), by station
  WheelPathRuts ruts;
};

// O(n); `straightedge` and `maxGap` play no part. Throws pave::Error for a bad profile or wheel
// path, as straightedgeRuts.
Wire wireRuts(const TransverseProfile& profile, const RutDepthParams& params = {});

// Both rut depths of one profile.
struct ProfileRuts {
  double position = 0; // m, along the lane
  WheelPathRuts straightedge, wire;
};

// straightedgeRuts and wireRuts of every profile, in parallel.
std::vector<ProfileRuts> profileRuts(std::span<const TransverseProfile> profiles,
                                     const RutDepthParams& params = {});

// PCI rutting severity (ASTM D6433, distress "rutting"; the US Army TM 5-623 alike), rated by the
// mean rut depth under a straightedge: L 6–13 mm (1/4–1/2 in), M > 13–25 mm, H > 25 mm. Below
// 6 mm the PCI records no rutting.
struct RutSeverityBands {
  double low = 0.006;      // m, least mean depth rated low
  double moderate = 0.013; // m, mean depths above this are moderate
  double high = 0.025;     // m, mean depths above this are high
};

Severity rutSeverity(double meanDepth, const RutSeverityBands& bands = {});

enum class RutMethod : std::uint8_t { Straightedge, Wire };

struct RutSummaryParams {
  double interval = 10; // m, along the lane; interval k holds positions in [k·interval, (k+1)·interval)
  RutSeverityBands bands;
  RutMethod severityFrom = RutMethod::Straightedge; // ASTM D6433 measures under a straightedge
};

// One wheel path over one interval.
struct WheelPathSummary {
  std::size_t count = 0; // profiles with both depths measured in this wheel path
  double meanStraightedge = std::numeric_limits<double>::quiet_NaN(); // m
  double maxStraightedge = std::numeric_limits<double>::quiet_NaN();  // m
  double meanWire = std::numeric_limits<double>::quiet_NaN();         // m
  double maxWire = std::numeric_limits<double>::quiet_NaN();          // m
  std::optional<Severity> severity; // from the mean depth; nullopt when count is 0
};

struct RutInterval {
  double begin = 0, end = 0; // m, along the lane
  std::size_t profiles = 0;  // profiles whose position falls in [begin, end)
  WheelPathSummary left, right;
};

// The intervals that hold at least one profile, by position. Throws pave::Error for an interval
// ≤ 0 or a position that is not finite.
std::vector<RutInterval> rutSummaries(std::span<const ProfileRuts> ruts, const RutSummaryParams& params = {});

} // namespace pave
