// GIS files and PNG encoding through GDAL: every file is made in GDAL's in-memory file system
// (/vsimem, a unique name per call) and returned as bytes, so that the caller writes it atomically.
#include "frame.hpp"
#include "image.hpp"
#include "pave/report.hpp"

#include <cpl_conv.h>
#include <cpl_error.h>
#include <cpl_vsi.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <variant>

namespace pave {

namespace {

constexpr double kNoData = -9999.0;

// GDAL's errors are collected here (not printed) for the duration of one call, on this thread.
class QuietErrors {
public:
  QuietErrors() {
    static std::once_flag once;
    std::call_once(once, [] { GDALAllRegister(); });
    CPLPushErrorHandler(CPLQuietErrorHandler);
    CPLErrorReset();
  }
  ~QuietErrors() { CPLPopErrorHandler(); }
  QuietErrors(const QuietErrors&) = delete;
  QuietErrors& operator=(const QuietErrors&) = delete;

  [[noreturn]] static void fail(const std::string& what) {
    const std::string why = CPLGetLastErrorMsg();
    throw Error("report", {}, {}, what + (why.empty() ? std::string() : ": " + why));
  }
};

// A unique /vsimem name; its contents are taken (and the file removed) by take().
class MemoryFile {
public:
  explicit MemoryFile(const std::string& extension) {
    static std::atomic<unsigned long long> counter{0};
    name_ = "/vsimem/pavecloud-" + std::to_string(counter++) + "." + extension;
  }
  ~MemoryFile() {
    VSIUnlink(name_.c_str());
    VSIUnlink((name_ + ".aux.xml").c_str());
  }
  MemoryFile(const MemoryFile&) = delete;
  MemoryFile& operator=(const MemoryFile&) = delete;

