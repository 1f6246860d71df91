// CRS definitions the tests share, as GDAL 3.6 writes them (OGC WKT 1).
#pragma once

#include <string>

namespace pave::test {

// EPSG:32633, WGS 84 / UTM zone 33N.
inline const std::string kUtm33nWkt =
    R"wkt(PROJCS["WGS 84 / UTM zone 33N",GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563,)wkt"
    R"wkt(AUTHORITY["EPSG","7030"]],AUTHORITY["EPSG","6326"]],PRIMEM["Greenwich",0,AUTHORITY["EPSG","8901"]],)wkt"
    R"wkt(UNIT["degree",0.0174532925199433,AUTHORITY["EPSG","9122"]],AUTHORITY["EPSG","4326"]],)wkt"
    R"wkt(PROJECTION["Transverse_Mercator"],PARAMETER["central_meridian",15],PARAMETER["scale_factor",0.9996],)wkt"
    R"wkt(PARAMETER["false_easting",500000],UNIT["metre",1,AUTHORITY["EPSG","9001"]],AXIS["Easting",EAST],)wkt"
    R"wkt(AXIS["Northing",NORTH],AUTHORITY["EPSG","32633"]])wkt";

} // namespace pave::test
