// Point-cloud readers and writers: PLY, LAS, XYZ/TXT/CSV, and a PCD reader. The format is chosen by content.
//
// Readers return world coordinates split as PointCloud::origin + local (see core.hpp), keep every
// extra per-point property as an Attribute, and set the CRS, with its units (setCrsUnits), when the
// file names one.
// Points with a NaN or infinite coordinate, or exactly (0, 0, 0) in world coordinates, are what
// sensors write for "no return": readers leave them out and record them in PointCloud::dropped
// (ReadOptions::strict refuses them instead). On any bad
// input they throw pave::Error naming the file and the place (line or byte offset); they never
// allocate more than the file can back, and never crash or hang. Writers write to a temporary
// file beside the target and rename it into place, so a failed write leaves no partial file.
// All functions are reentrant; distinct calls may run concurrently.
#pragma once

#include "pave/core.hpp"

#include <Eigen/Geometry>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <string_view>

namespace pave {

enum class CloudFormat { Ply, Las, Laz, Pcd, Xyz, Unknown };
std::string_view formatName(CloudFormat f); // "PLY", "LAS", "LAZ", "PCD", "XYZ", "unknown"

// Format from the first bytes of a file (magic numbers; a PCD header's first keyword; other text is XYZ).
CloudFormat detectFormat(std::string_view head);

struct ReadOptions {
  bool strict = false; // refuse the file at its first invalid point instead of dropping them
  // false: x, y, z only, the file's other properties skipped as they are read, never held (a LAS
  // point's seven fields or a PLY's colours: 8 bytes a point each). LAS and PLY; the other formats
  // read them and drop them.
  bool attributes = true;
  // Only the points whose world x, y lie in [min, max) (a tile and its halo, in the file's CRS
  // units); the rest are skipped, not counted as dropped, and so are invalid points outside it.
  // LAS is read block by block and holds only the window's points; the other formats are read
  // whole, then cut.
  std::optional<Eigen::AlignedBox2d> window{};
};

// Reads any supported file. Errors: missing file, a directory, an empty file, unknown format,
// LAZ (with how to decompress it), and every format-specific error below.
PointCloud readCloud(const std::filesystem::path& file, const ReadOptions& options = {});

// Stream readers. `name` is used in error messages; `size` is the number of bytes the stream
// holds from its current position (used to reject counts the data cannot back).
PointCloud readPly(std::istream& in, const std::string& name, std::uint64_t size,
                   const ReadOptions& options = {});
PointCloud readLas(std::istream& in, const std::string& name, std::uint64_t size,
                   const ReadOptions& options = {});
PointCloud readXyz(std::istream& in, const std::string& name, std::uint64_t size,
                   const ReadOptions& options = {});
// PCD (Point Cloud Library) v0.7 and older headers; DATA ascii, binary or binary_compressed (LZF).
// Fields of COUNT 1 become attributes (rgb / rgba unpacked into red, green, blue, alpha uchar); an
// organised cloud's dropped indices are row · WIDTH + column.
PointCloud readPcd(std::istream& in, const std::string& name, std::uint64_t size,
                   const ReadOptions& options = {});
// One line for a log, empty when no point was dropped: "NAME: 1234 invalid points dropped (1200
// NaN/inf, 34 at (0, 0, 0)); 438000 kept".
std::string droppedSummary(const PointCloud& cloud, const std::string& name);

struct PlyWriteOptions {
  ScalarType coordinates = ScalarType::Float64; // Float32 or Float64; world coordinates are written
  bool ascii = false;                           // false: binary_little_endian
  // Writes NaN and infinite coordinates as they are, for files that keep every input point (LABELS.ply);
  // otherwise such a cloud is refused. PointCloud::dropped is never written.
  bool nonFiniteCoordinates = false;
};
// Writes x, y, z and every attribute (as its own ScalarType) as vertex properties.
void writePly(const PointCloud& cloud, std::ostream& out, const PlyWriteOptions& options = {});
void writePly(const PointCloud& cloud, const std::filesystem::path& file,
              const PlyWriteOptions& options = {});

struct LasWriteOptions {
  double scale = 1e-4;     // m per integer step, all axes (0.1 mm)
  int minorVersion = 2;    // LAS 1.minorVersion: 2 or 4
  int pointFormat = 0;     // 0..3 for 1.2, 0..10 for 1.4; attributes with LAS names fill their fields
  bool zeroBounds = false; // true: header min/max x y z all 0 (as phone apps' libLAS writes)
  std::string systemIdentifier = "OTHER";       // header field, at most 32 characters
  std::string generatingSoftware = "pavecloud"; // header field, at most 32 characters
};
// Offset is the cloud's origin; the CRS is written as an OGC WKT VLR when known.
void writeLas(const PointCloud& cloud, std::ostream& out, const LasWriteOptions& options = {});
void writeLas(const PointCloud& cloud, const std::filesystem::path& file,
              const LasWriteOptions& options = {});

// Space separated "x y z attr..." with a header line naming the columns; exact round trip.
void writeXyz(const PointCloud& cloud, std::ostream& out);
void writeXyz(const PointCloud& cloud, const std::filesystem::path& file);

// Writes by extension: .ply, .las, .xyz/.txt/.csv.
void writeCloud(const PointCloud& cloud, const std::filesystem::path& file);

// Runs `write` on a stream to a temporary file beside `file`, then renames it into place. On any
// exception the temporary file is removed and the exception rethrown; `file` is untouched.
void writeAtomically(const std::filesystem::path& file, const std::function<void(std::ostream&)>& write);

// Removes the temporary files of the writeAtomically calls in flight. Async-signal-safe: for a
// SIGINT or SIGTERM handler, so that an interrupted command leaves no partial file either.
void removeTemporaryFiles() noexcept;

} // namespace pave
