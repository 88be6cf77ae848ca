// Stable counting sort of ids by a small integer key (thesis 4.3: O(N) instead of O(N log N)).
#pragma once

#include <cstdint>
#include <vector>

namespace segcat::detail {

// Writes the ids 0..count-1 whose key is >= 0 into `order`, ordered by key and, within one key, by
// id. key(id) returns a value in [-1, keys); -1 drops the id. `start` (size keys + 1) receives the
// first position of each key. Both vectors are resized (no reallocation once large enough).
template <class KeyOf>
void countingSort(std::uint32_t count, int keys, KeyOf key, std::vector<std::uint32_t>& start,
                  std::vector<std::uint32_t>& order) {
  start.assign(static_cast<std::size_t>(keys) + 1, 0);
  for (std::uint32_t id = 0; id < count; ++id) {
    const int k = key(id);
    if (k >= 0) ++start[static_cast<std::size_t>(k) + 1];
  }
  for (int k = 0; k < keys; ++k) start[k + 1] += start[k];
  order.resize(start[keys]);
  // Scatter with a running cursor per key; start[] is restored afterwards.
  for (std::uint32_t id = 0; id < count; ++id) {
    const int k = key(id);
    if (k >= 0) order[start[k]++] = id;
  }
  for (int k = keys; k > 0; --k) start[k] = start[k - 1];
  start[0] = 0;
}

}  // namespace segcat::detail
