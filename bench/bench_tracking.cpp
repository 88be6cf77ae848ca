// Speed of the feature extractor and the particle tracker on real 640x480 frames (7-Scenes
// redkitchen, segmented by our Segmenter beforehand), one core. Targets (issue 5): features ≤ 1 ms,
// tracking ≤ 1.5 ms per frame (median). Also the whole detect pipeline with 5 categories (thesis
// Table 6.4; issue 6: ≤ 8 ms, matching ≤ 0.5 ms), and how it scales with the image size and the
// number of categories (issue 12). Counts heap allocations per frame in steady state.
#include "segcat/features.hpp"
#include "segcat/io.hpp"
#include "segcat/motion.hpp"
#include "segcat/pipeline.hpp"
#include "segcat/segmentation.hpp"
#include "segcat/tracking.hpp"

#include <benchmark/benchmark.h>
#include <opencv2/imgproc.hpp>

#include <time.h>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <new>
#include <vector>

#include "allocation_counter.hpp"
#include "bench_store.hpp"

namespace {

struct Frames {
  std::vector<segcat::RgbdFrame> frames;
  std::vector<segcat::Segmentation> segmentations;
  std::vector<std::vector<segcat::SegmentFeatureVector>> sfvs;
  std::string error;
};

std::filesystem::path dataDir() {
  if (const char* env = std::getenv("SEGCAT_SHARED_DATA"); env != nullptr && *env != '\0')
    return env;
  return std::filesystem::path(SEGCAT_SOURCE_DIR) / ".." / "shared" / "data";
}

// 60 consecutive real frames, segmented once (not timed here).
const Frames& realFrames() {
  static const Frames frames = [] {
    Frames f;
    const auto dir = dataDir() / "7scenes-redkitchen-tsdf";
    if (!std::filesystem::exists(dir)) {
      f.error = "shared data absent: " + dir.string();
      return f;
    }
    segcat::SourceOptions options;
    options.count = 60;
    auto source = segcat::openSource(dir.string(), options);
    segcat::Segmenter segmenter;
    segcat::FeatureExtractor extractor;
    segcat::RgbdFrame frame;
    while (source->next(frame)) {
      f.frames.push_back(frame);
      f.frames.back().color = frame.color.clone();
      f.frames.back().depth = frame.depth.clone();
      f.segmentations.emplace_back();
      segmenter.segment(f.frames.back(), f.segmentations.back());
      f.segmentations.back().labels = f.segmentations.back().labels.clone();
      f.sfvs.emplace_back();
      extractor.extract(f.frames.back(), f.segmentations.back(), f.sfvs.back());
    }
    return f;
  }();
  return frames;
}

// CPU time of this thread, ms: on a shared machine wall time also counts other people's builds.
double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// Wall and thread-CPU time of each timed call and the heap allocations from construction on,
// reported as the benchmarks' median_ms, median_cpu_ms and allocs_per_frame counters.
class StepTimes {
 public:
  StepTimes() {
    ms_.reserve(1 << 16);
    cpu_.reserve(1 << 16);
    allocations_ = segcat::bench::g_allocations.load();  // after its own two reservations
  }
  template <class Fn>
  void time(Fn&& fn) {
    const double cpu_start = threadCpuMs();
    const auto start = std::chrono::steady_clock::now();
    fn();
    ms_.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
            .count());
    cpu_.push_back(threadCpuMs() - cpu_start);
  }
  // Reads the allocation count first: the medians' copies and the counters' map nodes allocate.
  void report(benchmark::State& state) const {
    const std::int64_t allocations = segcat::bench::g_allocations.load() - allocations_;
    state.counters["allocs_per_frame"] =
        static_cast<double>(allocations) / static_cast<double>(state.iterations());
    state.counters["median_ms"] = median(ms_);
    state.counters["median_cpu_ms"] = median(cpu_);
  }

 private:
  std::vector<double> ms_, cpu_;
  std::int64_t allocations_ = 0;
};

