// Headless Chromium for the tests of the HTML pages: where it is, and a page loaded with its DOM
// after the scripts ran and its console log.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace pave::test {

// The Chromium command, or empty when it is not installed.
inline std::string chromium() {
  for (const char* path : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (std::filesystem::exists(path)) return path;
  return {};
}

// What `make test` says when Chromium is missing.
inline const char* kNoChromium =
    "headless Chromium is not installed (Debian package chromium, which `make test` "
    "installs; it could not be installed here): the HTML page was not loaded in a "
    "browser";

// The command line every load starts with (its profile in `dir`).
inline std::string chromiumCommand(const std::filesystem::path& dir) {
  return chromium() + " --headless --disable-gpu --no-sandbox --hide-scrollbars --user-data-dir=" +
         (dir / "profile").string() + " ";
}

struct LoadedPage {
  int status = -1;
  std::string dom, log; // the DOM once the scripts ran; Chromium's log (console messages as CONSOLE)
};

inline LoadedPage loadPage(const std::filesystem::path& page, const std::filesystem::path& dir) {
  const std::string dom = (dir / "dom.html").string(), log = (dir / "chromium.log").string();
  LoadedPage out;
  out.status = std::system((chromiumCommand(dir) +
                            "--enable-logging=stderr --v=0 --virtual-time-budget=5000 "
                            "--dump-dom file://" +
                            page.string() + " >" + dom + " 2>" + log)
                               .c_str());
  const auto slurp = [](const std::string& f) {
    std::ostringstream s;
    s << std::ifstream(f, std::ios::binary).rdbuf();
    return s.str();
  };
  out.dom = slurp(dom);
  out.log = slurp(log);
  return out;
}

} // namespace pave::test
