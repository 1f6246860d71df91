// pavecloud core value types: PointCloud, HeightGrid, RigidTransform, Error.
//
// Units are metres throughout, but for a cloud's coordinates in a CRS whose unit is another (a US
// state plane in feet: Crs::horizontalUnit and Crs::verticalUnit say). A PointCloud keeps its
// coordinates as doubles relative to an origin (world = origin + local), so that projected coordinates
// (UTM eastings of 700 000 m) keep sub-millimetre precision even when an algorithm computes in float on
// the local values. All types are plain values: copyable, movable, no hidden state. Concurrent reads of
// one object are safe; writes need external synchronisation.
#pragma once

#include <Eigen/Geometry>

#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace pave {

// Wall time on the steady clock, for the timings every step reports: seconds since it was made or
// last restarted.
class Stopwatch {
public:
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  void restart() { start_ = std::chrono::steady_clock::now(); }

private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// The one error type. what() reads "stage: file: place: message", e.g.
// "ply: scan.ply: byte 4096: vertex 310 of 1000 is truncated". Any part may be empty.
class Error : public std::runtime_error {
public:
  Error(std::string stage, std::string file, std::string place, std::string message);
  explicit Error(std::string message) : Error({}, {}, {}, std::move(message)) {}

  const std::string& stage() const { return stage_; }
  const std::string& file() const { return file_; }
  const std::string& place() const { return place_; }
  const std::string& message() const { return message_; }

private:
  std::string stage_, file_, place_, message_;
};

// The scalar types a stored attribute can have on disk (PLY names; LAS maps onto them).
enum class ScalarType : std::uint8_t {
  Int8,
  UInt8,
  Int16,
  UInt16,
  Int32,
  UInt32,
  Int64,
  UInt64,
  Float32,
  Float64
};

std::string_view scalarTypeName(ScalarType t); // "int8", "uint8", ... "float32", "float64"
std::size_t scalarTypeSize(ScalarType t);      // bytes
bool isIntegral(ScalarType t);

// A named per-point attribute (intensity, red, green, blue, class, distress, gps_time, ...).
// Values are held as double, which represents every int8..int32/uint32 and float value exactly;
// `type` is the on-disk type it came from or should be written as.
struct Attribute {
  std::string name;
  ScalarType type = ScalarType::Float64;
  std::vector<double> values; // one per point
};

// Coordinate reference system, when the input names one.
struct Crs {
  std::string wkt; // OGC WKT, empty when unknown
  int epsg = 0;    // EPSG code when known (LAS GeoTIFF keys or WKT AUTHORITY), else 0
  // Metres per CRS unit of the coordinates: 0.3048 in international feet, 1200/3937 in US survey feet.
  // 1 in metres, for a geographic CRS's x and y (degrees are not lengths) and when unknown. Readers
  // set them (setCrsUnits); a cloud built by hand keeps 1 until it calls setCrsUnits.
  double horizontalUnit = 1; // x and y
  double verticalUnit = 1;   // z: the horizontal unit when the CRS states no vertical one
  bool known() const { return !wkt.empty() || epsg != 0; }
};

// What a file states of its CRS's units beside the CRS itself, as EPSG codes (LAS GeoTIFF keys
// ProjLinearUnitsGeoKey 3076, VerticalCSTypeGeoKey 4096, VerticalUnitsGeoKey 4099); 0 where it states
// nothing.
struct CrsUnitCodes {
  int horizontalUnit = 0; // unit of measure, e.g. 9002 foot, 9003 US survey foot
  int verticalCrs = 0;    // vertical CRS, e.g. 6360 NAVD88 height (ftUS)
  int verticalUnit = 0;   // unit of measure
};

// Sets crs.horizontalUnit and crs.verticalUnit as GDAL (OGRSpatialReference) reads crs.wkt, else
// crs.epsg: the projected (or local) CRS's linear unit; the vertical CRS's (a compound CRS's vertical
// part) unit; each overridden by what `stated` names. Where nothing names a vertical unit it is the
// horizontal one, as LAS files in state-plane feet are written. Returns whether GDAL read the CRS
// (false when unknown or unreadable: the units are then those `stated`, else 1). Thread-safe.
bool setCrsUnits(Crs& crs, const CrsUnitCodes& stated = {});

// Points a reader left out because their coordinates are invalid, as sensors write them.
struct DroppedPoints {
  std::uint64_t nonFinite = 0;      // a coordinate NaN or ±inf
  std::uint64_t zero = 0;           // exactly (0, 0, 0): a depth camera's "no return"
  std::vector<std::uint64_t> index; // ascending: each dropped point's index in the file
  std::vector<Eigen::Vector3d> xyz; // its coordinates as read (world), same order
  std::uint64_t count() const { return index.size(); }
};

// A point cloud as a structure of arrays.
struct PointCloud {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero(); // m, world = origin + (x, y, z)
  std::vector<double> x, y, z;                      // m, local coordinates relative to origin
  std::vector<Attribute> attributes;                // each of size() values
  Crs crs;
  // The on-disk type of the coordinates (PLY float/double; LAS: Int32 scaled). Readers set it and
  // writers honour it where they can, so that a double input is not silently narrowed.
  ScalarType coordinateType = ScalarType::Float64;
  // The file's invalid points, left out of x, y, z and the attributes. A copy or a transformed cloud
  // keeps them as read (they describe the file); a cloud built from others' points starts without.
  DroppedPoints dropped;
  // What a reader noticed and mended (e.g. LAS header bounds that disagree with the points), one
  // sentence each, for the commands to print.
  std::vector<std::string> notes;

