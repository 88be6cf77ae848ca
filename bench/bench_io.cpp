// Reader throughput on the shared recordings: decode cost per frame for each input kind.
// Skips (with an error row) when ../shared/data is absent.
#include "segcat/io.hpp"

#include <benchmark/benchmark.h>

#include <filesystem>

namespace {

std::filesystem::path data(const char* sub) {
  return std::filesystem::path(SEGCAT_SOURCE_DIR) / ".." / "shared" / "data" / sub;
}

// Reads `frames` frames of `path` (re-opening at the end) per benchmark loop.
void readFrames(benchmark::State& state, const std::filesystem::path& path,
                const segcat::SourceOptions& options) {
  if (!std::filesystem::exists(path)) {
    state.SkipWithError("shared data absent");
    return;
  }
  auto source = segcat::openSource(path.string(), options);
  segcat::RgbdFrame frame;
  for (auto _ : state) {
    if (!source->next(frame)) {
      state.PauseTiming();
      source = segcat::openSource(path.string(), options);
      state.ResumeTiming();
      source->next(frame);
    }
    benchmark::DoNotOptimize(frame.depth.data);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["fps"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_SevenScenesJpegPng(benchmark::State& state) {
  segcat::SourceOptions o;
  o.count = 30;
  readFrames(state, data("7scenes-redkitchen-tsdf"), o);
}

void BM_PatternTiff(benchmark::State& state) {
  segcat::SourceOptions o;
  o.color_pattern = "tiff/*_rgb.tiff";
  o.depth_pattern = "tiff/*_depth.tiff";
  o.intrinsics = std::array<double, 4>{525, 525, 320, 240};
  readFrames(state, data("pcl-organized/grabber_sequences"), o);
}

void BM_PcdBinaryCompressed(benchmark::State& state) {
  readFrames(state, data("pcl-organized/grabber_sequences/pcd"), {});
}

BENCHMARK(BM_SevenScenesJpegPng)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PatternTiff)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PcdBinaryCompressed)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
