// Speed of the segmenter (SPEC §8/§9): per-stage median ms over 7-Scenes frames at 640×480 with 1
// and 2 threads, and the same frames through the peers (OpenCV GraphSegmentation, PCL organized
// connected components) in the same run, printed as ratios at the end.
#include "segcat/eval_segmentation.hpp"
#include "segcat/io.hpp"
#include "segcat/segmentation.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <time.h>
#include <opencv2/core.hpp>

namespace {

// CPU time of the calling thread, ms (the machine is shared: wall time would count others' work).
double cpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

std::filesystem::path dataDir() {
  const char* env = std::getenv("SEGCAT_SHARED_DATA");
  if (env) return env;
  return std::filesystem::path(SEGCAT_SOURCE_DIR) / ".." / "shared" / "data";
}

// Median wall ms per method (filled by the benchmarks, read for the ratio table).
using Medians = std::map<std::string, double>;

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  cv::setNumThreads(1);  // every method on one core (OpenCV would use both for the blur)
  const auto path = dataDir() / "7scenes-redkitchen-tsdf";
  if (!std::filesystem::exists(path)) {
    std::fprintf(stderr, "bench_segmentation: %s absent, nothing to measure\n", path.c_str());
    return 0;
  }
  segcat::SourceOptions options;
  options.step = 30;  // 10 frames spread over the 300 (peers take ~0.1-1 s per frame)
  auto source = segcat::openSource(path.string(), options);
  std::vector<segcat::RgbdFrame> frames;
  for (segcat::RgbdFrame f; source->next(f);) {
    frames.push_back(f);
    frames.back().color = f.color.clone();  // the reader reuses its buffers
    frames.back().depth = f.depth.clone();
  }
  std::printf("7-Scenes redkitchen: %zu frames at %dx%d\n", frames.size(), frames[0].color.cols,
              frames[0].color.rows);
  Medians medians;

  // Full resolution with 1 and 2 threads, then 2×2 blocks (block mode) with 1 thread; a filter
  // 'segcat/threads:1' runs both 1-thread entries.
  for (const auto& [threads, block] : {std::pair{1, 1}, std::pair{2, 1}, std::pair{1, 2}}) {
    const std::string name = "segcat/threads:" + std::to_string(threads) +
                             (block > 1 ? "/block:" + std::to_string(block) : std::string());
    benchmark::RegisterBenchmark(
        name.c_str(),
        [&frames, &medians, threads, block, name](benchmark::State& state) {
          segcat::SegmenterParams params;
          params.threads = threads;
          params.block = block;
          segcat::Segmenter segmenter(params);
          segcat::Segmentation out;
          std::map<std::string, std::vector<double>> stages;
          std::size_t i = 0;
          segmenter.segment(frames[0],
                            out);  // first call sizes the buffers
          for (auto _ : state) {
            segmenter.segment(frames[i++ % frames.size()], out);
            // CPU time of this thread per stage (the machine is
            // shared); with 2 threads the stages' wall time.
            const auto& t = threads == 1 ? segmenter.lastCpuTiming() : segmenter.lastTiming();
            stages["graph"].push_back(t.graph);
            stages["contour"].push_back(t.contour_filter);
            stages["creases"].push_back(t.creases);
            stages["sort"].push_back(t.sort);
            stages["union_find"].push_back(t.union_find);
            stages["joining"].push_back(t.joining);
            stages["cleanup"].push_back(t.cleanup);
            stages["merging"].push_back(t.merging);
            if (block > 1) stages["blocks"].push_back(t.blocks);
            stages["total"].push_back(t.total);
            benchmark::DoNotOptimize(out.segments.data());
          }
          for (const auto& [stage, v] : stages) state.counters[stage + "_ms"] = median(v);
          medians[name] = median(stages["total"]);
        })
        ->Iterations(20 * static_cast<int>(frames.size()))
        ->Unit(benchmark::kMillisecond);
  }

  benchmark::RegisterBenchmark("opencv_graph_segmentation/rgb_defaults",
                               [&](benchmark::State& state) {
                                 std::vector<double> ms;
                                 cv::Mat labels;
                                 std::size_t i = 0;
                                 for (auto _ : state) {
                                   const double start = cpuMs();
                                   segcat::eval::opencvGraphSegment(frames[i++ % frames.size()], {},
                                                                    labels);
                                   ms.push_back(cpuMs() - start);
                                 }
                                 state.counters["total_ms"] = median(ms);
                                 medians["opencv_graph_segmentation"] = median(ms);
                               })
      ->Iterations(static_cast<int>(frames.size()))
      ->Unit(benchmark::kMillisecond);

  for (const std::string comparator : {"euclidean", "rgb-plane"}) {
    const std::string name = "pcl_organized/" + comparator;
    benchmark::RegisterBenchmark(name.c_str(),
                                 [&, comparator, name](benchmark::State& state) {
                                   segcat::eval::PclOrganizedParams params;
                                   params.comparator = comparator;
                                   segcat::eval::PclOrganizedSegmenter pcl(params);
                                   std::vector<double> total, segment;
                                   cv::Mat labels;
                                   std::size_t i = 0;
                                   for (auto _ : state) {
                                     const double start = cpuMs();
                                     pcl.segment(frames[i++ % frames.size()], labels);
                                     total.push_back(cpuMs() - start);
                                     segment.push_back(pcl.lastSegmentMs());
                                   }
                                   state.counters["total_ms"] = median(total);
                                   state.counters["segmentation_only_ms"] = median(segment);
                                   medians[name] = median(total);
                                   medians[name + " (PCL segment() only, wall)"] = median(segment);
                                 })
        ->Iterations(static_cast<int>(frames.size()))
        ->Unit(benchmark::kMillisecond);
  }

  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();

  const double ours = medians["segcat/threads:1"];
  std::printf(
      "\nmedian CPU ms per 640x480 frame (segcat 2 threads: wall), and how many times slower than "
      "segcat (1 thread, %.2f ms):\n",
      ours);
  for (const auto& [name, ms] : medians) {
    std::printf("  %-48s %9.2f ms  %7.1fx\n", name.c_str(), ms, ours > 0 ? ms / ours : 0.0);
  }
  return 0;
}
