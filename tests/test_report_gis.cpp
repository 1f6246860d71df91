// Acceptance of the GIS files: GDAL opens the GeoTIFFs, the GeoJSON and the GeoPackage of a patch in
// UTM zone 33N with a known pothole, and finds them in the right CRS, place and units.
#include "pave/io.hpp"
#include "pave/pipeline.hpp"
#include "pave/report.hpp"

#include "cli_run.hpp"
#include "report_patch.hpp"

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>

#include <fstream>
#include <memory>

namespace {

struct Close {
  void operator()(GDALDataset* d) const { GDALClose(d); }
};
using Dataset = std::unique_ptr<GDALDataset, Close>;

class ReportGis : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    GDALAllRegister();
    patch_ = new pave::test::PotholePatch(pave::test::potholePatch());
    dir_ = new pave::test::Scratch;
    const pave::Detection d = pave::detectDistresses(patch_->cloud);
    ASSERT_EQ(d.segmentation.distresses.size(), 1u);
    const std::vector<std::pair<std::string, std::string>> files{
        {"distresses.geojson", pave::distressesGeoJson(patch_->cloud, d)},
        {"distresses.gpkg", pave::distressesGeoPackage(patch_->cloud, d)},
        {"height.tif",
         pave::gridGeoTiff(pave::reportGrids(patch_->cloud, d).height, patch_->cloud.crs, "height, m")},
        {"depth.tif",
         pave::gridGeoTiff(pave::reportGrids(patch_->cloud, d).depth, patch_->cloud.crs, "depth, m")}};
    for (const auto& [name, bytes] : files) std::ofstream(*dir_ / name, std::ios::binary) << bytes;
  }
  static void TearDownTestSuite() {
    delete dir_;
    delete patch_;
  }
  static Dataset open(const std::string& name, unsigned flags) {
    return Dataset(GDALDataset::Open((*dir_ / name).string().c_str(), flags | GDAL_OF_READONLY));
  }
  static std::string epsg(const OGRSpatialReference* srs) {
    return srs && srs->GetAuthorityCode(nullptr) ? srs->GetAuthorityCode(nullptr) : "none";
  }
  // The raster's value at world (x, y).
  static double valueAt(GDALDataset& ds, double x, double y) {
    double t[6];
    EXPECT_EQ(ds.GetGeoTransform(t), CE_None);
    const int col = static_cast<int>((x - t[0]) / t[1]), row = static_cast<int>((y - t[3]) / t[5]);
    float v = 0;
    EXPECT_EQ(ds.GetRasterBand(1)->RasterIO(GF_Read, col, row, 1, 1, &v, 1, 1, GDT_Float32, 0, 0), CE_None);
    return v;
  }

  static pave::test::PotholePatch* patch_;
  static pave::test::Scratch* dir_;
};

pave::test::PotholePatch* ReportGis::patch_ = nullptr;
pave::test::Scratch* ReportGis::dir_ = nullptr;

TEST_F(ReportGis, GeoTiffsAreInUtm33nOverThePatchInMetresWithNoData) {
  for (const char* name : {"height.tif", "depth.tif"}) {
    const Dataset ds = open(name, GDAL_OF_RASTER);
    ASSERT_TRUE(ds) << name;
    EXPECT_EQ(epsg(ds->GetSpatialRef()), "32633") << name;
    double t[6];
    ASSERT_EQ(ds->GetGeoTransform(t), CE_None);
    // North up, the patch's own coordinates (not the local offset), to within a cell.
    EXPECT_GT(t[1], 0);
    EXPECT_DOUBLE_EQ(t[5], -t[1]);
    EXPECT_NEAR(t[0], patch_->corner.x(), t[1]);
    EXPECT_NEAR(t[3], patch_->corner.y() + patch_->size, 2 * t[1]);
    EXPECT_NEAR(t[0] + ds->GetRasterXSize() * t[1], patch_->corner.x() + patch_->size, 2 * t[1]);
    EXPECT_NEAR(t[3] + ds->GetRasterYSize() * t[5], patch_->corner.y(), t[1]);
    GDALRasterBand* band = ds->GetRasterBand(1);
    int hasNoData = 0;
    EXPECT_EQ(band->GetNoDataValue(&hasNoData), -9999.0);
    EXPECT_TRUE(hasNoData);
    EXPECT_STREQ(band->GetUnitType(), "m");
  }
}

