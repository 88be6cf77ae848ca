// Speed of the synthetic renderer (issue 3: >= 15 frames/s at 640x480 on one core): office-tour
// along its robot path, with the full sensor model and without it (--no-noise).
#include "segcat/synth.hpp"

#include <benchmark/benchmark.h>

namespace {

void renderOfficeTour(benchmark::State& state, bool noise, int width, int height) {
  using namespace segcat::synth;
  const Scene scene = makeScene("office-tour", 1);
  SynthParams params;
  params.setResolution(width, height);
  params.sensor.enabled = noise;
  const auto poses = makeCameraPath(scene, PathKind::robot, 300, 1, params.path);
  Renderer renderer(scene, params, 1);
  segcat::RgbdFrame frame;
  FrameTruth truth;
  std::size_t i = 0;
  for (auto _ : state) {
    renderer.render(poses[i % poses.size()], static_cast<int>(i % poses.size()), frame, truth);
    benchmark::DoNotOptimize(frame.depth.data);
    i += 7;  // spread the measured frames over the whole path
  }
  state.counters["fps"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["parts"] = [&] {
    double n = 0;
    for (const auto& o : scene.objects) n += static_cast<double>(o.parts.size());
    return n;
  }();
}

void BM_SynthOfficeTour640(benchmark::State& s) {
  renderOfficeTour(s, true, 640, 480);
}
void BM_SynthOfficeTour640NoNoise(benchmark::State& s) {
  renderOfficeTour(s, false, 640, 480);
}
void BM_SynthOfficeTour320(benchmark::State& s) {
  renderOfficeTour(s, true, 320, 240);
}

}  // namespace

BENCHMARK(BM_SynthOfficeTour640)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_SynthOfficeTour640NoNoise)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_SynthOfficeTour320)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK_MAIN();
