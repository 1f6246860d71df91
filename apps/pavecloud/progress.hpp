// A one-line progress bar on stderr, drawn only when stderr is a terminal (and not with -q): scripts
// and logs see none of it.
#pragma once

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <string_view>

namespace pave::cli {

class ProgressBar {
public:
  ProgressBar(std::string title, bool wanted)
      : title_(std::move(title)), on_(wanted && isatty(STDERR_FILENO)) {}
  ~ProgressBar() { clear(); }
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  // `fraction` of the whole run done, now doing `stage`.
  void show(double fraction, std::string_view stage) {
    if (!on_) return;
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(std::clamp(fraction, 0.0, 1.0) * kWidth + 0.5);
    std::fprintf(stderr, "\r%s [%s%s] %3d %% %-28.28s", title_.c_str(), std::string(filled, '#').c_str(),
                 std::string(kWidth - filled, '.').c_str(), static_cast<int>(fraction * 100 + 0.5),
                 std::string(stage).c_str());
    std::fflush(stderr);
    shown_ = true;
  }
  // Removes the bar, so that the next line starts clean.
  void clear() {
    if (!shown_) return;
    std::fprintf(stderr, "\r%*s\r", static_cast<int>(title_.size()) + 72, "");
    std::fflush(stderr);
    shown_ = false;
  }

private:
  std::string title_;
  bool on_ = false, shown_ = false;
};

} // namespace pave::cli
