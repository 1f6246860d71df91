#include "pave/severity.hpp"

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

} // namespace pave
