// A bounded uniform sample of a stream of values (StageTimes, LatencyStats): every value kept up
// to `capacity`, then reservoir sampling (Algorithm R) with a deterministic splitmix64, so
// percentiles of a stream of any length take bounded memory and repeat from run to run.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace segcat::io {

// Adds the `count`-th value (count ≥ 1, this one included) to `samples`.
inline void reservoirAdd(std::vector<double>& samples, std::uint64_t& random, std::size_t count,
                         std::size_t capacity, double value) {
  if (samples.size() < capacity) {
    samples.push_back(value);
    return;
  }
  std::uint64_t z = (random += 0x9E3779B97F4A7C15ull);  // splitmix64
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  const std::uint64_t slot = z % count;
  if (slot < capacity) samples[slot] = value;
}

// The q-quantile (nearest rank) of `v`; NaN when it is empty.
inline double sampleQuantile(std::vector<double> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto k = static_cast<std::size_t>(
      std::clamp(q * static_cast<double>(v.size() - 1) + 0.5, 0.0, v.size() - 1.0));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace segcat::io
