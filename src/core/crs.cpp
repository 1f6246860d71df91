// A CRS's linear units, as GDAL reads the CRS.
#include "pave/core.hpp"

#include <cpl_conv.h>
#include <cpl_error.h>
#include <ogr_spatialref.h>

#include <mutex>
#include <optional>

namespace pave {

namespace {

// EPSG's units of length that GeoTIFF's unit keys name in practice (factors from the EPSG dataset);
// nullopt for any other code, 32767 ("user-defined") included.
std::optional<double> epsgLengthUnit(int code) {
  switch (code) {
  case 9001: return 1;             // metre
  case 9002: return 0.3048;        // foot
  case 9003: return 1200.0 / 3937; // US survey foot
  case 9005: return 0.3047972654;  // Clarke's foot
  case 9014: return 1.8288;        // fathom
  case 9030: return 1852;          // nautical mile
  case 9036: return 1000;          // kilometre
  default: return std::nullopt;
  }
}

// The unit of the CRS's vertical part, when it has one. Read as a CRS of its own: GetLinearUnits gives
// the US survey foot as 1200/3937 exactly, as it does for the horizontal part, where
// GetTargetLinearUnits("VERT_CS") gives the WKT's rounded 0.304800609601219.
std::optional<double> verticalUnitOf(const OGRSpatialReference& srs) {
  const OGR_SRSNode* node = srs.GetAttrNode("VERT_CS");
  if (!node) return std::nullopt;
  char* wkt = nullptr;
  if (node->exportToWkt(&wkt) != OGRERR_NONE) return std::nullopt;
  OGRSpatialReference vertical;
  const OGRErr err = vertical.importFromWkt(wkt);
  CPLFree(wkt);
  if (err != OGRERR_NONE) return std::nullopt;
  return vertical.GetLinearUnits();
}

} // namespace

bool setCrsUnits(Crs& crs, const CrsUnitCodes& stated) {
  std::optional<double> horizontal, vertical;
  bool read = false;
  {
    static std::mutex once; // GDAL's PROJ context set-up is not thread-safe (as synth's epsgWkt says)
    const std::lock_guard<std::mutex> lock(once);
    CPLPushErrorHandler(CPLQuietErrorHandler);
    OGRSpatialReference srs;
    read = (!crs.wkt.empty() && srs.importFromWkt(crs.wkt.c_str()) == OGRERR_NONE) ||
           (crs.epsg != 0 && srs.importFromEPSG(crs.epsg) == OGRERR_NONE);
    if (read) {
      // A geographic CRS's horizontal unit is an angle: its x and y keep 1.
      if (srs.IsProjected() || srs.IsLocal() || srs.IsGeocentric()) horizontal = srs.GetLinearUnits();
      vertical = verticalUnitOf(srs);
    }
    OGRSpatialReference verticalCrs;
    if (stated.verticalCrs != 0 && verticalCrs.importFromEPSG(stated.verticalCrs) == OGRERR_NONE &&
        verticalCrs.IsVertical())
      vertical = verticalCrs.GetLinearUnits();
    CPLPopErrorHandler();
  }
  if (const auto u = epsgLengthUnit(stated.horizontalUnit)) horizontal = u;
  if (const auto u = epsgLengthUnit(stated.verticalUnit)) vertical = u;
  crs.horizontalUnit = horizontal.value_or(1);
  crs.verticalUnit = vertical.value_or(crs.horizontalUnit);
  return read;
}

} // namespace pave