  std::size_t size() const { return x.size(); }
  std::uint64_t inputPoints() const { return size() + dropped.count(); } // points the file holds
  bool empty() const { return x.empty(); }
  void reserve(std::size_t n);
  void resize(std::size_t n);                      // resizes coordinates and every attribute
  void push_back(double wx, double wy, double wz); // world coordinates; attributes not touched

  Eigen::Vector3d local(std::size_t i) const { return {x[i], y[i], z[i]}; }
  Eigen::Vector3d world(std::size_t i) const { return origin + local(i); }

  const Attribute* attribute(std::string_view name) const; // nullptr when absent
  Attribute* attribute(std::string_view name);
  // Returns the attribute, creating it (filled with `fill`) when absent.
  Attribute& addAttribute(std::string name, ScalarType type, double fill = 0.0);

  // Moves the origin, keeping world coordinates unchanged.
  void setOrigin(const Eigen::Vector3d& newOrigin);
  // Throws pave::Error when a coordinate is NaN/Inf or an attribute has the wrong length.
  void validate(std::string_view file = {}) const;
};

// Axis-aligned bounds in world coordinates; empty() when the cloud has no points.
struct Bounds {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d max = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  bool empty() const { return !(min.x() <= max.x()); }
  Eigen::Vector3d extent() const { return empty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(max - min); }
};
Bounds bounds(const PointCloud& cloud);

// What `pavecloud info` reports about a cloud.
struct CloudStats {
  std::size_t points = 0;
  Bounds bounds;           // world coordinates, m
  double occupiedArea = 0; // m², area of the xy cells (of side `cell`) that hold a point
  double cell = 0;         // m, cell side used for the occupied area (≈ 3 mean spacings)
  double density = 0;      // points per m² of occupied xy area
  double spacing = 0;      // m, mean point spacing on the xy plane, 1/sqrt(density)
};
CloudStats cloudStats(const PointCloud& cloud);

// A regular height raster over the xy plane, row-major. Cell (r, c) covers
// [x0 + c·cell, x0 + (c+1)·cell) × [y0 + r·cell, y0 + (r+1)·cell); NaN marks an empty cell.
struct HeightGrid {
  double x0 = 0, y0 = 0;  // m, world xy of the corner of cell (0, 0)
  double cell = 0.001;    // m, cell edge length
  int rows = 0, cols = 0; // cells along y and along x
  std::vector<float> z;   // m, rows·cols heights, NaN = empty

  HeightGrid() = default;
  HeightGrid(double x0, double y0, double cell, int rows, int cols);

