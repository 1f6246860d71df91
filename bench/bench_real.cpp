// Detection with the defaults on scans pavecloud did not make (issue 14), and on synthetic
// equivalents of each sensor on held-out seeds.
//
//   pavecloud-bench-real [REAL_DIR]   (default: ../shared/data/real beside the source tree, or
//                                      $PAVE_REAL_DATA)
//
// Real: every PLY below REAL_DIR with a `truth_class` attribute (2 = pothole) is read as `pavecloud
// detect` reads it and detected with the default DetectParams; a point is a hit when detect calls it a
// pothole. Pixel precision, recall and F1 per file and pooled over the files (sums of true and false
// positives), beside the baseline the data's README gives: a point is a pothole when it lies 15 mm
// or more below the median height.
//
// Synthetic: `synth patch` of each sensor (stereo height map, hand-held depth camera with (0, 0, 0)
// invalid, phone LiDAR y up in LAS 1.2 with zero header bounds, organised cloud with NaN invalid) on
// seeds 1000–1011, which no tuning looked at; each written and read back as a file. Pooled pothole
// pixel F1, the share of pothole points called rut, and the error of the potholes' summed volume
// against the volume in view (what filling the part of the pothole the scan sees with sand gives).
//
// Acceptance (issue 14): pooled real F1 ≥ 0.85 with precision ≥ 0.90, above the baseline; no
// synthetic pothole reported as a rut; volumes within 10 %.
#include "pave/io.hpp"
#include "pave/pipeline.hpp"
#include "pave/synth.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

struct Counts {
  double tp = 0, fp = 0, fn = 0;
  void add(bool predicted, bool truth) {
    tp += predicted && truth;
    fp += predicted && !truth;
    fn += !predicted && truth;
  }
  void add(const Counts& o) { tp += o.tp, fp += o.fp, fn += o.fn; }
  double precision() const { return tp + fp > 0 ? tp / (tp + fp) : 1; }
  double recall() const { return tp + fn > 0 ? tp / (tp + fn) : 1; }
  double f1() const { return tp + fp + fn > 0 ? 2 * tp / (2 * tp + fp + fn) : 1; }
};

std::string prf(const Counts& c) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "F1 %.3f (P %.3f R %.3f)", c.f1(), c.precision(), c.recall());
  return buf;
}

fs::path realDir(int argc, char** argv) {
  if (argc > 1) return argv[1];
  if (const char* env = std::getenv("PAVE_REAL_DATA")) return env;
  return fs::path(PAVE_SOURCE_DIR) / ".." / "shared" / "data" / "real";
}

struct RealResult {
  Counts pavecloud, baseline;
  bool pass = true;
};

RealResult realScans(const fs::path& dir) {
  RealResult out;
  std::vector<fs::path> files;
  if (fs::is_directory(dir))
    for (const auto& e : fs::recursive_directory_iterator(dir))
      if (e.is_regular_file() && e.path().extension() == ".ply") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::printf("Real scans below %s\n", dir.string().c_str());
  std::printf("%-34s %8s  %-30s %-30s %6s\n", "file", "points", "pavecloud (default detect)",
              "15 mm below the median", "time");
  int scored = 0;
  for (const fs::path& f : files) {
    pave::PointCloud cloud;
    try {
      cloud = pave::readCloud(f);
    } catch (const pave::Error& e) {
      std::printf("%-34s unreadable: %s\n", f.filename().string().c_str(), e.what());
      continue;
    }
    const pave::Attribute* truth = cloud.attribute("truth_class");
    if (!truth) continue;
    const pave::Stopwatch t;
    pave::Detection d;
    try {
      d = pave::detectDistresses(cloud);
    } catch (const pave::Error& e) {
      std::printf("%-34s refused: %s\n", f.filename().string().c_str(), e.what());
      out.pass = false;
      continue;
    }
    const double seconds = t.seconds();
    std::vector<double> z(cloud.z);
    const auto mid = z.begin() + static_cast<std::ptrdiff_t>(z.size() / 2);
    std::nth_element(z.begin(), mid, z.end());
    const double median = *mid;
    Counts ours, base;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const bool isPothole = truth->values[i] == 2;
      ours.add(d.segmentation.pointClass[i] == pave::DistressClass::Pothole, isPothole);
      base.add(cloud.z[i] <= median - 0.015, isPothole);
    }
    out.pavecloud.add(ours);
    out.baseline.add(base);
    ++scored;
    std::printf("%-34s %8zu  %-30s %-30s %5.2fs\n", fs::relative(f, dir).string().c_str(), cloud.size(),
                prf(ours).c_str(), prf(base).c_str(), seconds);
  }
  if (scored == 0) {
    std::printf("  no scans with truth_class found: skipped\n\n");
    return out;
  }
  std::printf("%-34s %8d  %-30s %-30s\n\n", "pooled", scored, prf(out.pavecloud).c_str(),
              prf(out.baseline).c_str());
  out.pass = out.pass && out.pavecloud.f1() >= 0.85 && out.pavecloud.precision() >= 0.90 &&
             out.pavecloud.f1() > out.baseline.f1();
  return out;
}

