// Synthetic data generation (issue 3): one 640 × 512 structured-light frame (target < 0.2 s).
#include "pave/synth.hpp"

#include <benchmark/benchmark.h>

#include <ctime>

namespace {

using namespace pave::synth;

// The scene is built once (texture raster, index); the benchmark times rendering one frame from it.
void BM_SynthFrame640x512(benchmark::State& state) {
  const auto scenario = static_cast<Scenario>(state.range(0));
  LaneParams lane;
  lane.scenario = scenario;
  const Surface surface = makeSurface(laneSurface(lane, 1));
  const CameraParams camera;
  const auto poses = sweepPoses(surface, camera, SweepParams{}, 1);
  std::size_t points = 0;
  std::uint64_t seed = 0;
  // CPU time of all threads, so the figure means something on a busy machine: an idle 2-core machine
  // takes about half of it in wall time.
  const std::clock_t cpu0 = std::clock();
  for (auto _ : state) {
    const Frame f = renderFrame(surface, poses[seed % poses.size()], camera, seed + 1);
    ++seed;
    points = f.cloud.size();
    benchmark::DoNotOptimize(f.cloud.x.data());
  }
  state.counters["points"] = static_cast<double>(points);
  state.counters["cpu_all_threads_s"] =
      static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC / static_cast<double>(state.iterations());
  state.SetLabel(std::string(scenarioName(scenario)));
}
BENCHMARK(BM_SynthFrame640x512)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// Building the lane itself: texture raster (0.5 mm cells over 4.25 × 1.1 m), index and bounds.
void BM_SynthLaneSurface(benchmark::State& state) {
  for (auto _ : state) {
    const Surface s = makeSurface(laneSurface(LaneParams{}, 1));
    benchmark::DoNotOptimize(s.maxHeight());
  }
}
BENCHMARK(BM_SynthLaneSurface)->Unit(benchmark::kMillisecond)->UseRealTime();

// A UAV road of 10 m at 10 mm spacing (about 1.3 M points) with its truth.
void BM_SynthRoad10m(benchmark::State& state) {
  RoadParams p;
  p.length = 10;
  for (auto _ : state) {
    const RoadSurvey r = makeRoad(p);
    state.counters["points"] = static_cast<double>(r.cloud.size());
  }
}
BENCHMARK(BM_SynthRoad10m)->Unit(benchmark::kMillisecond)->UseRealTime();

} // namespace
