// pavecloud demo [-o DIR]: the embedded example survey, end to end.
//
// Until the synthetic survey lands (issue 3), the demo makes a small tilted road patch in a UTM
// zone, writes it in each supported format, reads each back and reports what `info` sees.
#include "commands.hpp"

#include "pave/io.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <numbers>
#include <random>

namespace pave::cli {

namespace {

PointCloud demoPatch(std::uint64_t seed) {
  PointCloud cloud;
  cloud.origin = {731000.0, 4561000.0, 0.0};
  cloud.crs.epsg = 32634; // WGS 84 / UTM zone 34N
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.0005);
  Attribute intensity{"intensity", ScalarType::UInt16, {}};
  const double spacing = 0.005; // m
  for (double v = 0; v < 2.0; v += spacing)
    for (double u = 0; u < 2.0; u += spacing) {
      // 2 % cross slope, 1 % grade, and a 15 mm rut 0.6 m wide centred at u = 1 m.
      const double rut =
          std::abs(u - 1.0) < 0.3 ? -0.015 * std::cos((u - 1.0) / 0.3 * std::numbers::pi / 2) : 0.0;
      cloud.push_back(731245.1234 + u, 4561020.5678 + v, 312.0 + 0.02 * u + 0.01 * v + rut + noise(rng));
      intensity.values.push_back(1000 + 500 * std::sin(u * 40) * std::cos(v * 30));
    }
  cloud.attributes.push_back(std::move(intensity));
  return cloud;
}

} // namespace

void addDemo(CLI::App& app, const Globals& globals) {
  auto dir = std::make_shared<std::string>("pavecloud-demo");
  CLI::App* cmd =
      app.add_subcommand("demo", "Run the embedded example survey end to end and write its outputs");
  cmd->add_option("-o,--output", *dir, "output directory")->capture_default_str();
  cmd->callback([dir, &globals] {
    namespace fs = std::filesystem;
    fs::create_directories(*dir);
    const auto t0 = std::chrono::steady_clock::now();
    const PointCloud patch = demoPatch(1);
    globals.log() << "demo: made a " << patch.size() << "-point road patch in UTM zone 34N\n";
    for (const char* name : {"patch.las", "patch.ply", "patch.xyz"}) {
      const fs::path file = fs::path(*dir) / name;
      writeCloud(patch, file);
      const PointCloud back = readCloud(file);
      const CloudStats s = cloudStats(back);
      double worst = 0;
      for (std::size_t i = 0; i < back.size(); ++i)
        worst = std::max(worst, (back.world(i) - patch.world(i)).norm());
      std::cout << file.string() << ": " << s.points << " points, " << std::lround(s.density)
                << " points/m², z " << s.bounds.min.z() << " .. " << s.bounds.max.z()
                << " m, round trip within " << worst * 1000 << " mm\n";
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << "demo finished in " << seconds << " s; outputs in " << *dir << '\n';
  });
}

} // namespace pave::cli