  const char* name() const { return name_.c_str(); }
  std::string take() const {
    vsi_l_offset size = 0;
    GByte* data = VSIGetMemFileBuffer(name_.c_str(), &size, FALSE);
    if (!data) QuietErrors::fail("no file was made");
    return std::string(reinterpret_cast<const char*>(data), static_cast<std::size_t>(size));
  }

private:
  std::string name_;
};

struct DatasetClose {
  void operator()(GDALDataset* d) const { GDALClose(d); }
};
using Dataset = std::unique_ptr<GDALDataset, DatasetClose>;

Dataset create(const char* driverName, const char* file, int cols, int rows, int bands, GDALDataType type,
               const std::vector<std::string>& options = {}) {
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName(driverName);
  if (!driver) QuietErrors::fail(std::string("GDAL has no ") + driverName + " driver");
  CPLStringList list;
  for (const std::string& o : options) list.AddString(o.c_str());
  Dataset d(driver->Create(file, cols, rows, bands, type, list.List()));
  if (!d) QuietErrors::fail(std::string("cannot create a ") + driverName + " file");
  return d;
}

// The input's CRS, when GDAL knows it: by EPSG code, else by its WKT; nullptr when none.
std::unique_ptr<OGRSpatialReference> spatialReference(const Crs& crs) {
  auto srs = std::make_unique<OGRSpatialReference>();
  srs->SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER); // x = easting, y = northing
  if (crs.epsg != 0 && srs->importFromEPSG(crs.epsg) == OGRERR_NONE) return srs;
  if (!crs.wkt.empty() && srs->importFromWkt(crs.wkt.c_str()) == OGRERR_NONE) return srs;
  return nullptr;
}

OGRFieldType fieldType(FeatureTable::Type t) {
  switch (t) {
  case FeatureTable::Type::Integer:
  case FeatureTable::Type::Boolean: return OFTInteger;
  case FeatureTable::Type::Integer64: return OFTInteger64;
  case FeatureTable::Type::Real: return OFTReal;
  case FeatureTable::Type::String: return OFTString;
  }
  return OFTString;
}

std::string vectorFile(const char* driverName, const char* extension, const FeatureTable& table,
                       const Crs& crs) {
  QuietErrors quiet;
  const MemoryFile file(extension);
  {
    Dataset ds = create(driverName, file.name(), 0, 0, 0, GDT_Unknown);
    auto srs = spatialReference(crs);
    // A GeoPackage layer without an SRS gets GeoPackage's "undefined geographic SRS" (srs_id 0):
    // a GIS then reads a local cloud's metres as degrees off 0° N 0° E. Its undefined Cartesian one
    // (srs_id −1, which GDAL gives a local CS of that name) says what a local cloud is.
    if (!srs && std::string_view(driverName) == "GPKG") {
      srs = std::make_unique<OGRSpatialReference>();
      srs->SetLocalCS("Undefined cartesian SRS");
      srs->SetLinearUnits(SRS_UL_METER, 1.0);
    }
    // GeoJSON: 0.1 mm in a projected CRS or local metres, 1e-9° (0.1 mm) in a geographic one.
    CPLStringList options;
    if (std::string_view(driverName) == "GeoJSON")
      options.SetNameValue("COORDINATE_PRECISION", srs && srs->IsGeographic() ? "9" : "4");
    OGRLayer* layer = ds->CreateLayer(table.layer.c_str(), srs.get(), wkbPolygon, options.List());
    if (!layer) QuietErrors::fail("cannot create the " + table.layer + " layer");
    for (const FeatureTable::Column& c : table.columns) {
      OGRFieldDefn f(c.name.c_str(), fieldType(c.type));
      if (c.type == FeatureTable::Type::Boolean) f.SetSubType(OFSTBoolean);
      if (layer->CreateField(&f) != OGRERR_NONE) QuietErrors::fail("cannot add field " + c.name);
    }
    for (const FeatureTable::Row& r : table.rows) {
      OGRFeature feature(layer->GetLayerDefn());
      for (std::size_t f = 0; f < table.columns.size() && f < r.values.size(); ++f) {
        const FeatureTable::Value& v = r.values[f];
        const int field = static_cast<int>(f);
        if (const auto* i = std::get_if<long long>(&v))
          feature.SetField(field, static_cast<GIntBig>(*i));
        else if (const auto* x = std::get_if<double>(&v))
          feature.SetField(field, *x);
        else if (const auto* t = std::get_if<std::string>(&v))
          feature.SetField(field, t->c_str());
        else
          feature.SetFieldNull(field);
      }
      OGRLinearRing ring;
      for (const Eigen::Vector2d& q : r.outline) ring.addPoint(q.x(), q.y());
      ring.closeRings();
      OGRPolygon polygon;
      polygon.addRing(&ring);
      feature.SetGeometry(&polygon);
      if (layer->CreateFeature(&feature) != OGRERR_NONE)
        QuietErrors::fail("cannot write feature " + std::to_string(&r - table.rows.data() + 1));
    }
  }
  return file.take();
}

// The distresses of one detection, with their measurements, in the input's coordinates.
FeatureTable distressTable(const Detection& d) {
  using T = FeatureTable::Type;
  FeatureTable table;
  table.columns = {{"id", T::Integer}, {"class", T::String}, {"severity", T::String}};
  const char* reals[] = {"max_depth_m", "mean_depth_m", "area_m2",   "perimeter_m", "length_m",
                         "width_m",     "diameter_m",   "volume_m3", "rut_depth_m", "centroid_x",
                         "centroid_y",  "centroid_z",   "position_m"};
  for (const char* name : reals) table.columns.push_back({name, T::Real});
  // cut by the cloud's border: length, area, volume lower bounds
  table.columns.push_back({"truncated", T::Boolean});
  table.columns.push_back({"points", T::Integer64});
  const std::vector<Distress>& list = d.segmentation.distresses;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const Distress& x = list[k];
    const Eigen::Vector3d c = report::toInput(d, x.centroid);
    FeatureTable::Row& row = table.rows.emplace_back();
    row.values = {static_cast<long long>(x.id), std::string(distressClassName(x.cls)),
                  std::string(severityName(report::severityOf(d, k)))};
    for (double v : {x.maxDepth, x.meanDepth, x.area, x.perimeter, x.length, x.width, x.diameter, x.volume,
                     x.rutDepth, c.x(), c.y(), c.z(), lanePosition(d, x)})
      row.values.emplace_back(v);
    row.values.emplace_back(x.truncated ? 1LL : 0LL);
    row.values.emplace_back(static_cast<long long>(x.points));
    for (const Eigen::Vector3d& q : report::outlineInInput(d, x)) row.outline.emplace_back(q.x(), q.y());
  }
  return table;
}

} // namespace