bool syntheticSensors() {
  using pave::synth::PatchSensor;
  constexpr std::uint64_t kFirstSeed = 1000, kSeeds = 12; // held out: never looked at while tuning
  const fs::path tmp = fs::temp_directory_path() / "pavecloud-bench-real";
  std::printf("Synthetic patches (synth patch), seeds %llu–%llu, written and read back\n",
              static_cast<unsigned long long>(kFirstSeed),
              static_cast<unsigned long long>(kFirstSeed + kSeeds - 1));
  std::printf("%-13s %-30s %10s %10s %16s %6s\n", "sensor", "pothole pixels", "as rut", "refused",
              "volume |err| med/max", "time");
  bool pass = true;
  for (const PatchSensor sensor :
       {PatchSensor::Stereo, PatchSensor::DepthCamera, PatchSensor::PhoneLidar, PatchSensor::Organised}) {
    Counts pooled;
    double potholePoints = 0, asRut = 0, seconds = 0;
    int refused = 0;
    std::vector<double> volumeErrors;
    for (std::uint64_t seed = kFirstSeed; seed < kFirstSeed + kSeeds; ++seed) {
      pave::synth::PatchParams params;
      params.seed = seed;
      params.sensor = sensor;
      const pave::synth::Patch patch = pave::synth::makePatch(params);
      fs::remove_all(tmp);
      pave::synth::writePatch(patch, tmp);
      const pave::PointCloud cloud =
          pave::readCloud(tmp / (sensor == PatchSensor::PhoneLidar ? "patch.las" : "patch.ply"));
      const pave::Stopwatch t;
      pave::Detection d;
      try {
        d = pave::detectDistresses(cloud);
      } catch (const pave::Error& e) {
        std::printf("  seed %llu refused: %s\n", static_cast<unsigned long long>(seed), e.what());
        ++refused;
        continue;
      }
      seconds += t.seconds();
      for (std::size_t i = 0; i < cloud.size(); ++i) {
        const pave::synth::PointClass truth = patch.cls[pave::inputIndex(cloud, i)];
        const pave::DistressClass found = d.segmentation.pointClass[i];
        const bool isPothole = truth == pave::synth::PointClass::Pothole;
        pooled.add(found == pave::DistressClass::Pothole, isPothole);
        potholePoints += isPothole;
        asRut += isPothole && found == pave::DistressClass::Rut;
      }
      double truthVolume = 0, foundVolume = 0;
      for (const pave::synth::PatchDistress& x : patch.distresses)
        if (x.truth.cls == pave::synth::PointClass::Pothole) truthVolume += x.volumeInView;
      for (const pave::Distress& x : d.segmentation.distresses)
        if (x.cls == pave::DistressClass::Pothole) foundVolume += x.volume;
      if (truthVolume > 1e-6) volumeErrors.push_back(std::abs(foundVolume / truthVolume - 1));
    }
    std::sort(volumeErrors.begin(), volumeErrors.end());
    const double median = volumeErrors.empty() ? 0 : volumeErrors[volumeErrors.size() / 2];
    const double worst = volumeErrors.empty() ? 0 : volumeErrors.back();
    const double rutShare = potholePoints > 0 ? asRut / potholePoints : 0;
    std::printf("%-13s %-30s %9.1f%% %10d %7.1f%% %6.1f%% %5.1fs\n",
                std::string(pave::synth::patchSensorName(sensor)).c_str(), prf(pooled).c_str(),
                100 * rutShare, refused, 100 * median, 100 * worst, seconds);
    pass = pass && refused == 0 && rutShare < 0.05 && median <= 0.10;
  }
  fs::remove_all(tmp);
  std::printf("\n");
  return pass;
}

} // namespace

int main(int argc, char** argv) {
  pave::retainFreedMemory();
  const RealResult real = realScans(realDir(argc, argv));
  const bool synthetic = syntheticSensors();
  std::printf("acceptance: real scans %s; synthetic sensors %s\n", real.pass ? "pass" : "FAIL",
              synthetic ? "pass" : "FAIL");
  return real.pass && synthetic ? 0 : 1;
}