// The frame order the tracking benchmarks play: forwards then backwards, so that consecutive
// frames stay neighbours.
std::size_t pingPong(std::size_t step, std::size_t n) {
  const std::size_t phase = step % (2 * n - 2);
  return phase < n ? n - 1 - phase : phase - (n - 1);
}

void BM_Features(benchmark::State& state) {
  const Frames& f = realFrames();
  if (!f.error.empty()) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  segcat::FeatureExtractor extractor;
  std::vector<segcat::SegmentFeatureVector> out;
  for (std::size_t i = 0; i < f.frames.size(); ++i)
    extractor.extract(f.frames[i], f.segmentations[i], out);
  StepTimes times;
  std::size_t i = 0;
  double segments = 0;
  for (auto _ : state) {
    times.time([&] { extractor.extract(f.frames[i], f.segmentations[i], out); });
    benchmark::DoNotOptimize(out.data());
    segments += static_cast<double>(out.size());
    i = (i + 1) % f.frames.size();
  }
  times.report(state);
  state.counters["segments"] = segments / static_cast<double>(state.iterations());
}

void BM_Tracking(benchmark::State& state) {
  const Frames& f = realFrames();
  if (!f.error.empty()) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  segcat::ParticleTracker tracker;
  segcat::TrackedFrame out;
  // Warm up over the sequence (buffers reach their steady size), then time it again and again;
  // the sequence is played forwards then backwards so that consecutive frames stay neighbours.
  for (std::size_t i = 0; i < f.frames.size(); ++i)
    tracker.track(f.segmentations[i], f.sfvs[i], out);
  StepTimes times;
  const std::size_t n = f.frames.size();
  std::size_t step = 0;
  for (auto _ : state) {
    const std::size_t i = pingPong(step++, n);
    times.time([&] { tracker.track(f.segmentations[i], f.sfvs[i], out); });
    benchmark::DoNotOptimize(out.segments.data());
  }
  times.report(state);
}

// The camera motion from frame `from` to frame `to` by the dataset's poses.
std::optional<Eigen::Isometry3d> poseMotion(const segcat::RgbdFrame& from,
                                            const segcat::RgbdFrame& to) {
  if (!from.world_from_camera || !to.world_from_camera) return std::nullopt;
  return to.world_from_camera->inverse() * *from.world_from_camera;
}

// The motion-compensated tracker with the dataset's poses (MotionParams "pose").
void BM_TrackingWithMotion(benchmark::State& state) {
  const Frames& f = realFrames();
  if (!f.error.empty()) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  const std::size_t n = f.frames.size();
  std::vector<std::optional<Eigen::Isometry3d>> motion(2 * n - 2);
  for (std::size_t step = 0; step < motion.size(); ++step) {
    motion[step] =
        poseMotion(f.frames[pingPong(step + motion.size() - 1, n)], f.frames[pingPong(step, n)]);
  }
  segcat::ParticleTracker tracker;
  segcat::TrackedFrame out;
  for (std::size_t step = 0; step < motion.size(); ++step) {
    const std::size_t i = pingPong(step, n);
    tracker.track(f.segmentations[i], f.sfvs[i], f.frames[i].depth, f.frames[i].intrinsics,
                  motion[step], out);
  }
  StepTimes times;
  std::size_t step = 0;
  double moved = 0;
  for (auto _ : state) {
    const std::size_t i = pingPong(step, n);
    times.time([&] {
      tracker.track(f.segmentations[i], f.sfvs[i], f.frames[i].depth, f.frames[i].intrinsics,
                    motion[step % motion.size()], out);
    });
    benchmark::DoNotOptimize(out.segments.data());
    moved += tracker.movedParticles();
    ++step;
  }
  times.report(state);
  state.counters["moved_particles"] = moved / static_cast<double>(state.iterations());
}

