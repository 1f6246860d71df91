// Distress severity as pavement engineers rate it.
//
// Ruts: ASTM D6433 (PCI) rutting bands on the mean rut depth (pave::rutSeverity, profile.hpp,
// None below 6 mm).
// Potholes: LTPP Distress Identification Manual (FHWA-HRT-13-092), by maximum depth: low ≤ 25 mm,
// moderate > 25–50 mm, high > 50 mm. Cracks: LTPP, by mean width: low ≤ 6 mm, moderate > 6–19 mm,
// high > 19 mm. Units: metres. Thread-safe: pure functions.
#pragma once

#include <cstdint>
#include <string_view>

namespace pave {

enum class Severity : std::uint8_t { None, Low, Moderate, High };

std::string_view severityName(Severity s); // "none", "low", "moderate", "high"

struct PotholeSeverityBands {
  double moderate = 0.025; // m, max depths above this are moderate
  double high = 0.050;     // m, max depths above this are high
};
Severity potholeSeverity(double maxDepth, const PotholeSeverityBands& bands = {});

struct CrackSeverityBands {
  double moderate = 0.006; // m, mean widths above this are moderate
  double high = 0.019;     // m, mean widths above this are high
};
Severity crackSeverity(double width, const CrackSeverityBands& bands = {});

// ASTM D6433 pothole severity from the max depth and the diameter (Table: depth 13–25, 25–50, > 50 mm ×
// diameter 100–200, 200–450, 450–750 mm). A pothole wider than 750 mm rates medium up to 25 mm deep
// and high beyond; None below 13 mm deep or 100 mm across (not a pothole by D6433).
Severity potholeSeverityAstm(double maxDepth, double diameter);

} // namespace pave