std::string distressesGeoJson(const PointCloud& input, const Detection& d) {
  return featuresGeoJson(distressTable(d), input.crs);
}

std::string distressesGeoPackage(const PointCloud& input, const Detection& d) {
  return featuresGeoPackage(distressTable(d), input.crs);
}

std::string featuresGeoJson(const FeatureTable& table, const Crs& crs) {
  return vectorFile("GeoJSON", "geojson", table, crs);
}

std::string featuresGeoPackage(const FeatureTable& table, const Crs& crs) {
  return vectorFile("GPKG", "gpkg", table, crs);
}

std::string gridGeoTiff(const HeightGrid& g, const Crs& crs, const std::string& description) {
  if (g.empty()) throw Error("report", {}, {}, "the grid is empty");
  QuietErrors quiet;
  const MemoryFile file("tif");
  {
    Dataset ds = create("GTiff", file.name(), g.cols, g.rows, 1, GDT_Float32,
                        {"COMPRESS=DEFLATE", "PREDICTOR=3", "TILED=YES"});
    // North up: the image's first row is the grid's last (largest y).
    double transform[6] = {g.x0, g.cell, 0.0, g.y0 + g.rows * g.cell, 0.0, -g.cell};
    ds->SetGeoTransform(transform);
    if (const auto srs = spatialReference(crs)) ds->SetSpatialRef(srs.get());
    ds->SetMetadataItem("TIFFTAG_IMAGEDESCRIPTION", description.c_str());
    GDALRasterBand* band = ds->GetRasterBand(1);
    band->SetNoDataValue(kNoData);
    band->SetUnitType("m");
    band->SetDescription(description.c_str());
    std::vector<float> line(static_cast<std::size_t>(g.cols));
    for (int r = 0; r < g.rows; ++r) {
      const int row = g.rows - 1 - r;
      for (int c = 0; c < g.cols; ++c)
        line[c] = g.filled(row, c) ? g.at(row, c) : static_cast<float>(kNoData);
      if (band->RasterIO(GF_Write, 0, r, g.cols, 1, line.data(), g.cols, 1, GDT_Float32, 0, 0) != CE_None)
        QuietErrors::fail("cannot write the GeoTIFF");
    }
  }
  return file.take();
}

namespace report {

std::string encodePng(const Image& im) {
  QuietErrors quiet;
  const MemoryFile file("png");
  Dataset mem = create("MEM", "", im.width, im.height, 3, GDT_Byte);
  int bands[] = {1, 2, 3};
  auto* data = const_cast<Rgb*>(im.pixels.data());
  if (mem->RasterIO(GF_Write, 0, 0, im.width, im.height, data, im.width, im.height, GDT_Byte, 3, bands, 3,
                    3 * static_cast<GSpacing>(im.width), 1) != CE_None)
    QuietErrors::fail("cannot fill the picture");
  GDALDriver* png = GetGDALDriverManager()->GetDriverByName("PNG");
  if (!png) QuietErrors::fail("GDAL has no PNG driver");
  Dataset out(png->CreateCopy(file.name(), mem.get(), FALSE, nullptr, nullptr, nullptr));
  if (!out) QuietErrors::fail("cannot encode the PNG");
  out.reset();
  return file.take();
}

} // namespace report

} // namespace pave
