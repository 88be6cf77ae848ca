// Reader throughput on the shared recordings: decode cost per frame for each input kind; and the
// cost of writing the frame images (FrameImageWriter against cv::imwrite with OpenCV's fastest
// preset, docs/architecture.md "PNG settings"). Skips (with an error row) when ../shared/data is
// absent.
#include "segcat/core.hpp"
#include "segcat/frame_images.hpp"
#include "segcat/io.hpp"
#include "segcat/output.hpp"
#include "segcat/segmentation.hpp"

#include <benchmark/benchmark.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <unistd.h>

#include <filesystem>
#include <vector>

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

// 30 real 7-Scenes colour frames as overlays (a photograph compresses as an overlay does) and
// their segmenter label images (16-bit).
struct FrameImages {
  std::vector<cv::Mat> overlays, labels;
};
const FrameImages& frameImages() {
  static const FrameImages images = [] {
    FrameImages f;
    const auto dir = data("7scenes-redkitchen-tsdf");
    if (!std::filesystem::exists(dir)) return f;
    segcat::SourceOptions o;
    o.count = 30;
    auto source = segcat::openSource(dir.string(), o);
    segcat::Segmenter segmenter;
    segcat::RgbdFrame frame;
    while (source->next(frame)) {
      f.overlays.push_back(frame.color.clone());
      segcat::Segmentation segmentation;
      segmenter.segment(frame, segmentation);
      cv::Mat labels;
      segmentation.labels.convertTo(labels, CV_16U);
      f.labels.push_back(labels);
    }
    return f;
  }();
  return images;
}

// Argument 0: FrameImageWriter (libdeflate); 1: cv::imwrite, OpenCV's preset (no parameters).
void BM_WriteOverlayAndLabels(benchmark::State& state) {
  const FrameImages& f = frameImages();
  if (f.overlays.empty()) {
    state.SkipWithError("shared data absent");
    return;
  }
  const auto dir =
      std::filesystem::temp_directory_path() / ("segcat-bench-png-" + std::to_string(::getpid()));
  segcat::OutputFolder folder(dir, true);
  const segcat::FrameImageWriter writer(folder);
  std::filesystem::create_directories(folder.staging() / "overlay");
  cv::Mat scratch;
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ % f.overlays.size();
    if (state.range(0) == 0) {
      writer.writeOverlay(static_cast<int>(k), f.overlays[k]);
      writer.writeLabels(static_cast<int>(k), f.labels[k], scratch);
    } else {
      const auto name = segcat::frameFileName(static_cast<int>(k));
      cv::imwrite((folder.staging() / "overlay" / name).string(), f.overlays[k]);
      cv::imwrite((folder.staging() / "overlay" / ("l" + name)).string(), f.labels[k]);
    }
  }
}

BENCHMARK(BM_SevenScenesJpegPng)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WriteOverlayAndLabels)->Unit(benchmark::kMillisecond)->Arg(0)->Arg(1)->Arg(0)->Arg(1);
BENCHMARK(BM_PatternTiff)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PcdBinaryCompressed)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
