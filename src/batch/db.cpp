// The merged distresses and intervals into PostGIS tables, through GDAL's PostgreSQL driver: each
// unit in one transaction that first deletes that unit's rows, so a rerun replaces them.
#include "results.hpp"

#include <cpl_conv.h>
#include <cpl_error.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>

#include <map>
#include <memory>
#include <regex>

namespace pave {

namespace {

namespace fs = std::filesystem;

constexpr const char* kDistresses = "pavecloud_distresses";
constexpr const char* kIntervals = "pavecloud_intervals";

// The connection as the messages name it: without its password.
std::string shown(const std::string& connection) {
  return std::regex_replace(connection, std::regex(R"(password\s*=\s*('[^']*'|\S+))"), "password=***");
}

struct DatasetClose {
  void operator()(GDALDataset* d) const { GDALClose(d); }
};

class Database {
public:
  explicit Database(const std::string& connection) : name_(shown(connection)) {
    GDALAllRegister();
    CPLPushErrorHandler(CPLQuietErrorHandler);
    const char* drivers[] = {"PostgreSQL", nullptr};
    ds_.reset(static_cast<GDALDataset*>(
        GDALOpenEx(connection.c_str(), GDAL_OF_VECTOR | GDAL_OF_UPDATE, drivers, nullptr, nullptr)));
    if (!ds_) fail("cannot connect");
    OGRLayer* r =
        ds_->ExecuteSQL("SELECT extversion FROM pg_extension WHERE extname = 'postgis'", nullptr, nullptr);
    const bool postgis = r && r->GetFeatureCount() > 0;
    if (r) ds_->ReleaseResultSet(r);
    if (!postgis) fail("the database has no PostGIS (as its owner: CREATE EXTENSION postgis)");
  }
  ~Database() { CPLPopErrorHandler(); }
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  [[noreturn]] void fail(const std::string& what) const {
    const std::string why = CPLGetLastErrorMsg();
    throw Error("batch", name_, {}, what + (why.empty() ? std::string() : ": " + why));
  }

  void sql(const std::string& statement) {
    CPLErrorReset();
    OGRLayer* r = ds_->ExecuteSQL(statement.c_str(), nullptr, nullptr);
    if (r) ds_->ReleaseResultSet(r);
    if (CPLGetLastErrorType() >= CE_Failure) fail("cannot run " + statement);
  }

  // The table, made when missing, with every column of `columns` (added where missing).
  OGRLayer* table(const char* name, const std::vector<FeatureTable::Column>& columns,
                  OGRwkbGeometryType geometry, const Crs& crs) {
    OGRLayer* layer = ds_->GetLayerByName(name);
    if (!layer) {
      std::unique_ptr<OGRSpatialReference> srs;
      if (crs.known()) {
        srs = std::make_unique<OGRSpatialReference>();
        srs->SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
        if ((crs.epsg ? srs->importFromEPSG(crs.epsg) : srs->importFromWkt(crs.wkt.c_str())) != OGRERR_NONE)
          srs.reset();
      }
      CPLStringList options;
      options.SetNameValue("GEOMETRY_NAME", "geom");
      options.SetNameValue("FID", "fid");
      layer = ds_->CreateLayer(name, srs.get(), geometry, options.List());
      if (!layer) fail(std::string("cannot create table ") + name);
    }
    for (const FeatureTable::Column& c : columns) {
      if (layer->GetLayerDefn()->GetFieldIndex(c.name.c_str()) >= 0) continue;
      OGRFieldDefn f(c.name.c_str(), c.type == FeatureTable::Type::Real        ? OFTReal
                                     : c.type == FeatureTable::Type::String    ? OFTString
                                     : c.type == FeatureTable::Type::Integer64 ? OFTInteger64
                                                                               : OFTInteger);
      if (c.type == FeatureTable::Type::Boolean) f.SetSubType(OFSTBoolean);
      if (layer->CreateField(&f) != OGRERR_NONE)
        fail(std::string("cannot add column ") + c.name + " to " + name);
    }
    layer->SyncToDisk();
    return layer;
  }

  void insert(OGRLayer* layer, const std::vector<FeatureTable::Column>& columns,
              const FeatureTable::Row& row) {
    OGRFeature f(layer->GetLayerDefn());
    for (std::size_t k = 0; k < columns.size() && k < row.values.size(); ++k) {
      const int field = f.GetFieldIndex(columns[k].name.c_str());
      const FeatureTable::Value& v = row.values[k];
      if (const auto* i = std::get_if<long long>(&v))
        f.SetField(field, static_cast<GIntBig>(*i));
      else if (const auto* x = std::get_if<double>(&v))
        f.SetField(field, *x);
      else if (const auto* t = std::get_if<std::string>(&v))
        f.SetField(field, t->c_str());
      else
        f.SetFieldNull(field);
    }
    if (!row.outline.empty()) {
      OGRLinearRing ring;
      for (const Eigen::Vector2d& q : row.outline) ring.addPoint(q.x(), q.y());
      ring.closeRings();
      OGRPolygon polygon;
      polygon.addRing(&ring);
      f.SetGeometry(&polygon);
    }
    if (layer->CreateFeature(&f) != OGRERR_NONE) fail(std::string("cannot insert into ") + layer->GetName());
  }