// OpenCV rgbd odometry between consecutive frames, including the downscaling and the pyramids of
// the new frame. Argument: 0 the MotionParams defaults (ICPOdometry at 160×120), 1 ICP at 320×240,
// 2 RgbdOdometry at 160×120, 3 FastICPOdometry at 160×120.
void BM_Odometry(benchmark::State& state) {
  const Frames& f = realFrames();
  if (!f.error.empty()) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  segcat::MotionParams params;
  params.source = "odometry";
  if (state.range(0) == 1) params.odometry_width = 320;
  if (state.range(0) == 2) params.odometry = "rgbd";
  if (state.range(0) == 3) params.odometry = "fast_icp";
  segcat::MotionEstimator estimator(params);
  const std::size_t n = f.frames.size();
  for (std::size_t step = 0; step < 2 * n - 2; ++step)
    estimator.estimate(f.frames[pingPong(step, n)]);
  std::vector<double> error_mm;
  error_mm.reserve(1 << 14);
  StepTimes times;
  const std::int64_t failures = estimator.failures();
  std::size_t step = 0;
  for (auto _ : state) {
    const std::size_t i = pingPong(step, n);
    segcat::FrameMotion m;
    times.time([&] { m = estimator.estimate(f.frames[i]); });
    const auto truth = poseMotion(f.frames[pingPong(step + 2 * n - 3, n)], f.frames[i]);
    if (m.current_from_previous && truth) {
      error_mm.push_back((m.current_from_previous->inverse() * *truth).translation().norm() * 1e3);
    }
    ++step;
  }
  const double iterations = static_cast<double>(state.iterations());
  times.report(state);
  state.counters["failed_share"] =
      static_cast<double>(estimator.failures() - failures) / iterations;
  state.counters["median_error_mm"] = median(error_mm);
}

// Pipeline::process (segment → features → motion from the poses → track → match against the
// 5-category store of bench_store.hpp) on the real frames played forwards and backwards: per-stage
// median wall ms as the pipeline reports it, and the median thread CPU time of the whole call.
void BM_DetectPipeline(benchmark::State& state) {
  const Frames& f = realFrames();
  if (!f.error.empty()) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  segcat::Pipeline pipeline;
  pipeline.setTemplates(segcat::bench::fiveCategories());
  // Warm-up: two rounds of the ping-pong order, so that every per-frame buffer (sized by the
  // segment and region counts, which the tracker's priors keep changing) reaches its capacity.
  const std::size_t frames = f.frames.size();
  for (std::size_t k = 0; k < 4 * frames - 4; ++k) pipeline.process(f.frames[pingPong(k, frames)]);
  std::vector<double> segment, features, motion, track, match, total, cpu;
  for (auto* v : {&segment, &features, &motion, &track, &match, &total, &cpu}) v->reserve(1 << 14);
  const std::int64_t allocations = segcat::bench::g_allocations.load();
  const std::size_t n = f.frames.size();
  std::size_t step = 0;
  double detections = 0;
  for (auto _ : state) {
    const std::size_t i = pingPong(step, n);
    const double cpu_start = threadCpuMs();
    const segcat::PipelineResult& r = pipeline.process(f.frames[i]);
    cpu.push_back(threadCpuMs() - cpu_start);
    segment.push_back(r.timing_ms.segment);
    features.push_back(r.timing_ms.features);
    motion.push_back(r.timing_ms.motion);
    track.push_back(r.timing_ms.track);
    match.push_back(r.timing_ms.match);
    total.push_back(r.timing_ms.total);
    detections += static_cast<double>(r.detections.size());
    ++step;
  }
  const double iterations = static_cast<double>(state.iterations());
  // Read before the medians' copies and the counters' map nodes, which allocate.
  const std::int64_t allocated = segcat::bench::g_allocations.load() - allocations;
  state.counters["allocs_per_frame"] = static_cast<double>(allocated) / iterations;
  state.counters["segment_ms"] = median(segment);
  state.counters["features_ms"] = median(features);
  state.counters["motion_ms"] = median(motion);
  state.counters["track_ms"] = median(track);
  state.counters["match_ms"] = median(match);
  state.counters["total_ms"] = median(total);
  state.counters["median_cpu_ms"] = median(cpu);
  state.counters["detections"] = detections / iterations;
}

