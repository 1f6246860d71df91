// Runs the pavecloud command as users script it, capturing its exit status, stdout and stderr.
#pragma once

#include "paths.hpp"
#include "scratch.hpp"

#include <array>
#include <cstdio>
#include <string>
#include <sys/wait.h>

namespace pave::test {

struct CliRun {
  int status = -1;
  std::string out, err;
};

// `args` after the executable; stderr goes through a file in `dir`.
inline CliRun pavecloud(const std::string& args, const Scratch& dir) {
  const std::string errFile = (dir / "stderr.txt").string();
  const std::string cmd = std::string(PAVE_CLI) + " " + args + " 2>" + errFile;
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  std::array<char, 4096> buf{};
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  if (FILE* e = fopen(errFile.c_str(), "r")) {
    while ((n = fread(buf.data(), 1, buf.size(), e)) > 0) r.err.append(buf.data(), n);
    fclose(e);
  }
  return r;
}

} // namespace pave::test