  GDALDataset& dataset() { return *ds_; }

private:
  std::string name_;
  std::unique_ptr<GDALDataset, DatasetClose> ds_;
};

std::string quoted(const std::string& s) {
  std::string out = "'";
  for (const char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

std::vector<FeatureTable::Column> intervalColumns() {
  using T = FeatureTable::Type;
  std::vector<FeatureTable::Column> c = {{"unit", T::String},
                                         {"lane", T::String},
                                         {"begin_m", T::Real},
                                         {"end_m", T::Real},
                                         {"profiles", T::Integer}};
  for (const char* side : {"left", "right"})
    for (const char* f : {"mean_straightedge_m", "max_straightedge_m", "mean_wire_m", "max_wire_m"})
      c.push_back({std::string(side) + "_" + f, T::Real});
  for (const char* side : {"left", "right"}) c.push_back({std::string(side) + "_rut_severity", T::String});
  for (const char* f : {"ruts", "potholes", "cracks", "low", "moderate", "high"})
    c.push_back({f, T::Integer});
  c.push_back({"pothole_area_m2", T::Real});
  c.push_back({"crack_length_m", T::Real});
  return c;
}

FeatureTable::Row intervalRow(const std::string& unit, const std::string& lane, const IntervalSummary& s) {
  const auto real = [](double v) {
    return std::isfinite(v) ? FeatureTable::Value(v) : FeatureTable::Value();
  };
  FeatureTable::Row r;
  r.values = {unit, lane, s.rutDepth.begin, s.rutDepth.end, static_cast<long long>(s.rutDepth.profiles)};
  for (const WheelPathSummary* w : {&s.rutDepth.left, &s.rutDepth.right})
    for (double v : {w->meanStraightedge, w->maxStraightedge, w->meanWire, w->maxWire})
      r.values.push_back(real(v));
  for (const WheelPathSummary* w : {&s.rutDepth.left, &s.rutDepth.right})
    r.values.push_back(w->severity ? FeatureTable::Value(std::string(severityName(*w->severity)))
                                   : FeatureTable::Value());
  for (int v : {s.ruts, s.potholes, s.cracks, s.low, s.moderate, s.high})
    r.values.emplace_back(static_cast<long long>(v));
  r.values.push_back(real(s.potholeArea));
  r.values.push_back(real(s.crackLength));
  return r;
}

} // namespace

void writeDatabase(const Manifest& manifest, const fs::path& dir, const std::vector<JournalEntry>& journal,
                   double interval, const std::string& connection) {
  batch::writeDatabase(batch::readBatchResults(manifest, dir, journal), interval, connection);
}

void batch::writeDatabase(const BatchResults& results, double interval, const std::string& connection) {
  Database db(connection);
  const std::vector<FeatureTable::Column> distressCols = distressColumns(results.extras),
                                          intervalCols = intervalColumns();
  OGRLayer* distresses = db.table(kDistresses, distressCols, wkbPolygon, results.crs);
  OGRLayer* intervals = db.table(kIntervals, intervalCols, wkbNone, {});
  db.sql(std::string("CREATE UNIQUE INDEX IF NOT EXISTS ") + kDistresses + "_key ON " + kDistresses +
         " (unit, section, id)");
  db.sql(std::string("CREATE UNIQUE INDEX IF NOT EXISTS ") + kIntervals + "_key ON " + kIntervals +
         " (unit, lane, begin_m)");
  for (const UnitState& state : results.units) {
    const BatchUnit& unit = *state.unit;
    if (!state.latest) continue; // not run: its rows, if any, are an earlier run's
    if (db.dataset().StartTransaction() != OGRERR_NONE) db.fail("cannot start a transaction");
    try {
      db.sql(std::string("DELETE FROM ") + kDistresses + " WHERE unit = " + quoted(unit.id));
      db.sql(std::string("DELETE FROM ") + kIntervals + " WHERE unit = " + quoted(unit.id));
      if (const std::optional<UnitResults>& r = state.results) {
        for (const FeatureTable::Row& row : r->rows) db.insert(distresses, distressCols, row);
        for (const IntervalSummary& s : intervalSummaries(r->profiles, r->distresses, interval))
          db.insert(intervals, intervalCols, intervalRow(unit.id, unit.lane, s));
      }
      if (db.dataset().CommitTransaction() != OGRERR_NONE) db.fail("cannot commit unit " + unit.id);
    } catch (...) {
      db.dataset().RollbackTransaction();
      throw;
    }
  }
}

} // namespace pave