// The real frames at `width` × `height` (issue 12's scaling table): colour resized (area or
// linear), depth by nearest neighbour (no reading is invented), intrinsics scaled with them;
// 1280×720 is the 1280×960 upsampling with 120 rows cut at the top and bottom (a 16:9 sensor).
std::vector<segcat::RgbdFrame> resizedFrames(const Frames& f, int width, int height) {
  std::vector<segcat::RgbdFrame> out;
  for (const segcat::RgbdFrame& frame : f.frames) {
    const int scaled_height = frame.color.rows * width / frame.color.cols;
    const int interpolation = width < frame.color.cols ? cv::INTER_AREA : cv::INTER_LINEAR;
    segcat::RgbdFrame r = frame;
    cv::resize(frame.color, r.color, {width, scaled_height}, 0, 0, interpolation);
    cv::resize(frame.depth, r.depth, {width, scaled_height}, 0, 0, cv::INTER_NEAREST);
    r.intrinsics = frame.intrinsics.scaled(width, scaled_height);
    const int cut = (scaled_height - height) / 2;
    if (cut > 0) {
      r.color = r.color.rowRange(cut, cut + height).clone();
      r.depth = r.depth.rowRange(cut, cut + height).clone();
      r.intrinsics.cy -= cut;
      r.intrinsics.height = height;
    }
    out.push_back(std::move(r));
  }
  return out;
}

// Pipeline::process on `frames` (played forwards and backwards after one warm-up pass) against
// `store`: the per-stage wall medians the pipeline reports, the median thread CPU time of the
// whole call, and that CPU time per megapixel (flat when the cost grows linearly with pixels).
void runPipeline(benchmark::State& state, const std::vector<segcat::RgbdFrame>& frames,
                 const segcat::TemplateStore& store) {
  segcat::Pipeline pipeline;
  pipeline.setTemplates(store);
  for (const segcat::RgbdFrame& frame : frames) pipeline.process(frame);
  std::vector<double> segment, features, track, match, cpu;
  for (auto* v : {&segment, &features, &track, &match, &cpu}) v->reserve(1 << 14);
  std::size_t step = 0;
  for (auto _ : state) {
    const double cpu_start = threadCpuMs();
    const segcat::PipelineResult& r = pipeline.process(frames[pingPong(step++, frames.size())]);
    cpu.push_back(threadCpuMs() - cpu_start);
    segment.push_back(r.timing_ms.segment);
    features.push_back(r.timing_ms.features);
    track.push_back(r.timing_ms.track);
    match.push_back(r.timing_ms.match);
  }
  const double megapixels = frames.front().color.total() * 1e-6;
  state.counters["segment_ms"] = median(segment);
  state.counters["features_ms"] = median(features);
  state.counters["track_ms"] = median(track);
  state.counters["match_ms"] = median(match);
  state.counters["median_cpu_ms"] = median(cpu);
  state.counters["cpu_ms_per_mpx"] = median(cpu) / megapixels;
}

// Argument: the width (320, 640 or 1280; heights 240, 480, 720), with the 5-category store.
void BM_PipelineScaling(benchmark::State& state) {
  const Frames& f = realFrames();
  if (!f.error.empty()) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  const int width = static_cast<int>(state.range(0));
  const int height = width == 1280 ? 720 : width * 3 / 4;
  runPipeline(state, resizedFrames(f, width, height), segcat::bench::fiveCategories());
}

// Argument: the number of learned categories (1, 5, 20) at 640×480.
void BM_PipelineCategories(benchmark::State& state) {
  const Frames& f = realFrames();
  if (!f.error.empty()) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  runPipeline(state, f.frames, segcat::bench::categories(static_cast<int>(state.range(0))));
}

}  // namespace

BENCHMARK(BM_Features)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Tracking)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_TrackingWithMotion)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Odometry)->Unit(benchmark::kMillisecond)->MinTime(2.0)->DenseRange(0, 3);
BENCHMARK(BM_DetectPipeline)->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK(BM_PipelineScaling)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(3.0)
    ->Arg(320)
    ->Arg(640)
    ->Arg(1280);
BENCHMARK(BM_PipelineCategories)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(3.0)
    ->Arg(1)
    ->Arg(5)
    ->Arg(20);
BENCHMARK_MAIN();
