// A whole number read from a parsed JSON value, range-checked before any conversion: nlohmann's
// get<int>() and value(key, 0) cast a float far beyond int with undefined behaviour, and every
// reader of a file a user hands us needs the same check (docs/reliability.md).
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>

namespace segcat::detail {

// `v` when it is a JSON integer in [lo, hi]; nothing for a float, another type or out of range.
inline std::optional<std::int64_t> wholeNumberIn(const nlohmann::json& v, std::int64_t lo,
                                                 std::int64_t hi) {
  if (v.is_number_unsigned()) {
    const std::uint64_t u = v.get<std::uint64_t>();
    if (hi < 0 || u > static_cast<std::uint64_t>(hi)) return std::nullopt;
    const auto n = static_cast<std::int64_t>(u);
    if (n < lo) return std::nullopt;
    return n;
  }
  if (!v.is_number_integer()) return std::nullopt;
  const std::int64_t n = v.get<std::int64_t>();
  if (n < lo || n > hi) return std::nullopt;
  return n;
}

}  // namespace segcat::detail
