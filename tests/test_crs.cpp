// A CRS's linear units as GDAL reads it, against the unit factors the EPSG dataset publishes (foot
// 0.3048 m, US survey foot 1200/3937 m): state planes in feet, UTM in metres, compound CRSs with a
// vertical part in US survey feet, EPSG codes alone, geographic CRSs, units stated beside the CRS.
#include "pave/core.hpp"

#include "wkt.hpp"

#include <gtest/gtest.h>

#include <string>

namespace {

using pave::Crs;
using pave::CrsUnitCodes;

constexpr double kFoot = 0.3048, kUsFoot = 1200.0 / 3937.0;

// OGC WKT 1 of EPSG:2994, NAD83(HARN) / Oregon GIC Lambert (ft), as GDAL 3.6 writes it.
const std::string kOregonFeetWkt =
    R"wkt(PROJCS["NAD83(HARN) / Oregon GIC Lambert (ft)",GEOGCS["NAD83(HARN)",DATUM["NAD83_High_Accuracy_Reference_Network",)wkt"
    R"wkt(SPHEROID["GRS 1980",6378137,298.257222101,AUTHORITY["EPSG","7019"]],AUTHORITY["EPSG","6152"]],)wkt"
    R"wkt(PRIMEM["Greenwich",0,AUTHORITY["EPSG","8901"]],UNIT["degree",0.0174532925199433,AUTHORITY["EPSG","9122"]],)wkt"
    R"wkt(AUTHORITY["EPSG","4152"]],PROJECTION["Lambert_Conformal_Conic_2SP"],PARAMETER["latitude_of_origin",41.75],)wkt"
    R"wkt(PARAMETER["central_meridian",-120.5],PARAMETER["standard_parallel_1",43],PARAMETER["standard_parallel_2",45.5],)wkt"
    R"wkt(PARAMETER["false_easting",1312335.958],PARAMETER["false_northing",0],UNIT["foot",0.3048,AUTHORITY["EPSG","9002"]],)wkt"
    R"wkt(AXIS["Easting",EAST],AXIS["Northing",NORTH],AUTHORITY["EPSG","2994"]])wkt";

// EPSG:2903, NAD83(HARN) / New Mexico Central (ftUS).
const std::string kNewMexicoUsFeetWkt =
    R"wkt(PROJCS["NAD83(HARN) / New Mexico Central (ftUS)",GEOGCS["NAD83(HARN)",DATUM["NAD83_High_Accuracy_Reference_Network",)wkt"
    R"wkt(SPHEROID["GRS 1980",6378137,298.257222101,AUTHORITY["EPSG","7019"]],AUTHORITY["EPSG","6152"]],)wkt"
    R"wkt(PRIMEM["Greenwich",0,AUTHORITY["EPSG","8901"]],UNIT["degree",0.0174532925199433,AUTHORITY["EPSG","9122"]],)wkt"
    R"wkt(AUTHORITY["EPSG","4152"]],PROJECTION["Transverse_Mercator"],PARAMETER["latitude_of_origin",31],)wkt"
    R"wkt(PARAMETER["central_meridian",-106.25],PARAMETER["scale_factor",0.9999],PARAMETER["false_easting",1640416.667],)wkt"
    R"wkt(PARAMETER["false_northing",0],UNIT["US survey foot",0.304800609601219,AUTHORITY["EPSG","9003"]],)wkt"
    R"wkt(AXIS["Easting",EAST],AXIS["Northing",NORTH],AUTHORITY["EPSG","2903"]])wkt";

using pave::test::kUtm33nWkt;

// EPSG:6360, NAVD88 height (ftUS).
const std::string kNavd88UsFeetWkt =
    R"wkt(VERT_CS["NAVD88 height (ftUS)",VERT_DATUM["North American Vertical Datum 1988",2005,AUTHORITY["EPSG","5103"]],)wkt"
    R"wkt(UNIT["US survey foot",0.304800609601219,AUTHORITY["EPSG","9003"]],AXIS["Gravity-related height",UP],)wkt"
    R"wkt(AUTHORITY["EPSG","6360"]])wkt";

Crs wkt(const std::string& text) {
  Crs c;
  c.wkt = text;
  return c;
}

Crs epsg(int code) {
  Crs c;
  c.epsg = code;
  return c;
}

CrsUnitCodes stated(int horizontalUnit, int verticalCrs, int verticalUnit) {
  CrsUnitCodes u;
  u.horizontalUnit = horizontalUnit;
  u.verticalCrs = verticalCrs;
  u.verticalUnit = verticalUnit;
  return u;
}

Crs unitsOf(Crs crs, const CrsUnitCodes& codes = {}, bool read = true) {
  EXPECT_EQ(pave::setCrsUnits(crs, codes), read) << crs.wkt.substr(0, 60) << " EPSG:" << crs.epsg;
  return crs;
}

} // namespace

