#include "pave/measure.hpp"

namespace pave {

std::string_view severityName(Severity s) {
  switch (s) {
  case Severity::None: return "none";
  case Severity::Low: return "low";
  case Severity::Moderate: return "moderate";
  case Severity::High: return "high";
  }
  return "none";
}

Severity potholeSeverity(double maxDepth, const PotholeSeverityBands& b) {
  return maxDepth > b.high ? Severity::High : maxDepth > b.moderate ? Severity::Moderate : Severity::Low;
}

Severity crackSeverity(double width, const CrackSeverityBands& b) {
  return width > b.high ? Severity::High : width > b.moderate ? Severity::Moderate : Severity::Low;
}

Severity potholeSeverityAstm(double d, double diameter) {
  if (d < 0.013 || diameter < 0.1) return Severity::None;
  if (diameter > 0.75) return d <= 0.025 ? Severity::Moderate : Severity::High;
  const int row = d <= 0.025 ? 0 : d <= 0.05 ? 1 : 2;
  const int col = diameter <= 0.2 ? 0 : diameter <= 0.45 ? 1 : 2;
  static constexpr Severity table[3][3] = {{Severity::Low, Severity::Low, Severity::Moderate},
                                           {Severity::Low, Severity::Moderate, Severity::High},
                                           {Severity::Moderate, Severity::Moderate, Severity::High}};
  return table[row][col];
}

Severity rutSeverity(double meanDepth, const RutSeverityBands& bands) {
  if (!(meanDepth >= bands.low)) return Severity::None;
  if (meanDepth <= bands.moderate) return Severity::Low;
  if (meanDepth <= bands.high) return Severity::Moderate;
  return Severity::High;
}

} // namespace pave
