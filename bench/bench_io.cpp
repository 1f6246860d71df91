// Reading speed: a 10 M point binary PLY and a 10 M point LAS, from the page cache, one core.
// Target (issue 2): at least 30 M points/s each.
#include "pave/io.hpp"

#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <random>

namespace {

namespace fs = std::filesystem;

constexpr std::size_t kPoints = 10'000'000;

// Removes the generated files when the benchmark exits.
struct Files {
  std::map<std::string, fs::path> byName;
  ~Files() {
    std::error_code ec;
    for (const auto& [name, file] : byName) fs::remove(file, ec);
  }
};

// A UTM-placed road-like cloud with intensity, written once per format and reused.
const fs::path& benchFile(const std::string& name) {
  static Files files;
  auto it = files.byName.find(name);
  if (it != files.byName.end()) return it->second;
  pave::PointCloud c;
  c.origin = {731000, 4561000, 300};
  c.resize(kPoints);
  auto& intensity = c.addAttribute("intensity", pave::ScalarType::UInt16);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  for (std::size_t i = 0; i < kPoints; ++i) {
    c.x[i] = 245 + 100 * u(rng);
    c.y[i] = 20 + 4 * u(rng);
    c.z[i] = 12 + 0.01 * u(rng);
    intensity.values[i] = std::floor(65535 * u(rng));
  }
  const fs::path file = fs::temp_directory_path() / ("pavecloud-bench-" + name);
  if (name == "float.ply") {
    pave::writePly(c, file, {.coordinates = pave::ScalarType::Float32});
  } else {
    pave::writeCloud(c, file);
  }
  return files.byName.emplace(name, file).first->second;
}

void readBench(benchmark::State& state, const std::string& name) {
  const fs::path& file = benchFile(name);
  (void)pave::readCloud(file); // warm the page cache
  for (auto _ : state) {
    pave::PointCloud c = pave::readCloud(file);
    benchmark::DoNotOptimize(c.x.data());
  }
  state.counters["Mpoints/s"] =
      benchmark::Counter(static_cast<double>(kPoints) * static_cast<double>(state.iterations()) / 1e6,
                         benchmark::Counter::kIsRate);
  state.counters["MiB"] = static_cast<double>(fs::file_size(file)) / (1 << 20);
}

void BM_ReadPlyBinaryFloat10M(benchmark::State& s) { readBench(s, "float.ply"); }
void BM_ReadPlyBinaryDouble10M(benchmark::State& s) { readBench(s, "double.ply"); }
void BM_ReadLas10M(benchmark::State& s) { readBench(s, "cloud.las"); }

BENCHMARK(BM_ReadPlyBinaryFloat10M)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_ReadPlyBinaryDouble10M)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_ReadLas10M)->Unit(benchmark::kMillisecond)->MinTime(2.0);

} // namespace