TEST(CrsUnits, StatePlaneInInternationalFeetIsAFootHorizontallyAndVertically) {
  const Crs c = unitsOf(wkt(kOregonFeetWkt));
  EXPECT_EQ(c.horizontalUnit, kFoot);
  EXPECT_EQ(c.verticalUnit, kFoot); // no vertical CRS stated: z in the horizontal unit
}

TEST(CrsUnits, StatePlaneInUsSurveyFeetIs1200Over3937) {
  const Crs c = unitsOf(wkt(kNewMexicoUsFeetWkt));
  EXPECT_DOUBLE_EQ(c.horizontalUnit, kUsFoot);
  EXPECT_EQ(c.verticalUnit, c.horizontalUnit);
}

TEST(CrsUnits, UtmIsInMetres) {
  const Crs c = unitsOf(wkt(kUtm33nWkt));
  EXPECT_EQ(c.horizontalUnit, 1);
  EXPECT_EQ(c.verticalUnit, 1);
}

TEST(CrsUnits, CompoundCrsTakesTheUnitOfItsVerticalPart) {
  // UTM in metres over NAVD88 heights in US survey feet: z differs from x and y.
  const Crs mixed = unitsOf(
      wkt("COMPD_CS[\"UTM 33N + NAVD88 height (ftUS)\"," + kUtm33nWkt + "," + kNavd88UsFeetWkt + "]"));
  EXPECT_EQ(mixed.horizontalUnit, 1);
  EXPECT_DOUBLE_EQ(mixed.verticalUnit, kUsFoot);
  // The state plane in US survey feet over the same heights: one unit, read alike for both parts.
  const Crs feet =
      unitsOf(wkt("COMPD_CS[\"NAD83(HARN) / New Mexico Central (ftUS) + NAVD88 height (ftUS)\"," +
                  kNewMexicoUsFeetWkt + "," + kNavd88UsFeetWkt + "]"));
  EXPECT_DOUBLE_EQ(feet.horizontalUnit, kUsFoot);
  EXPECT_EQ(feet.verticalUnit, feet.horizontalUnit);
}

TEST(CrsUnits, EpsgCodeAloneIsLookedUpInGdalsDatabase) {
  EXPECT_EQ(unitsOf(epsg(2994)).horizontalUnit, kFoot);
  EXPECT_DOUBLE_EQ(unitsOf(epsg(2903)).verticalUnit, kUsFoot);
  EXPECT_EQ(unitsOf(epsg(32104)).horizontalUnit, 1);    // NAD83 / Nebraska: a state plane in metres
  EXPECT_EQ(unitsOf(epsg(6557)).horizontalUnit, kFoot); // NAD83(2011) / Oregon GIC Lambert (ft)
}

TEST(CrsUnits, GeographicKeepsOneAndUnknownOrUnreadableCrsKeepOne) {
  const Crs wgs84 = unitsOf(epsg(4326));
  EXPECT_EQ(wgs84.horizontalUnit, 1);
  EXPECT_EQ(wgs84.verticalUnit, 1);
  const Crs heightsInFeet = unitsOf(epsg(0), stated(0, 6360, 0), false); // heights stated alone
  EXPECT_EQ(heightsInFeet.horizontalUnit, 1);
  EXPECT_DOUBLE_EQ(heightsInFeet.verticalUnit, kUsFoot);
  Crs stale = wkt("not a CRS");
  stale.horizontalUnit = stale.verticalUnit = 5;
  EXPECT_FALSE(pave::setCrsUnits(stale));
  EXPECT_EQ(stale.horizontalUnit, 1);
  EXPECT_EQ(stale.verticalUnit, 1);
  EXPECT_EQ(unitsOf({}, {}, false).horizontalUnit, 1);
}

// GeoTIFF keys may state units beside (or instead of) an EPSG CRS.
TEST(CrsUnits, StatedUnitsOverrideTheCrsAndAVerticalCrsGivesZ) {
  const Crs metresUp = unitsOf(epsg(2994), stated(0, 0, 9001));
  EXPECT_EQ(metresUp.horizontalUnit, kFoot);
  EXPECT_EQ(metresUp.verticalUnit, 1);
  const Crs userDefined = unitsOf({}, stated(9002, 0, 0), false); // ProjectedCSType 32767
  EXPECT_EQ(userDefined.horizontalUnit, kFoot);
  EXPECT_EQ(userDefined.verticalUnit, kFoot);
  const Crs utmOverNavd88 = unitsOf(epsg(32633), stated(0, 6360, 0));
  EXPECT_EQ(utmOverNavd88.horizontalUnit, 1);
  EXPECT_DOUBLE_EQ(utmOverNavd88.verticalUnit, kUsFoot);
  const Crs unknownCodes = unitsOf(epsg(2994), stated(32767, 1, 7));
  EXPECT_EQ(unknownCodes.horizontalUnit, kFoot);
  EXPECT_EQ(unknownCodes.verticalUnit, kFoot);
}
