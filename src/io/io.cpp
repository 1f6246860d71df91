#include "pave/io.hpp"

#include "detail.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <fstream>
#include <mutex>
#include <random>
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
  switch (detectFormat(head)) {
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
  return cloud;
}

std::string droppedSummary(const PointCloud& cloud, const std::string& name) {
  const DroppedPoints& d = cloud.dropped;
  if (d.count() == 0) return {};
  return name + ": " + std::to_string(d.count()) + " invalid points dropped (" + std::to_string(d.nonFinite) +
         " NaN/inf, " + std::to_string(d.zero) + " at (0, 0, 0)); " + std::to_string(cloud.size()) + " kept";
}

namespace {

// The temporary files being written, in fixed slots that a signal handler can read: a slot's path
// is written before it is marked in use, and it is marked free before it is reused.
constexpr std::size_t kPathBytes = 4096;
struct TemporaryFile {
  std::atomic<bool> used{false};
  std::array<char, kPathBytes> path{};
};
std::array<TemporaryFile, 32> temporaryFiles;

// Claims a slot for `path` while alive; none when all are taken or the path is too long (the
// file is then only removed on an exception).
class TemporaryFileSlot {
public:
  explicit TemporaryFileSlot(const std::string& path) {
    static std::mutex claiming;
    const std::lock_guard lock(claiming);
    if (path.size() >= kPathBytes) return;
    for (TemporaryFile& t : temporaryFiles)
      if (!t.used.load(std::memory_order_acquire)) {
        std::copy(path.begin(), path.end(), t.path.begin());
        t.path[path.size()] = '\0';
        t.used.store(true, std::memory_order_release);
        slot_ = &t;
        return;
      }
  }
  ~TemporaryFileSlot() {
    if (slot_) slot_->used.store(false, std::memory_order_release);
  }
  TemporaryFileSlot(const TemporaryFileSlot&) = delete;
  TemporaryFileSlot& operator=(const TemporaryFileSlot&) = delete;

private:
  TemporaryFile* slot_ = nullptr;
};

} // namespace

void removeTemporaryFiles() noexcept {
  for (TemporaryFile& t : temporaryFiles)
    if (t.used.load(std::memory_order_acquire)) ::unlink(t.path.data());
}

void writeAtomically(const fs::path& file, const std::function<void(std::ostream&)>& write) {
  const fs::path dir = file.has_parent_path() ? file.parent_path() : fs::path(".");
  std::random_device rd;
  std::string tmpName = file.filename().string();
  tmpName.insert(0, 1, '.');
  tmpName.append(".tmp").append(std::to_string(rd() % 1000000));
  const fs::path tmp = dir / tmpName;
  const TemporaryFileSlot slot(tmp.string());
  try {
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      if (!out) throw Error("write", file.string(), {}, "cannot create file in " + dir.string());
      write(out);
      out.flush();
      if (!out) throw Error("write", file.string(), {}, "write failed (disk full?)");
    }
    std::error_code ec;
    fs::rename(tmp, file, ec);
    if (ec) throw Error("write", file.string(), {}, "cannot rename into place: " + ec.message());
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw;
  }
}

void writeCloud(const PointCloud& cloud, const fs::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".ply") return writePly(cloud, file);
  if (ext == ".las") return writeLas(cloud, file);
  if (ext == ".xyz" || ext == ".txt" || ext == ".csv") return writeXyz(cloud, file);
  throw Error("write", file.string(), {}, "unknown output extension '" + ext + "' (use .ply, .las or .xyz)");
}

std::uint64_t physicalMemoryBytes() {
  const long pages = sysconf(_SC_PHYS_PAGES), pageSize = sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || pageSize <= 0) return std::uint64_t{1} << 34;
  return static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(pageSize);
}

} // namespace pave
