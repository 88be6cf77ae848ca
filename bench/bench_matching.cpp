// Matcher (Algorithm 2) speed with 5 categories against frames of 50–150 SFVs (thesis 7.1: a
// frame is ~50 SFVs; cluttered VGA frames give up to ~150). Also counts heap allocations per
// frame in steady state (must be 0).
#include "segcat/objects.hpp"

#include "allocation_counter.hpp"
#include "bench_store.hpp"

#include <benchmark/benchmark.h>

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

}  // namespace

BENCHMARK_MAIN();
