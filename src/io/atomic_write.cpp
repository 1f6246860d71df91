// Atomic writes: a temporary file beside the target, renamed into place, and the registry of those in
// flight that a signal handler removes. Every writer in src/io/ and the reports use it; it uses no
// reader or writer, so the format files depend on it and never the other way round.
#include "pave/io.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <fstream>
#include <mutex>
#include <random>
#include <system_error>

namespace pave {

namespace fs = std::filesystem;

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

} // namespace pave
