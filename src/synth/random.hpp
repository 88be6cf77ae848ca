// Deterministic random numbers for the generator: the same bytes on every standard library.
// std::mt19937 is specified exactly by the standard, its distributions are not, so the
// distributions are ours. Per-pixel noise uses a counter-based hash (splitmix64), so a pixel's
// noise depends only on (seed, frame, pixel) and not on the order of evaluation.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <random>

namespace segcat::synth::detail {

// Scene-level randomness (placement, sizes, colours).
class Rng {
 public:
  explicit Rng(std::uint32_t seed) : engine_(seed) {}
  // Uniform in [0, 1) from 53 bits of two 32-bit draws.
  double uniform() {
    const std::uint64_t hi = engine_() >> 5;  // 27 bits
    const std::uint64_t lo = engine_() >> 6;  // 26 bits
    return static_cast<double>((hi << 26) | lo) * (1.0 / 9007199254740992.0);
  }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Integer in [lo, hi].
  int integer(int lo, int hi) {
    return lo + static_cast<int>(uniform() * static_cast<double>(hi - lo + 1));
  }
  bool chance(double p) { return uniform() < p; }
  // Standard normal by Box–Muller (one of each pair is used: simple and deterministic).
  double normal() {
    double u1 = uniform();
    if (u1 < 1e-300) u1 = 1e-300;
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  template <class T, std::size_t N>
  const T& pick(const std::array<T, N>& items) {
    return items[static_cast<std::size_t>(integer(0, static_cast<int>(N) - 1))];
  }
  std::uint32_t next() { return engine_(); }

 private:
  std::mt19937 engine_;
};

// splitmix64 finaliser: a well-mixed 64-bit hash of a 64-bit counter.
inline std::uint64_t mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Hash of integer lattice coordinates (textures, dropout blobs): uniform in [0, 1).
inline double latticeHash(std::int64_t a, std::int64_t b, std::uint64_t salt) {
  const std::uint64_t h = mix64(static_cast<std::uint64_t>(a) * 0x100000001B3ull ^
                                mix64(static_cast<std::uint64_t>(b) ^ salt));
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

// Smooth value noise in [0, 1) on a lattice of unit spacing (bilinear with smoothstep).
inline double valueNoise(double x, double y, std::uint64_t salt) {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  double tx = x - fx, ty = y - fy;
  tx = tx * tx * (3 - 2 * tx);
  ty = ty * ty * (3 - 2 * ty);
  const double a = latticeHash(ix, iy, salt), b = latticeHash(ix + 1, iy, salt);
  const double c = latticeHash(ix, iy + 1, salt), d = latticeHash(ix + 1, iy + 1, salt);
  return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

// Inverse of the standard normal CDF (Acklam's rational approximation, relative error < 1.2e-9).
inline double inverseNormalCdf(double p) {
  static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,
                                 -2.759285104469687e+02, 1.383577518672690e+02,
                                 -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02,
                                 -1.556989798598866e+02, 6.680131188771972e+01,
                                 -1.328068155288572e+01};
  static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01,
                                 -2.400758277161838e+00, -2.549732539343734e+00,
                                 4.374664141464968e+00,  2.938163982698783e+00};
  static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01,
                                 2.445134137142996e+00, 3.754408661907416e+00};
  constexpr double p_low = 0.02425;
  if (p < p_low) {
    const double q = std::sqrt(-2 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  if (p > 1 - p_low) {
    const double q = std::sqrt(-2 * std::log(1 - p));
    return -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

// Fast per-pixel Gaussian noise: 65536 equiprobable normal quantiles indexed by hash bits (the
// distribution is exact up to the 1/65536 discretisation; tails end at ±4.3σ).
class GaussianTable {
 public:
  GaussianTable() {
    for (int i = 0; i < kSize; ++i)
      table_[i] = static_cast<float>(inverseNormalCdf((i + 0.5) / kSize));
  }
  float operator[](std::uint64_t bits) const { return table_[bits & (kSize - 1)]; }

 private:
  static constexpr int kSize = 65536;
  std::array<float, kSize> table_{};
};

}  // namespace segcat::synth::detail