TEST_F(ReportGis, DepthGridHoldsThePotholeDepthAtItsCentreAndNoneOnIntactRoad) {
  const Dataset depth = open("depth.tif", GDAL_OF_RASTER);
  ASSERT_TRUE(depth);
  EXPECT_NEAR(valueAt(*depth, patch_->centre.x(), patch_->centre.y()), patch_->depth, 0.002);
  EXPECT_NEAR(valueAt(*depth, patch_->corner.x() + 0.4, patch_->corner.y() + 0.3), 0.0, 0.001);
  const Dataset height = open("height.tif", GDAL_OF_RASTER);
  ASSERT_TRUE(height);
  // World heights: the road's elevation on its cross slope, the pothole's bottom below it.
  EXPECT_NEAR(valueAt(*height, patch_->corner.x() + 0.4, patch_->corner.y() + 0.3),
              patch_->elevation + patch_->slope * 0.4, 0.001);
  const double dx = patch_->centre.x() - patch_->corner.x();
  EXPECT_NEAR(valueAt(*height, patch_->centre.x(), patch_->centre.y()),
              patch_->elevation + patch_->slope * dx - patch_->depth, 0.002);
}

TEST_F(ReportGis, OutlinesInGeoJsonAndGeoPackageContainThePotholeCentreInUtm) {
  for (const char* name : {"distresses.geojson", "distresses.gpkg"}) {
    const Dataset ds = open(name, GDAL_OF_VECTOR);
    ASSERT_TRUE(ds) << name;
    ASSERT_EQ(ds->GetLayerCount(), 1) << name;
    OGRLayer* layer = ds->GetLayer(0);
    EXPECT_EQ(epsg(layer->GetSpatialRef()), "32633") << name;
    ASSERT_EQ(layer->GetFeatureCount(), 1) << name;
    layer->ResetReading();
    const std::unique_ptr<OGRFeature> f(layer->GetNextFeature());
    ASSERT_TRUE(f);
    EXPECT_EQ(f->GetFieldAsInteger("id"), 1);
    EXPECT_STREQ(f->GetFieldAsString("class"), "pothole");
    EXPECT_NEAR(f->GetFieldAsDouble("max_depth_m"), patch_->depth, 0.004);
    EXPECT_NEAR(f->GetFieldAsDouble("area_m2"), 3.14159 * patch_->radius * patch_->radius, 0.02);
    const OGRGeometry* g = f->GetGeometryRef();
    ASSERT_TRUE(g);
    EXPECT_EQ(wkbFlatten(g->getGeometryType()), wkbPolygon);
    const OGRPoint centre(patch_->centre.x(), patch_->centre.y());
    EXPECT_TRUE(g->Contains(&centre)) << name;
    const OGRPoint outside(patch_->centre.x() + 2 * patch_->radius, patch_->centre.y());
    EXPECT_FALSE(g->Contains(&outside)) << name;
  }
}

TEST_F(ReportGis, DetectReportDirKeepsTheCrsOfALasInput) {
  pave::test::Scratch dir;
  pave::writeLas(patch_->cloud, dir / "patch.las");
  const pave::test::CliRun r =
      pave::test::pavecloud("detect " + (dir / "patch.las").string() +
                                " --method ransac-dbscan --report-dir " + (dir / "out").string(),
                            dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const Dataset tif(
      GDALDataset::Open((dir / "out" / "depth.tif").string().c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  ASSERT_TRUE(tif);
  EXPECT_EQ(epsg(tif->GetSpatialRef()), "32633");
  EXPECT_NEAR(valueAt(*tif, patch_->centre.x(), patch_->centre.y()), patch_->depth, 0.002);
  const Dataset json(GDALDataset::Open((dir / "out" / "distresses.geojson").string().c_str(),
                                       GDAL_OF_VECTOR | GDAL_OF_READONLY));
  ASSERT_TRUE(json);
  EXPECT_EQ(epsg(json->GetLayer(0)->GetSpatialRef()), "32633");
}

// A cloud without a CRS (local metres): its GeoPackage declares GeoPackage's undefined Cartesian SRS
// (srs_id −1), not the undefined geographic one (0) that a GIS reads as degrees.
TEST_F(ReportGis, GeoPackageOfALocalCloudDeclaresTheUndefinedCartesianSrs) {
  pave::PointCloud local = patch_->cloud;
  local.crs = {};
  const pave::Detection d = pave::detectDistresses(local);
  pave::test::Scratch dir;
  std::ofstream(dir / "local.gpkg", std::ios::binary) << pave::distressesGeoPackage(local, d);
  const Dataset ds(
      GDALDataset::Open((dir / "local.gpkg").string().c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY));
  ASSERT_TRUE(ds);
  OGRLayer* sql = ds->ExecuteSQL("SELECT srs_id FROM gpkg_geometry_columns", nullptr, nullptr);
  ASSERT_TRUE(sql);
  const std::unique_ptr<OGRFeature> row(sql->GetNextFeature());
  ASSERT_TRUE(row);
  EXPECT_EQ(row->GetFieldAsInteger(0), -1);
  ds->ReleaseResultSet(sql);
  const OGRSpatialReference* srs = ds->GetLayer(0)->GetSpatialRef();
  EXPECT_TRUE(!srs || !srs->IsGeographic());
}

} // namespace