  bool empty() const { return z.empty(); }
  float& at(int r, int c) { return z[static_cast<std::size_t>(r) * cols + c]; }
  float at(int r, int c) const { return z[static_cast<std::size_t>(r) * cols + c]; }
  bool inside(int r, int c) const { return r >= 0 && c >= 0 && r < rows && c < cols; }
  bool filled(int r, int c) const { return !std::isnan(at(r, c)); }
  Eigen::Vector2d cellCentre(int r, int c) const { return {x0 + (c + 0.5) * cell, y0 + (r + 0.5) * cell}; }
  // Height at world (x, y) by bilinear interpolation between cell centres, with its gradient
  // (m/m) when asked; false outside the square of cell centres or next to an empty cell. Inline,
  // one division: ICP and the section merge call it for every sample.
  bool bilinear(double x, double y, double& height, double* gx = nullptr, double* gy = nullptr) const {
    const double inv = 1.0 / cell;
    const double u = (x - x0) * inv - 0.5, v = (y - y0) * inv - 0.5;
    if (!(u >= 0 && v >= 0)) return false;
    const int c = static_cast<int>(u), r = static_cast<int>(v);
    if (r + 1 >= rows || c + 1 >= cols) return false;
    const float* row = z.data() + static_cast<std::size_t>(r) * cols + c;
    const float z00 = row[0], z01 = row[1], z10 = row[cols], z11 = row[cols + 1];
    if (std::isnan(z00 + z01 + z10 + z11)) return false; // any of them
    const double fu = u - c, fv = v - r;
    const double top = z00 + fu * (z01 - z00), bottom = z10 + fu * (z11 - z10);
    height = top + fv * (bottom - top);
    if (gx) *gx = ((z01 - z00) + fv * ((z11 - z10) - (z01 - z00))) * inv;
    if (gy) *gy = (bottom - top) * inv;
    return true;
  }
  // Cell containing world point (x, y), or nullopt when outside. Inline: the section merge calls it
  // for every point of every frame.
  std::optional<std::pair<int, int>> cellOf(double px, double py) const {
    const double c = std::floor((px - x0) / cell), r = std::floor((py - y0) / cell);
    if (!(c >= 0 && r >= 0 && c < cols && r < rows)) return std::nullopt;
    return std::pair<int, int>{static_cast<int>(r), static_cast<int>(c)};
  }
};

// A rigid motion p' = R p + t (metres). Eigen's isometry, so composition is `a * b`.
using RigidTransform = Eigen::Isometry3d;

// The origin a reader gives a cloud whose first point is `first` (world, m): zero when every
// coordinate is small (|c| < 10 km), else `first` rounded down to whole kilometres, so that
// local coordinates stay small enough for float arithmetic.
Eigen::Vector3d suggestedOrigin(const Eigen::Vector3d& first);

// The index in the file of the cloud's point `kept` (its index among the points kept), counting the
// dropped points before it.
std::uint64_t inputIndex(const PointCloud& cloud, std::size_t kept);

// Applies T (a rigid motion, or one with a scale: units to metres) to every point of the cloud in
// world coordinates (origin kept, locals rewritten). The dropped points stay as they were read.
PointCloud transformed(const PointCloud& cloud, const Eigen::Affine3d& T);

// Call once at the start of a program that processes many large grids (the pavecloud command,
// the benchmarks): freed memory is kept by the allocator for reuse rather than returned to the
// kernel after each step, and the memory `new` takes from the kernel is advised to transparent huge
// pages (the library's replacement of the global operator new, which is plain malloc until this
// is called). A no-op where the C library offers no such control. Not thread-safe: call before
// starting threads.
void retainFreedMemory();

// The classes of CONTRACT.md (LABELS.ply `int class`) that every detection path labels points with,
// the same values as synth::PointClass.
enum class DistressClass : std::int8_t { NotRoad = -1, Intact = 0, Rut = 1, Pothole = 2, Crack = 3 };
std::string_view distressClassName(DistressClass c); // "not_road", "intact", "rut", "pothole", "crack"

} // namespace pave
