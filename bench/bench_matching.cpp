// Matcher (Algorithm 2) speed with 5 categories against frames of 50–150 SFVs (thesis 7.1: a
// frame is ~50 SFVs; cluttered VGA frames give up to ~150). Also counts heap allocations per
// frame in steady state (must be 0). BM_ObjectMask: the objects mask with and without filling.
#include "segcat/objects.hpp"

#include "allocation_counter.hpp"
#include "bench_store.hpp"

#include <benchmark/benchmark.h>
#include <opencv2/imgproc.hpp>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <random>

namespace {

using segcat::SegmentFeatureVector;
using segcat::bench::fiveCategories;
using segcat::bench::part;

// A cluttered frame: random segments (log-uniform sizes 3 cm – 3 m, any colour and normal)
// plus one door, one chair and one sheet of paper.
std::vector<segcat::MatchCandidate> frame(int count, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<segcat::MatchCandidate> out;
  const Eigen::Vector3f f{0, 0, -1}, up{0, -1, 0};
  auto add = [&](const SegmentFeatureVector& s) {
    segcat::MatchCandidate c;
    c.label = static_cast<int>(out.size()) + 1;
    c.sfv = s;
    c.pixels = 200 + static_cast<int>(u(rng) * 5000);
    c.consistent = u(rng) < 0.8f;
    c.touches_border = u(rng) < 0.15f;
    out.push_back(c);
  };
  add(part(2.01f, 0.9f, 20, 90, 150, f, {1, 0, 3.5f}));
  add(part(0.43f, 0.43f, 170, 120, 60, up, {-1, 0.3f, 2.5f}));
  add(part(0.53f, 0.43f, 170, 120, 60, f, {-1, 0, 2.7f}));
  add(part(0.28f, 0.216f, 40, 10, 235, f, {0, 0, 1.5f}));
  while (static_cast<int>(out.size()) < count) {
    const float length = 0.03f * std::pow(100.0f, u(rng));
    const float width = length * (0.1f + 0.9f * u(rng));
    const Eigen::Vector3f normal(u(rng) - 0.5f, u(rng) - 0.5f, -u(rng));
    add(part(length, width, static_cast<std::uint8_t>(u(rng) * 255),
             static_cast<std::uint8_t>(u(rng) * 255), static_cast<std::uint8_t>(u(rng) * 255),
             normal, {4 * u(rng) - 2, 3 * u(rng) - 1.5f, 0.5f + 4.5f * u(rng)}));
  }
  for (auto& c : out) c.consistent = c.consistent || c.label <= 4;
  for (auto& c : out) c.touches_border = c.touches_border && c.label > 4;
  return out;
}

void BM_Match5Categories(benchmark::State& state) {
  segcat::Matcher matcher(fiveCategories());
  std::vector<std::vector<segcat::MatchCandidate>> frames;
  for (std::uint32_t k = 0; k < 16; ++k)
    frames.push_back(frame(static_cast<int>(state.range(0)), k));
  for (const auto& f : frames) matcher.match(f, std::nullopt);  // buffers reach their size
  if (std::getenv("SEGCAT_BENCH_VERBOSE") != nullptr) {
    for (const auto& d : matcher.match(frames[0], std::nullopt)) {
      std::fprintf(stderr, "%s t%d labels %zu score %.3f\n", d.category.c_str(), d.template_index,
                   d.labels.size(), d.score);
    }
  }
  std::size_t i = 0, detections = 0;
  const std::int64_t allocations_before = segcat::bench::g_allocations.load();
  for (auto _ : state) {
    const auto found = matcher.match(frames[i++ % frames.size()], std::nullopt);
    detections += found.size();
    benchmark::DoNotOptimize(found.data());
  }
  state.counters["allocs_per_frame"] = benchmark::Counter(
      static_cast<double>(segcat::bench::g_allocations.load() - allocations_before) /
      static_cast<double>(state.iterations()));
  state.counters["detections_per_frame"] =
      static_cast<double>(detections) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_Match5Categories)->Arg(50)->Arg(100)->Arg(150)->Unit(benchmark::kMicrosecond);

// The objects mask of a VGA frame with the door, chair and paper of frame(150) detected: the
// door a 180×400 px panel with 40 unmatched 6×6 fragments and holes without depth inside, the
// chair a seat over four thin legs (a box mostly of background), the paper 60×45 px; the other
// 146 labels are 40×40 px tiles of the rest of the image (the last 46 tiles without depth). Arg:
// fill_enclosed off (0) / on (1).
void BM_ObjectMask(benchmark::State& state) {
  segcat::MatcherParams params;
  params.fill_enclosed = state.range(0) != 0;
  segcat::Matcher matcher(fiveCategories(), params);
  const auto candidates = frame(150, 0);
  const auto found = matcher.match(candidates, std::nullopt);
  cv::Mat labels(480, 640, CV_32S);
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      const int tile = y / 40 * 16 + x / 40;
      labels.at<int>(y, x) = tile < 146 ? 5 + tile : 0;
    }
  }
  labels(cv::Rect(40, 40, 180, 400)).setTo(1);  // door
  for (int k = 0; k < 40; ++k) {
    labels(cv::Rect(50 + (k % 8) * 20, 60 + (k / 8) * 70, 6, 6)).setTo(k % 2 == 0 ? 0 : 7);
  }
  labels(cv::Rect(300, 250, 160, 30)).setTo(2);   // seat
  labels(cv::Rect(300, 120, 160, 130)).setTo(3);  // back
  for (int leg = 0; leg < 4; ++leg) labels(cv::Rect(300 + leg * 50, 280, 6, 150)).setTo(2);
  labels(cv::Rect(520, 60, 60, 45)).setTo(4);  // paper
  cv::Mat mask;
  matcher.drawObjectMask(labels, mask);  // buffers reach their size
  if (std::getenv("SEGCAT_BENCH_VERBOSE") != nullptr) {
    for (const auto& d : found) {
      const cv::Rect box = cv::boundingRect(mask == d.instance);
      std::fprintf(stderr, "%s labels %zu box %dx%d\n", d.category.c_str(), d.labels.size(),
                   box.width, box.height);
    }
  }
  const std::int64_t allocations_before = segcat::bench::g_allocations.load();
  for (auto _ : state) {
    matcher.drawObjectMask(labels, mask);
    benchmark::DoNotOptimize(mask.data);
  }
  state.counters["allocs_per_frame"] = benchmark::Counter(
      static_cast<double>(segcat::bench::g_allocations.load() - allocations_before) /
      static_cast<double>(state.iterations()));
  state.counters["detections"] = static_cast<double>(found.size());
  state.counters["mask_pixels"] = cv::countNonZero(mask);
}
BENCHMARK(BM_ObjectMask)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
