// What the table-printing benchmarks (bench_stitch.cpp, bench_segment.cpp) share: the environment
// variables that pick the seeds and scenarios of a run, and their main().
//   PAVE_BENCH_SEEDS=N               seeds 1..N (default 10)
//   PAVE_BENCH_SCENARIOS=smooth,...  only those scenarios (default: smooth, manhole, marking)
#pragma once

#include "pave/core.hpp"
#include "pave/synth.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

namespace bench {

// The integer in environment variable `name`; unset, empty, not a number or below `least`: `fallback`.
inline int intFromEnvironment(const char* name, int fallback, int least) {
  const char* s = std::getenv(name);
  if (!s || !*s) return fallback;
  const int n = std::atoi(s);
  return n >= least && (n != 0 || std::string(s) == "0") ? n : fallback;
}

// PAVE_BENCH_SEEDS: the number of seeds (default 10); below `least` (or not a number) the default.
inline int seedsFromEnvironment(int least = 1) { return intFromEnvironment("PAVE_BENCH_SEEDS", 10, least); }

inline std::vector<pave::synth::Scenario> scenariosFromEnvironment() {
  using pave::synth::Scenario;
  const char* s = std::getenv("PAVE_BENCH_SCENARIOS");
  if (!s || !*s) return {Scenario::Smooth, Scenario::Manhole, Scenario::Marking};
  std::vector<Scenario> out;
  const std::string list = s;
  for (std::size_t start = 0; start <= list.size();) {
    const std::size_t end = std::min(list.find(',', start), list.size());
    if (end > start && list.substr(start, end - start) != "none") // "none": no scenario
      out.push_back(pave::synth::parseScenario(list.substr(start, end - start)));
    start = end + 1;
  }
  return out;
}

// A table benchmark's main(): run() with the allocator keeping freed memory (the sections are large
// and many), an error reported under the program's name with exit status 1.
inline int mainOf(const char* program, int (*run)()) {
  pave::retainFreedMemory();
  try {
    return run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", program, e.what());
    return 1;
  }
}

} // namespace bench
