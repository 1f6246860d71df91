#include "pave/io.hpp"

#include "detail.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <system_error>

namespace pave {

namespace fs = std::filesystem;

namespace {

// PCL writes "# .PCD v0.7 ..." and then VERSION; older files start with FIELDS (or COLUMNS).
bool pcdHeader(std::string_view head) {
  for (std::size_t pos = 0; pos < head.size();) {
    const std::size_t end = std::min(head.find('\n', pos), head.size());
    const auto w = io::words(head.substr(pos, end - pos));
    pos = end + 1;
    if (w.empty() || w[0].front() == '#') continue;
    return w[0] == "VERSION" || w[0] == "FIELDS" || w[0] == "COLUMNS";
  }
  return false;
}

} // namespace

std::string_view formatName(CloudFormat f) {
  switch (f) {
  case CloudFormat::Ply: return "PLY";
  case CloudFormat::Las: return "LAS";
  case CloudFormat::Laz: return "LAZ";
  case CloudFormat::Pcd: return "PCD";
  case CloudFormat::Xyz: return "XYZ";
  case CloudFormat::Unknown: return "unknown";
  }
  return "unknown";
}

CloudFormat detectFormat(std::string_view head) {
  if (head.substr(0, 4) == "ply\n" || head.substr(0, 5) == "ply\r\n") return CloudFormat::Ply;
  if (head.substr(0, 4) == "LASF") {
    // LAS 1.x point data format byte at offset 104; bits 6/7 set mark LASzip compression.
    if (head.size() > 104 && (static_cast<unsigned char>(head[104]) & 0xC0) != 0) return CloudFormat::Laz;
    return CloudFormat::Las;
  }
  if (pcdHeader(head)) return CloudFormat::Pcd; // before the text test: binary data follow its header
  // XYZ: text whose first non-blank, non-comment line starts with a number or a header word.
  bool sawPrintable = false;
  for (char ch : head) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == 0 || (c < 32 && c != '\n' && c != '\r' && c != '\t')) return CloudFormat::Unknown;
    if (!std::isspace(c)) sawPrintable = true;
  }
  return sawPrintable ? CloudFormat::Xyz : CloudFormat::Unknown;
}

namespace {

// The points whose world x, y lie in the window, with their attributes; the dropped (invalid) points
// outside it forgotten (NaN is in no window).
void cutToWindow(PointCloud& cloud, const Eigen::AlignedBox2d& w) {
  const auto inside = [&](const Eigen::Vector3d& p) {
    return p.x() >= w.min().x() && p.x() < w.max().x() && p.y() >= w.min().y() && p.y() < w.max().y();
  };
  std::size_t kept = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!inside(cloud.world(i))) continue;
    cloud.x[kept] = cloud.x[i], cloud.y[kept] = cloud.y[i], cloud.z[kept] = cloud.z[i];
    for (Attribute& a : cloud.attributes) a.values[kept] = a.values[i];
    ++kept;
  }
  cloud.resize(kept);
  DroppedPoints& d = cloud.dropped;
  DroppedPoints in;
  for (std::size_t k = 0; k < d.index.size(); ++k) {
    if (!inside(d.xyz[k])) continue;
    in.index.push_back(d.index[k]);
    in.xyz.push_back(d.xyz[k]);
    (d.xyz[k].allFinite() ? in.zero : in.nonFinite) += 1;
  }
  d = std::move(in);
}

} // namespace

PointCloud readCloud(const fs::path& file, const ReadOptions& options) {
  const std::string name = file.string();
  std::error_code ec;
  const auto status = fs::status(file, ec);
  if (ec || !fs::exists(status)) throw Error("read", name, {}, "no such file");
  if (fs::is_directory(status)) throw Error("read", name, {}, "is a directory, not a point-cloud file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error("read", name, {}, "cannot open for reading");
  const auto size = static_cast<std::uint64_t>(fs::file_size(file, ec));
  if (ec) throw Error("read", name, {}, "cannot determine the file size");
  if (size == 0) throw Error("read", name, {}, "file is empty");

  std::string head(static_cast<std::size_t>(std::min<std::uint64_t>(size, 4096)), '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  in.clear();
  in.seekg(0);
  PointCloud cloud;
  const CloudFormat format = detectFormat(head);
  switch (format) {
  case CloudFormat::Ply: cloud = readPly(in, name, size, options); break;
  case CloudFormat::Las: cloud = readLas(in, name, size, options); break;
  case CloudFormat::Pcd: cloud = readPcd(in, name, size, options); break;
  case CloudFormat::Xyz: cloud = readXyz(in, name, size, options); break;
  case CloudFormat::Laz:
    throw Error("las", name, {},
                "LAZ (compressed LAS) is not read; decompress it first, e.g. `laszip -i in.laz -o out.las` "
                "or `pdal translate in.laz out.las`");
  case CloudFormat::Unknown:
    throw Error("read", name, io::bytePlace(0),
                "unknown format (expected PLY, LAS, PCD or XYZ/TXT/CSV text)");
  }
  if (!options.attributes) cloud.attributes.clear(); // the formats that read them (PCD, XYZ)
  if (options.window && format != CloudFormat::Las) cutToWindow(cloud, *options.window);
  return cloud;
}

std::string droppedSummary(const PointCloud& cloud, const std::string& name) {
  const DroppedPoints& d = cloud.dropped;
  if (d.count() == 0) return {};
  return name + ": " + std::to_string(d.count()) + " invalid points dropped (" + std::to_string(d.nonFinite) +
         " NaN/inf, " + std::to_string(d.zero) + " at (0, 0, 0)); " + std::to_string(cloud.size()) + " kept";
}

void writeCloud(const PointCloud& cloud, const fs::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".ply") return writePly(cloud, file);
  if (ext == ".las") return writeLas(cloud, file);
  if (ext == ".xyz" || ext == ".txt" || ext == ".csv") return writeXyz(cloud, file);
  throw Error("write", file.string(), {}, "unknown output extension '" + ext + "' (use .ply, .las or .xyz)");
}

} // namespace pave
