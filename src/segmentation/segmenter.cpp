#include "segcat/segmentation.hpp"

#include "segmentation/counting_sort.hpp"

#include "core/buffers.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <thread>

#include <time.h>

namespace segcat {

namespace json_detail {
// The macro defines inline functions; the exported ones below forward to them.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(
    SegmenterParams, T, k, A, D, depth_threshold, depth_adaptive, depth_noise_coeff,
    depth_threshold_min, hsv_bins, rule, threads, fill_gap, depth_slope, crease_deg, normal_radius,
    crease_to_outline, merge_k, merge_edge_veto, merge_edge_min_width, merge_plane_coeff,
    merge_plane_min, merge_normal_deg, merge_boundary, merge_max_cut, merge_prior_same,
    merge_prior_different, block, border_band_min_valid, border_band_max_share,
    merge_enclosure_share, merge_edge_contrast, merge_edge_step_share)
}  // namespace json_detail

void to_json(nlohmann::json& j, const SegmenterParams& p) {
  json_detail::to_json(j, p);
}
void from_json(const nlohmann::json& j, SegmenterParams& p) {
  json_detail::from_json(j, p);
}

namespace {

using Clock = std::chrono::steady_clock;

// Wall and calling-thread CPU time of consecutive stages.
class StageClock {
 public:
  StageClock()
      : wall_start_(Clock::now()), wall_(wall_start_), cpu_start_(cpuNow()), cpu_(cpu_start_) {}
  // Time since the previous lap (or construction), ms.
  void lap(double& wall_ms, double& cpu_ms) {
    const auto wall = Clock::now();
    const double cpu = cpuNow();
    wall_ms = std::chrono::duration<double, std::milli>(wall - wall_).count();
    cpu_ms = cpu - cpu_;
    wall_ = wall;
    cpu_ = cpu;
  }
  void total(double& wall_ms, double& cpu_ms) const {
    wall_ms = std::chrono::duration<double, std::milli>(wall_ - wall_start_).count();
    cpu_ms = cpu_ - cpu_start_;
  }
  // lap() and total() added to what the times hold (a stage timed in two parts).
  void addLap(double& wall_ms, double& cpu_ms) {
    double wall = 0.0, cpu = 0.0;
    lap(wall, cpu);
    wall_ms += wall;
    cpu_ms += cpu;
  }
  void addTotal(double& wall_ms, double& cpu_ms) const {
    double wall = 0.0, cpu = 0.0;
    total(wall, cpu);
    wall_ms += wall;
    cpu_ms += cpu;
  }

 private:
  static double cpuNow() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
  }
  Clock::time_point wall_start_, wall_;
  double cpu_start_, cpu_;
};

constexpr float kMaxConeDistance = 2.0f;  // two opposite fully saturated hues
constexpr int kReferencePixels = 640 * 480;

// Calls fn(i) for every i in [0, n) whose byte has a bit of `mask` set (the bits as they were
// when its 8-byte word was read), in increasing order, a word at a time: for sparse masks (label
// boundaries, crease peaks). `bytes` holds n rounded up to 8 (a zero tail).
template <class Fn>
void forEachMarkedByte(const std::uint8_t* bytes, std::size_t n, std::uint8_t mask, Fn&& fn) {
  const std::uint64_t word_mask = 0x0101010101010101ull * mask;
  for (std::size_t i0 = 0; i0 < n; i0 += 8) {
    std::uint64_t word;
    std::memcpy(&word, bytes + i0, sizeof word);
    word &= word_mask;
    while (word != 0) {
      const int byte = __builtin_ctzll(word) / 8;
      word &= ~(std::uint64_t{0xFF} << (8 * byte));
      fn(i0 + static_cast<std::size_t>(byte));
    }
  }
}

// Runs fn(block, row_begin, row_end) over [0, rows) on `threads` threads (contiguous row blocks
// of rowBlock(rows, threads) rows, so the result is identical whatever the thread count as long as
// fn writes only its own rows and its own per-block scratch).
int rowBlock(int rows, int threads) {
  threads = std::clamp(threads, 1, std::max(1, rows));
  return std::max(1, (rows + threads - 1) / threads);
}

template <class Fn>
void parallelRows(int rows, int threads, Fn fn) {
  threads = std::clamp(threads, 1, std::max(1, rows));
  if (threads == 1) {
    fn(0, 0, rows);
    return;
  }
  std::vector<std::thread> workers;
  workers.reserve(static_cast<std::size_t>(threads - 1));
  const int block = rowBlock(rows, threads);
  for (int t = 1; t < threads; ++t) {
    const int begin = std::min(rows, t * block);
    const int end = std::min(rows, begin + block);
    workers.emplace_back([&fn, t, begin, end] { fn(t, begin, end); });
  }
  fn(0, 0, std::min(rows, block));
  for (auto& w : workers) w.join();
}

constexpr std::uint16_t kAbsentKey = 0xFFFF;  // == Segmenter::kAbsent

// Groups of rows scattered side by side by the counting sort (sortEdges()).
constexpr int kSortGroups = 4;
// The contour filter counts the keys of each sort group in 4 histograms (right and lower edges of
// even and odd columns: 4 independent chains of increments instead of one), summed by sortEdges().
constexpr int kGroupHistograms = 4;
constexpr int kHistograms = kGroupHistograms * kSortGroups;  // per thread block

// Rows per group of the counting sort's scatter (the last groups may be short or empty).
int sortGroupRows(int rows) {
  return std::max(1, (rows + kSortGroups - 1) / kSortGroups);
}

// The contour filter's threshold, max(fixed, coeff·z̄²) m for the mean depth z̄ of a step.
struct DepthThreshold {
  float fixed;
  float coeff;  // 1/m; 0 = fixed only
  float at(float mean_z) const { return std::max(fixed, coeff * mean_z * mean_z); }
};
DepthThreshold depthThreshold(const SegmenterParams& p) {
  return p.depth_adaptive ? DepthThreshold{p.depth_threshold_min, p.depth_noise_coeff}
                          : DepthThreshold{p.depth_threshold, 0.0f};
}

// Depth 0, NaN and inf are no reading.
inline bool validDepth(float z) {
  return z > 0.0f && z < 1e30f;
}

// The per-pixel kernels are branch-free so that they vectorise; target_clones adds an AVX2 version
// picked at run time. No FMA is enabled, so both versions give bit-identical results.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    !defined(__SANITIZE_ADDRESS__)
#define SEGCAT_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define SEGCAT_CLONES
#endif

// HSV-cone coordinates (v·s·cos h, v·s·sin h, v) of one row, s and v in [0, 1], from planar
// float B, G, R in 0..255. Selections are arithmetic so the loop vectorises; cos/sin by Taylor
// polynomials on [-π/2, π/2] (error < 3e-5, far below one bin of 0.002).
SEGCAT_CLONES void coneRow(const float* __restrict pb, const float* __restrict pg,
                           const float* __restrict pr, int w, float* __restrict cx,
                           float* __restrict cy, float* __restrict cv) {
  constexpr float kPi = 3.14159265358979f;
  constexpr float kInv255 = 1.0f / 255.0f;
  for (int x = 0; x < w; ++x) {
    const float b = pb[x], g = pg[x], r = pr[x];
    const float mx = std::max(r, std::max(g, b));
    const float mn = std::min(r, std::min(g, b));
    const float chroma = mx - mn;  // v·s·255
    const float is_r = mx == r ? 1.0f : 0.0f;
    const float is_g = (mx == g ? 1.0f : 0.0f) * (1.0f - is_r);
    const float is_b = 1.0f - is_r - is_g;
    const float num = is_r * (g - b) + is_g * (b - r) + is_b * (r - g);
    const float h0 = (2.0f * is_g + 4.0f * is_b) + num / std::max(chroma, 1.0f);  // [-1, 5]
    const float hue = h0 - (h0 > 3.0f ? 6.0f : 0.0f);                             // [-3, 3]
    const float angle = hue * (kPi / 3.0f);                                       // [-π, π]
    // Reflect into [-π/2, π/2]; cos changes sign there.
    const float reflect = std::fabs(angle) > 0.5f * kPi ? 1.0f : 0.0f;
    const float a = angle + reflect * ((angle > 0.0f ? kPi : -kPi) - 2.0f * angle);
    const float a2 = a * a;
    const float sin_a =
        a * (1.0f + a2 * (-1.0f / 6 + a2 * (1.0f / 120 + a2 * (-1.0f / 5040 + a2 / 362880))));
    const float cos_a =
        1.0f + a2 * (-0.5f + a2 * (1.0f / 24 + a2 * (-1.0f / 720 + a2 * (1.0f / 40320))));
    const float vs = chroma * kInv255;
    cx[x] = vs * (1.0f - 2.0f * reflect) * cos_a;
    cy[x] = vs * sin_a;
    cv[x] = mx * kInv255;
  }
}

// Contour filter of one row of edges (a[i], b[i]): turns each bin in `key` into its sort key.
SEGCAT_CLONES void keyRow(const float* __restrict za, const float* __restrict zb, int count,
                          float fixed, float coeff, int bins, std::uint16_t* __restrict key) {
  for (int i = 0; i < count; ++i) {
    const float a = za[i], b = zb[i];
    // Bitwise & of the comparisons (not &&): no branches, so the loop vectorises.
    const int present = (a > 0.0f) & (a < 1e30f) & (b > 0.0f) & (b < 1e30f);
    const float threshold = std::max(fixed, coeff * (a + b) * (a + b));
    const int cut = (std::fabs(a - b) > threshold) ? bins : 0;
    const int k = key[i] + cut;
    key[i] = static_cast<std::uint16_t>(present ? k : kAbsentKey);
  }
}

// keyRow with the slope test: the step b − a is a discontinuity only when it also differs by more
// than the threshold from the step the neighbours predict, the mean of (a − p) and (q − b) over
// those of p (before a) and q (after b) that have depth.
SEGCAT_CLONES void keyRowSlope(const float* __restrict zp, const float* __restrict za,
                               const float* __restrict zb, const float* __restrict zq, int count,
                               float fixed, float coeff, int bins, std::uint16_t* __restrict key) {
  for (int i = 0; i < count; ++i) {
    const float p = zp[i], a = za[i], b = zb[i], q = zq[i];
    const int present = (a > 0.0f) & (a < 1e30f) & (b > 0.0f) & (b < 1e30f);
    const int vp = (p > 0.0f) & (p < 1e30f);
    const int vq = (q > 0.0f) & (q < 1e30f);
    const float sp = vp ? a - p : 0.0f;
    const float sq = vq ? q - b : 0.0f;
    const float predicted = (sp + sq) / static_cast<float>(std::max(vp + vq, 1));
    const float step = b - a;
    const float threshold = std::max(fixed, coeff * (a + b) * (a + b));
    const int cut =
        ((std::fabs(step) > threshold) & (std::fabs(step - predicted) > threshold)) ? bins : 0;
    const int k = key[i] + cut;
    key[i] = static_cast<std::uint16_t>(present ? k : kAbsentKey);
  }
}

// Quantised Euclidean distance between points (ax, ay, av)[i] and (bx, by, bv)[i].
SEGCAT_CLONES void weightRow(const float* ax, const float* ay, const float* av, const float* bx,
                             const float* by, const float* bv, int count, float inv_bin,
                             int max_bin, std::uint16_t* out) {
  for (int i = 0; i < count; ++i) {
    const float dx = bx[i] - ax[i], dy = by[i] - ay[i], dv = bv[i] - av[i];
    const int bin = static_cast<int>(std::sqrt(dx * dx + dy * dy + dv * dv) * inv_bin + 0.5f);
    out[i] = static_cast<std::uint16_t>(std::min(bin, max_bin));
  }
}

}  // namespace

Segmenter::Segmenter(SegmenterParams params) : params_(std::move(params)) {
  if (params_.rule != "thesis" && params_.rule != "felzenszwalb") {
    throw Error("segmenter", "rule must be 'thesis' or 'felzenszwalb', got '" + params_.rule + "'");
  }
  // Sort keys (bins + bin for cut edges) must fit in 16 bits below kAbsent.
  if (params_.hsv_bins < 2 || params_.hsv_bins > 32767) {
    throw Error("segmenter",
                "hsv_bins must be in [2, 32767], got " + std::to_string(params_.hsv_bins));
  }
  if (!(params_.depth_threshold > 0.0f) || params_.D < 0 || params_.threads < 1) {
    throw Error("segmenter", "depth_threshold must be > 0, D >= 0 and threads >= 1");
  }
  if (params_.block < 1 || params_.block > 2) {
    throw Error("segmenter", "block must be 1 or 2, got " + std::to_string(params_.block));
  }
  if (params_.fill_gap < 0 || params_.fill_gap > 64 || !(params_.merge_k >= 0.0f) ||
      !(params_.merge_plane_coeff >= 0.0f) || !(params_.merge_plane_min >= 0.0f) ||
      !(params_.merge_normal_deg >= 0.0f) || !(params_.merge_max_cut >= 0.0f) ||
      !(params_.merge_boundary >= 0.0f) || !(params_.merge_prior_same >= 0.0f) ||
      !(params_.merge_prior_different >= 0.0f && params_.merge_prior_different < 1.0f)) {
    throw Error("segmenter",
                "fill_gap must be in [0, 64], merge_prior_different in [0, 1) and merge_k, "
                "merge_plane_coeff, merge_plane_min, merge_normal_deg, merge_boundary, "
                "merge_max_cut, merge_prior_same >= 0");
  }
  if (!(params_.crease_deg >= 0.0f && params_.crease_deg <= 180.0f) || params_.normal_radius < 1 ||
      params_.normal_radius > 32) {
    throw Error("segmenter", "crease_deg must be in [0, 180] and normal_radius in [1, 32]");
  }
  if (!(params_.merge_enclosure_share >= 0.0f && params_.merge_enclosure_share <= 1.0f) ||
      !(params_.merge_edge_contrast >= 0.0f) ||
      !(params_.merge_edge_step_share >= 0.0f && params_.merge_edge_step_share <= 1.0f)) {
    throw Error("segmenter",
                "merge_edge_contrast must be >= 0, merge_enclosure_share and "
                "merge_edge_step_share in [0, 1]");
  }
  bins_ = params_.hsv_bins;
  bin_width_ = kMaxConeDistance / static_cast<float>(bins_ - 1);
}

int Segmenter::edgeBin(std::uint32_t edge) const {
  const std::size_t p = edge >> 1;
  const int key = (edge & 1u) ? weight_down_[p] : weight_right_[p];
  return key == kAbsent ? -1 : key % bins_;
}

void Segmenter::depthCutMask(cv::Mat& mask) const {
  const std::size_t n = static_cast<std::size_t>(width_) * height_;
  if (scale_ > 1) {
    // Block mode: every pixel of a block beside a cut edge of the image of blocks.
    mask.create(frame_height_, frame_width_, CV_8U);
    mask.setTo(0);
    if (weight_right_.size() != n || n == 0) return;
    auto cut = [this](std::uint16_t key) { return key != kAbsent && key >= bins_; };
    for (int by = 0; by < height_; ++by) {
      const int y0 = by * scale_, y1 = by + 1 == height_ ? frame_height_ : y0 + scale_;
      for (int bx = 0; bx < width_; ++bx) {
        const std::size_t b = static_cast<std::size_t>(by) * width_ + bx;
        const bool any = cut(weight_right_[b]) || cut(weight_down_[b]) ||
                         (bx > 0 && cut(weight_right_[b - 1])) ||
                         (by > 0 && cut(weight_down_[b - static_cast<std::size_t>(width_)]));
        if (!any) continue;
        const int x0 = bx * scale_, x1 = bx + 1 == width_ ? frame_width_ : x0 + scale_;
        for (int y = y0; y < y1; ++y)
          std::fill(mask.ptr<std::uint8_t>(y) + x0, mask.ptr<std::uint8_t>(y) + x1,
                    std::uint8_t{255});
      }
    }
    return;
  }
  mask.create(height_, width_, CV_8U);
  mask.setTo(0);
  if (weight_right_.size() != n || n == 0) return;
  std::uint8_t* m = mask.ptr<std::uint8_t>(0);
  for (std::size_t p = 0; p < n; ++p) {
    if (weight_right_[p] != kAbsent && weight_right_[p] >= bins_) m[p] = m[p + 1] = 255;
    if (weight_down_[p] != kAbsent && weight_down_[p] >= bins_) m[p] = m[p + width_] = 255;
  }
}

// Widths of the bands without depth along the four sides (label 0 = no depth), then each segment
// touches the border when its box reaches a band (or, without a band, the image border): the one
// place the flag is set (the label passes only fill in pixels and boxes).
void markBorderSegments(const cv::Mat& labels, std::span<SegmentInfo> segments,
                        const SegmenterParams& params) {
  const int w = labels.cols, h = labels.rows;
  if (w == 0 || h == 0) return;
  const auto valid_in_column = [&](int x) {
    int n = 0;
    for (int y = 0; y < h; ++y) n += labels.ptr<int>(y)[x] != 0;
    return n;
  };
  const auto valid_in_row = [&](int y) {
    const int* row = labels.ptr<int>(y);
    int n = 0;
    for (int x = 0; x < w; ++x) n += row[x] != 0;
    return n;
  };
  // Rows or columns counted from the side while fewer than the share have depth, up to the cap.
  const auto band = [&](int side_length, int across, auto&& valid_at) {
    const int cap =
        static_cast<int>(params.border_band_max_share * static_cast<float>(side_length));
    const float need = params.border_band_min_valid * static_cast<float>(across);
    int n = 0;
    while (n < cap && static_cast<float>(valid_at(n)) < need) ++n;
    return n;
  };
  const int left = band(w, h, valid_in_column);
  const int right = band(w, h, [&](int i) { return valid_in_column(w - 1 - i); });
  const int top = band(h, w, valid_in_row);
  const int bottom = band(h, w, [&](int i) { return valid_in_row(h - 1 - i); });
  // A band's inner edge is ragged: a segment within 2 px of it reaches it.
  constexpr int kRagged = 2;
  const int x_min = left > 0 ? left + kRagged : 0;
  const int x_max = right > 0 ? w - 1 - right - kRagged : w - 1;
  const int y_min = top > 0 ? top + kRagged : 0;
  const int y_max = bottom > 0 ? h - 1 - bottom - kRagged : h - 1;
  for (SegmentInfo& info : segments) {
    const cv::Rect& b = info.bbox;
    info.touches_border =
        b.x <= x_min || b.x + b.width - 1 >= x_max || b.y <= y_min || b.y + b.height - 1 >= y_max;
  }
}

void Segmenter::segment(const RgbdFrame& frame, Segmentation& out,
                        std::span<const PriorSample> prior) {
  prepare(frame, out);
  finish(frame, out, prior);
}

void Segmenter::prepare(const RgbdFrame& frame, Segmentation& out) {
  StageClock clock;
  timing_ = {};
  cpu_timing_ = {};
  prepared_ = Prepared::kNone;  // until this call succeeds
  const cv::Mat& color = frame.color;
  const cv::Mat& depth = frame.depth;
  if (color.empty() && depth.empty()) {
    out.labels.release();
    out.segments.clear();
    prepared_ = Prepared::kEmpty;
    return;
  }
  const std::string where = frame.name.empty() ? std::string("frame") : frame.name;
  if (color.size() != depth.size()) {
    throw Error(where, "colour " + std::to_string(color.cols) + "x" + std::to_string(color.rows) +
                           " and depth " + std::to_string(depth.cols) + "x" +
                           std::to_string(depth.rows) + " differ in size");
  }
  if (color.type() != CV_8UC3 || depth.type() != CV_32F) {
    throw Error(where, "segmenter needs colour CV_8UC3 and depth CV_32F");
  }
  frame_width_ = color.cols;
  frame_height_ = color.rows;
  // Block mode segments the image of blocks (a few blocks per side needed; smaller images are
  // segmented at full resolution) and expands its labels to the frame at the end.
  const int block = params_.block;
  scale_ = block > 1 && color.cols >= 8 * block && color.rows >= 8 * block ? block : 1;
  reduced_ = RgbdFrame{};
  if (scale_ > 1) {
    reduceToBlocks(frame);
    const Intrinsics in =
        frame.intrinsics.width == frame_width_ && frame.intrinsics.height == frame_height_
            ? frame.intrinsics
            : frame.intrinsics.scaled(frame_width_, frame_height_);
    const double s = scale_;
    // Pixel centres: block (u, v) is centred on pixel (s·u + (s − 1)/2, s·v + (s − 1)/2).
    reduced_.intrinsics = {
        in.fx / s,         in.fy / s,        (in.cx + 0.5) / s - 0.5, (in.cy + 0.5) / s - 0.5,
        block_color_.cols, block_color_.rows};
    reduced_.color = block_color_;  // headers of the members: no allocation
    reduced_.depth = block_depth_;
    clock.lap(timing_.blocks, cpu_timing_.blocks);
  }
  const RgbdFrame& image = scale_ > 1 ? reduced_ : frame;
  Segmentation& target = scale_ > 1 ? block_out_ : out;
  width_ = image.color.cols;
  height_ = image.color.rows;
  const std::size_t n = static_cast<std::size_t>(width_) * height_;
  if (cone_x_.size() != n) {
    cone_x_.resize(n);
    cone_y_.resize(n);
    cone_v_.resize(n);
    weight_right_.resize(n);
    weight_down_.resize(n);
    valid_.resize(n);
    parent_.resize(n);
    root_.resize(n);
    sorted_.reserve(2 * n);
  }

  buildGraph(image.color);
  clock.lap(timing_.graph, cpu_timing_.graph);
  const cv::Mat& filled = fillDepth(image.depth);
  contourFilter(filled);
  clock.lap(timing_.contour_filter, cpu_timing_.contour_filter);
  if (params_.crease_deg > 0.0f) creaseFilter(filled, image.intrinsics);
  clock.lap(timing_.creases, cpu_timing_.creases);
  sortEdges();
  clock.lap(timing_.sort, cpu_timing_.sort);
  if (params_.rule == "thesis") {
    superpixels<true>();
  } else {
    superpixels<false>();
  }
  clock.lap(timing_.union_find, cpu_timing_.union_find);
  joinSuperpixels();
  clock.lap(timing_.joining, cpu_timing_.joining);
  cleanup(target);
  clock.lap(timing_.cleanup, cpu_timing_.cleanup);
  clock.total(timing_.total, cpu_timing_.total);
  prepared_ = Prepared::kFrame;
}

void Segmenter::finish(const RgbdFrame& frame, Segmentation& out,
                       std::span<const PriorSample> prior) {
  if (prepared_ == Prepared::kNone) {
    throw Error(frame.name.empty() ? std::string("frame") : frame.name,
                "Segmenter::finish() without prepare()");
  }
  const bool empty = prepared_ == Prepared::kEmpty;
  prepared_ = Prepared::kNone;
  if (empty) return;
  StageClock clock;
  const RgbdFrame& image = scale_ > 1 ? reduced_ : frame;
  Segmentation& target = scale_ > 1 ? block_out_ : out;
  if (params_.merge_k > 0.0f) mergeRegions(image, target, prior);
  clock.lap(timing_.merging, cpu_timing_.merging);
  if (scale_ > 1) {
    expandLabels(frame, out);
    clock.addLap(timing_.blocks, cpu_timing_.blocks);  // after the reduction's time
  }
  markBorderSegments(out.labels, out.segments, params_);
  markOccludedSegments(frame.depth, out);
  clock.addTotal(timing_.total, cpu_timing_.total);  // after prepare()'s
}

// Graph (thesis 4.1): HSV-cone coordinates per pixel, then the quantised distance of each pixel to
// its right and lower neighbour. Edges off the image get weight 0 and state "absent" later.
void Segmenter::buildGraph(const cv::Mat& color) {
  const int w = width_;
  const int h = height_;
  row_scratch_.resize(static_cast<std::size_t>(6) * w * params_.threads);
  const float inv_bin = 1.0f / bin_width_;
  const int max_bin = bins_ - 1;
  parallelRows(h, params_.threads, [&](int block, int row_begin, int row_end) {
    // Each thread's own scratch rows: planar B, G, R as float, and the cone points of the row
    // below its block (the next block's first row, which that block's thread writes itself).
    float* pb = row_scratch_.data() + static_cast<std::size_t>(6) * w * block;
    float* pg = pb + w;
    float* pr = pg + w;
    float* below_x = pr + w;
    float* below_y = below_x + w;
    float* below_v = below_y + w;
    auto convert = [&](int y, float* cx, float* cy, float* cv) {
      const std::uint8_t* bgr = color.ptr<std::uint8_t>(y);
      for (int x = 0; x < w; ++x) {
        pb[x] = bgr[3 * x];
        pg[x] = bgr[3 * x + 1];
        pr[x] = bgr[3 * x + 2];
      }
      coneRow(pb, pg, pr, w, cx, cy, cv);
    };
    auto shared = [&](std::vector<float>& v, int y) {
      return v.data() + static_cast<std::size_t>(y) * w;
    };
    convert(row_begin, shared(cone_x_, row_begin), shared(cone_y_, row_begin),
            shared(cone_v_, row_begin));
    for (int y = row_begin; y < row_end; ++y) {
      // Row y + 1 is converted just before row y's lower edges need it (still in cache).
      const float *nx = nullptr, *ny = nullptr, *nv = nullptr;
      if (y + 1 < row_end) {
        convert(y + 1, shared(cone_x_, y + 1), shared(cone_y_, y + 1), shared(cone_v_, y + 1));
        nx = shared(cone_x_, y + 1);
        ny = shared(cone_y_, y + 1);
        nv = shared(cone_v_, y + 1);
      } else if (y + 1 < h) {
        convert(y + 1, below_x, below_y, below_v);
        nx = below_x;
        ny = below_y;
        nv = below_v;
      }
      const std::size_t row = static_cast<std::size_t>(y) * w;
      const float* cx = cone_x_.data() + row;
      const float* cy = cone_y_.data() + row;
      const float* cv = cone_v_.data() + row;
      weightRow(cx, cy, cv, cx + 1, cy + 1, cv + 1, w - 1, inv_bin, max_bin,
                weight_right_.data() + row);
      weight_right_[row + w - 1] = 0;
      if (nx) {
        weightRow(cx, cy, cv, nx, ny, nv, w, inv_bin, max_bin, weight_down_.data() + row);
      } else {
        std::fill_n(weight_down_.data() + row, w, std::uint16_t{0});
      }
    }
  });
}

// Contour filter (thesis 4.2): an edge with an endpoint without depth is absent; an edge across a
// depth step larger than the threshold is cut (kept only for the small-segment cleanup). The
// weight arrays become sort keys in place: bin (uncut), bins + bin (cut) or kAbsent. Each row
// block also counts its keys (the counting sort's histogram) while they are in cache.
void Segmenter::contourFilter(const cv::Mat& depth) {
  const int w = width_;
  // Adaptive: max(min, c·z_mean²) = max(min, c/4·(z_a + z_b)²); coefficient 0 = fixed only.
  const DepthThreshold threshold = depthThreshold(params_);
  const float fixed = threshold.fixed;
  const float coeff = threshold.coeff * 0.25f;
  const int bins = bins_;
  const std::size_t keys = static_cast<std::size_t>(2) * bins_;
  // Per thread block, kGroupHistograms histograms per sort group of rows (see sortEdges()).
  const int group_rows = sortGroupRows(height_);
  histogram_.resize((keys + 1) * kHistograms * static_cast<std::size_t>(params_.threads));
  parallelRows(height_, params_.threads, [&](int block, int row_begin, int row_end) {
    std::uint32_t* counts =
        histogram_.data() + (keys + 1) * kHistograms * static_cast<std::size_t>(block);
    std::fill_n(counts, (keys + 1) * kHistograms, 0u);
    for (int y = row_begin; y < row_end; ++y) {
      std::uint32_t* count =
          counts + (keys + 1) * kGroupHistograms * static_cast<std::size_t>(y / group_rows);
      std::uint32_t* count_down = count + keys + 1;
      std::uint32_t* count_odd = count_down + keys + 1;
      std::uint32_t* count_down_odd = count_odd + keys + 1;
      const float* z = depth.ptr<float>(y);
      const std::size_t row = static_cast<std::size_t>(y) * w;
      std::uint16_t* kr = weight_right_.data() + row;
      std::uint16_t* kd = weight_down_.data() + row;
      std::uint8_t* valid = valid_.data() + row;
      for (int x = 0; x < w; ++x) valid[x] = validDepth(z[x]) ? 1 : 0;
      if (params_.depth_slope && w >= 4) {
        keyRow(z, z + 1, 1, fixed, coeff, bins, kr);
        keyRowSlope(z, z + 1, z + 2, z + 3, w - 3, fixed, coeff, bins, kr + 1);
        keyRow(z + w - 2, z + w - 1, 1, fixed, coeff, bins, kr + w - 2);
      } else {
        keyRow(z, z + 1, w - 1, fixed, coeff, bins, kr);
      }
      kr[w - 1] = kAbsent;
      if (y + 1 < height_) {
        const float* below = depth.ptr<float>(y + 1);
        if (params_.depth_slope && y >= 1 && y + 2 < height_) {
          keyRowSlope(depth.ptr<float>(y - 1), z, below, depth.ptr<float>(y + 2), w, fixed, coeff,
                      bins, kd);
        } else {
          keyRow(z, below, w, fixed, coeff, bins, kd);
        }
      } else {
        std::fill(kd, kd + w, kAbsent);
      }
      // kAbsent lands in the spare slot count[keys]: no branch per edge.
      int x = 0;
      for (; x + 1 < w; x += 2) {
        ++count[std::min<std::size_t>(kr[x], keys)];
        ++count_down[std::min<std::size_t>(kd[x], keys)];
        ++count_odd[std::min<std::size_t>(kr[x + 1], keys)];
        ++count_down_odd[std::min<std::size_t>(kd[x + 1], keys)];
      }
      for (; x < w; ++x) {
        ++count[std::min<std::size_t>(kr[x], keys)];
        ++count_down[std::min<std::size_t>(kd[x], keys)];
      }
    }
  });
}

namespace {

// Crease filter kernels. Each is branch-free over a row of cells held as planes (one array per
// channel), so that it vectorises; each does exactly the float operations of the plain per-cell
// code, in the same order (no FMA: see SEGCAT_CLONES), so the normals are bit-identical to it.

// 3-D points (x, y, z; all 0 without depth) of the cells of one row: the first pixel of each.
SEGCAT_CLONES void cellPointRow(const float* __restrict z, int gw, int cell, float cx, float fx,
                                float ry, float* __restrict px, float* __restrict py,
                                float* __restrict pz) {
  for (int i = 0; i < gw; ++i) {
    const float zz = z[i * cell];
    const bool ok = (zz > 0.0f) & (zz < 1e30f);  // validDepth
    px[i] = ok ? (static_cast<float>(i * cell) - cx) / fx * zz : 0.0f;
    py[i] = ok ? ry * zz : 0.0f;
    pz[i] = ok ? zz : 0.0f;
  }
}

// The gradients over ±1 cell of cells 1..gw−2 of one row into planes g[0..7] (`stride` floats
// apart): horizontal gx, gy, gz, vertical gx, gy, gz, then the horizontal and vertical counts
// (1 or 0). A gradient is left out (0) where a side has no depth, where it rises by more than
// `jump_scale`·threshold(z of the cell), or where `broken` says a depth-cut edge lies under it.
struct CellRows {  // planes x, y, z of one row of cell points
  const float* x;
  const float* y;
  const float* z;
};
SEGCAT_CLONES void cellGradientRow(CellRows up, CellRows mid, CellRows down,
                                   const std::uint8_t* __restrict broken_h,
                                   const std::uint8_t* __restrict broken_v, int gw, float fixed,
                                   float coeff, float jump_scale, float* __restrict g,
                                   std::size_t stride) {
  float* __restrict hx = g;
  float* __restrict hy = g + stride;
  float* __restrict hz = g + 2 * stride;
  float* __restrict vx = g + 3 * stride;
  float* __restrict vy = g + 4 * stride;
  float* __restrict vz = g + 5 * stride;
  float* __restrict hn = g + 6 * stride;
  float* __restrict vn = g + 7 * stride;
  for (int i = 1; i + 1 < gw; ++i) {
    const float zc = mid.z[i];
    const float jump = jump_scale * std::max(fixed, coeff * zc * zc);
    const float lz = mid.z[i - 1], rz = mid.z[i + 1];
    const bool ok_h = (lz > 0.0f) & (rz > 0.0f) & (std::fabs(rz - lz) <= jump) & (broken_h[i] == 0);
    hx[i] = ok_h ? mid.x[i + 1] - mid.x[i - 1] : 0.0f;
    hy[i] = ok_h ? mid.y[i + 1] - mid.y[i - 1] : 0.0f;
    hz[i] = ok_h ? rz - lz : 0.0f;
    hn[i] = ok_h ? 1.0f : 0.0f;
    const float uz = up.z[i], dz = down.z[i];
    const bool ok_v = (uz > 0.0f) & (dz > 0.0f) & (std::fabs(dz - uz) <= jump) & (broken_v[i] == 0);
    vx[i] = ok_v ? down.x[i] - up.x[i] : 0.0f;
    vy[i] = ok_v ? down.y[i] - up.y[i] : 0.0f;
    vz[i] = ok_v ? dz - uz : 0.0f;
    vn[i] = ok_v ? 1.0f : 0.0f;
  }
}

// Box sums of radius r along a row of n cells, for the 8 planes at once (independent running
// sums, so they overlap): out[i] = Σ in[i − r .. i + r] clipped to the row, as a running sum
// (add in[i], subtract in[i − 2r − 1]): the column sums below continue the same running form.
void rowBoxSums8(const float* __restrict in, float* __restrict out, int n, std::size_t stride,
                 int r) {
  float acc[8] = {};
  for (int i = 0; i < n + r; ++i) {
    if (i < n) {
      for (int k = 0; k < 8; ++k) acc[k] += in[k * stride + i];
    }
    if (i - 2 * r - 1 >= 0) {
      for (int k = 0; k < 8; ++k) acc[k] -= in[k * stride + (i - 2 * r - 1)];
    }
    if (i - r >= 0) {
      for (int k = 0; k < 8; ++k) out[k * stride + (i - r)] = acc[k];
    }
  }
}

SEGCAT_CLONES void addTo(float* __restrict acc, const float* __restrict in, std::size_t n) {
  for (std::size_t k = 0; k < n; ++k) acc[k] += in[k];
}
SEGCAT_CLONES void subtractFrom(float* __restrict acc, const float* __restrict in, std::size_t n) {
  for (std::size_t k = 0; k < n; ++k) acc[k] -= in[k];
}

// Normals of one row of cells from the box-summed gradients b[0..7] (planes `stride` apart): the
// cross product of the two sums, towards the camera, unit length; (0, 0, 0) where the window has
// gradients on fewer than min_count cells in either direction, where the cell has no depth or the
// cross product vanishes. inside_j: rows of the window inside the grid's inner rows.
SEGCAT_CLONES void cellNormalRow(const float* __restrict b, std::size_t stride, CellRows p, int gw,
                                 int radius, float inside_j, float* __restrict nx_out,
                                 float* __restrict ny_out, float* __restrict nz_out) {
  for (int i = 0; i < gw; ++i) {
    const float inside_i =
        static_cast<float>(std::min(i + radius, gw - 2) - std::max(i - radius, 1) + 1);
    const float min_count = 0.5f * inside_i * inside_j;
    const float b0 = b[i], b1 = b[stride + i], b2 = b[2 * stride + i];
    const float b3 = b[3 * stride + i], b4 = b[4 * stride + i], b5 = b[5 * stride + i];
    const float count_h = b[6 * stride + i], count_v = b[7 * stride + i];
    const float nx = b1 * b5 - b2 * b4;
    const float ny = b2 * b3 - b0 * b5;
    const float nz = b0 * b4 - b1 * b3;
    const float len = std::sqrt(nx * nx + ny * ny + nz * nz);
    const bool ok =
        (count_h >= min_count) & (count_v >= min_count) & (p.z[i] > 0.0f) & (len > 0.0f);
    const float scale = (nx * p.x[i] + ny * p.y[i] + nz * p.z[i] > 0.0f ? -1.0f : 1.0f) / len;
    nx_out[i] = ok ? scale * nx : 0.0f;
    ny_out[i] = ok ? scale * ny : 0.0f;
    nz_out[i] = ok ? scale * nz : 0.0f;
  }
}

// Angle scores 1 − cos between the normals a[i] and b[i] (planes x, y, z), 0 where either has
// none (a unit normal is never (0, 0, 0)).
SEGCAT_CLONES void creaseScoreRow(CellRows a, CellRows b, int count, float* __restrict out) {
  for (int i = 0; i < count; ++i) {
    const bool has_a = !((a.z[i] == 0.0f) & (a.x[i] == 0.0f) & (a.y[i] == 0.0f));
    const bool has_b = !((b.z[i] == 0.0f) & (b.x[i] == 0.0f) & (b.y[i] == 0.0f));
    const float dot = a.x[i] * b.x[i] + a.y[i] * b.y[i] + a.z[i] * b.z[i];
    out[i] = has_a & has_b ? 1.0f - dot : 0.0f;
  }
}

// out[i] |= bit where s[i] is a peak: ≥ threshold, ≥ before[i] and ≥ after[i].
SEGCAT_CLONES void creasePeakRow(const float* __restrict s, const float* __restrict before,
                                 const float* __restrict after, int count, float threshold,
                                 std::uint8_t bit, std::uint8_t* __restrict out) {
  for (int i = 0; i < count; ++i) {
    const float v = s[i];
    const bool peak = !((v < threshold) | (v < before[i]) | (v < after[i]));
    out[i] |= peak ? bit : std::uint8_t{0};
  }
}

}  // namespace

// Creases: normals on a grid of cells from box-averaged 3-D gradients (the integral-image normals
// of PCL's AVERAGE_3D_GRADIENT, on a coarser grid); gradients spanning a depth-cut edge are left
// out, so an object's outline does not bend its normals. A cell is a crease where the normals of
// the windows just left and right of it (or above and below) differ by more than crease_deg, at a
// local maximum of that angle along the direction (widened by a neighbour within 75 % of it, so
// that a diagonal crease leaves no 4-connected gap). Its pixels' edges are cut.
// One pass down the cell rows: gradients of row j, their row box sums into a ring of the last
// 2·radius + 2 rows, the running column sum, and from it the normals of row j − radius (the
// separable box sum of the whole grid, same operations in the same order, without its 2.4 MB
// intermediate arrays).
void Segmenter::creaseFilter(const cv::Mat& depth, const Intrinsics& intrinsics) {
  const int w = width_, h = height_;
  const double length_scale =
      std::sqrt(static_cast<double>(kReferencePixels) / (static_cast<double>(w) * h));
  const int cell = std::max(1, static_cast<int>(std::lround(2.0 / length_scale)));
  const int gw = w / cell, gh = h / cell;
  const int radius = params_.normal_radius, reach = radius + 1;
  if (gw < 2 * reach + 2 || gh < 2 * reach + 2) return;
  const Intrinsics in =
      intrinsics.width == w && intrinsics.height == h ? intrinsics : intrinsics.scaled(w, h);
  const auto fx = static_cast<float>(in.fx > 0 ? in.fx : 525.0);
  const auto fy = static_cast<float>(in.fy > 0 ? in.fy : 525.0);
  const auto cx = static_cast<float>(in.cx), cy = static_cast<float>(in.cy);
  const auto cells = static_cast<std::size_t>(gw) * gh;
  const auto row_cells = static_cast<std::size_t>(gw);
  // Planes of the whole grid: points x, y, z and normals x, y, z.
  cell_point_.resize(3 * cells);
  cell_normal_.resize(3 * cells);
  auto points = [&](int j) {
    const std::size_t c = static_cast<std::size_t>(j) * gw;
    return CellRows{cell_point_.data() + c, cell_point_.data() + cells + c,
                    cell_point_.data() + 2 * cells + c};
  };
  auto normals = [&](int j) {
    const std::size_t c = static_cast<std::size_t>(j) * gw;
    return CellRows{cell_normal_.data() + c, cell_normal_.data() + cells + c,
                    cell_normal_.data() + 2 * cells + c};
  };
  for (int j = 0; j < gh; ++j) {
    const float ry = (static_cast<float>(j * cell) - cy) / fy;
    float* px = cell_point_.data() + static_cast<std::size_t>(j) * gw;
    cellPointRow(depth.ptr<float>(j * cell), gw, cell, cx, fx, ry, px, px + cells, px + 2 * cells);
  }

  const int bins = bins_;
  auto cut = [bins](std::uint16_t key) { return key != kAbsent && key >= bins; };
  const DepthThreshold step_threshold = depthThreshold(params_);
  const float jump_scale = static_cast<float>(2 * cell);
  const std::size_t row_floats = 8 * row_cells;  // 8 planes of one cell row
  const int slots = 2 * radius + 2;              // rows i and i − 2·radius − 1 both held
  detail::assignGrowing(cell_grad_, row_floats, 0.0f);  // cells 0 and gw − 1 stay 0
  cell_ring_.resize(row_floats * static_cast<std::size_t>(slots));
  detail::assignGrowing(cell_acc_, row_floats, 0.0f);
  cell_broken_.resize(2 * row_cells);
  row_flags_.resize(static_cast<std::size_t>(w) + 8);
  std::uint8_t* broken_h = cell_broken_.data();
  std::uint8_t* broken_v = broken_h + gw;
  std::uint8_t* edge_cut = row_flags_.data();
  for (int j = 0; j < gh + radius; ++j) {
    if (j < gh) {
      float* g = cell_grad_.data();
      if (j >= 1 && j + 1 < gh) {
        // A gradient spans a discontinuity when an edge under it is depth-cut, or (where the
        // contour filter saw no depth: holes) when it rises faster than the threshold per pixel.
        const int y = j * cell;
        const std::uint16_t* kr = weight_right_.data() + static_cast<std::size_t>(y) * w;
        for (int x = 0; x < w; ++x) edge_cut[x] = cut(kr[x]) ? 1 : 0;
        if (cell == 2) {  // 640×480: a fixed window of 4 edges, so that the loop vectorises
          for (int i = 1; i + 1 < gw; ++i) {
            broken_h[i] =
                edge_cut[2 * i - 2] | edge_cut[2 * i - 1] | edge_cut[2 * i] | edge_cut[2 * i + 1];
          }
        } else {
          for (int i = 1; i + 1 < gw; ++i) {
            std::uint8_t any = 0;
            for (int u = (i - 1) * cell; u < (i + 1) * cell; ++u) any |= edge_cut[u];
            broken_h[i] = any;
          }
        }
        std::fill_n(edge_cut, w, std::uint8_t{0});
        for (int v = y - cell; v < y + cell; ++v) {
          const std::uint16_t* kd = weight_down_.data() + static_cast<std::size_t>(v) * w;
          for (int x = 0; x < w; ++x) edge_cut[x] |= cut(kd[x]) ? 1 : 0;
        }
        for (int i = 1; i + 1 < gw; ++i) broken_v[i] = edge_cut[i * cell];
        cellGradientRow(points(j - 1), points(j), points(j + 1), broken_h, broken_v, gw,
                        step_threshold.fixed, step_threshold.coeff, jump_scale, g, row_cells);
      } else {
        std::fill_n(g, row_floats, 0.0f);  // the first and last rows have no gradients
      }
      float* slot = cell_ring_.data() + row_floats * static_cast<std::size_t>(j % slots);
      rowBoxSums8(g, slot, gw, row_cells, radius);
      addTo(cell_acc_.data(), slot, row_floats);
    }
    if (j - 2 * radius - 1 >= 0) {
      subtractFrom(cell_acc_.data(),
                   cell_ring_.data() + row_floats * static_cast<std::size_t>((j + 1) % slots),
                   row_floats);
    }
    const int jn = j - radius;  // the acc now holds the window sums of row jn
    if (jn >= 0) {
      const float inside_j =
          static_cast<float>(std::min(jn + radius, gh - 2) - std::max(jn - radius, 1) + 1);
      float* normal_x = cell_normal_.data() + static_cast<std::size_t>(jn) * gw;
      cellNormalRow(cell_acc_.data(), row_cells, points(jn), gw, radius, inside_j, normal_x,
                    normal_x + cells, normal_x + 2 * cells);
    }
  }
  // Angle scores (1 − cos) across each cell, 0 where a side has no normal or is off the grid.
  detail::assignGrowing(crease_h_, cells, 0.0f);
  detail::assignGrowing(crease_v_, cells, 0.0f);
  for (int j = 0; j < gh; ++j) {
    const CellRows row = normals(j);
    const std::size_t c = static_cast<std::size_t>(j) * gw;
    creaseScoreRow(row, CellRows{row.x + 2 * reach, row.y + 2 * reach, row.z + 2 * reach},
                   gw - 2 * reach, crease_h_.data() + c + reach);
    if (j >= reach && j + reach < gh) {
      creaseScoreRow(normals(j - reach), normals(j + reach), gw, crease_v_.data() + c);
    }
  }
  const float threshold = 1.0f - std::cos(params_.crease_deg * 3.14159265f / 180.0f);
  // Peaks along rows (bit 1) and along columns (bit 2), then each widened by a neighbour within
  // 75 % of the peak (bit 4); peaks are few, so only they are visited for the widening.
  detail::assignGrowing(crease_, cells + 8, 0);  // zero tail: whole 8-byte words
  std::uint8_t* crease = crease_.data();
  const float* score_h = crease_h_.data();
  const float* score_v = crease_v_.data();
  for (int j = 0; j < gh; ++j) {
    const std::size_t c = static_cast<std::size_t>(j) * gw;
    creasePeakRow(score_h + c + 1, score_h + c, score_h + c + 2, gw - 2, threshold, 1,
                  crease + c + 1);
    if (j >= 1 && j + 1 < gh) {
      creasePeakRow(score_v + c, score_v + c - gw, score_v + c + gw, gw, threshold, 2, crease + c);
    }
  }
  // The peak bits (1, 2), not the widening written meanwhile.
  forEachMarkedByte(crease, cells, 3, [&](std::size_t c) {
    const std::uint8_t peak = crease[c];
    if (peak & 1) {
      const float v = score_h[c];
      if (score_h[c - 1] >= 0.75f * v) crease[c - 1] |= 4;
      if (score_h[c + 1] >= 0.75f * v) crease[c + 1] |= 4;
    }
    if (peak & 2) {
      const float v = score_v[c];
      if (score_v[c - gw] >= 0.75f * v) crease[c - gw] |= 4;
      if (score_v[c + gw] >= 0.75f * v) crease[c + gw] |= 4;
    }
  });
  if (params_.crease_to_outline) closeCreases(gw, gh, cell, 2 * reach);
  // Cut every edge of a crease cell's pixels: the right edges of the cell's columns and the one
  // before it, the lower edges of its rows and the one above. The contour filter's histogram
  // moves with the keys (kAbsent and already cut keys stay; absent ones count in the spare slot),
  // in the sort group of the key's row (the first thread block's histograms: sortEdges() sums
  // the blocks).
  const auto keys = static_cast<std::uint32_t>(2 * bins);
  const int group_rows = sortGroupRows(h);
  auto groupCount = [&](int y) {
    return histogram_.data() +
           (keys + 1) * kGroupHistograms * static_cast<std::size_t>(y / group_rows);
  };
  auto cutKey = [keys, bins](std::uint32_t* count, std::uint16_t& key) {
    const std::uint32_t moves = key < bins ? 1u : 0u;
    count[std::min<std::uint32_t>(key, keys)] -= moves;
    key = static_cast<std::uint16_t>(key + moves * static_cast<std::uint32_t>(bins));
    count[std::min<std::uint32_t>(key, keys)] += moves;
  };
  for (int j = 0; j < gh; ++j) {
    const std::uint8_t* crease_row = crease + static_cast<std::size_t>(j) * gw;
    for (int i = 0; i < gw; ++i) {
      if (crease_row[i] == 0) continue;
      const int x0 = i * cell, y0 = j * cell;
      for (int y = y0; y < y0 + cell; ++y) {
        std::uint16_t* kr = weight_right_.data() + static_cast<std::size_t>(y) * w;
        std::uint32_t* count = groupCount(y);
        for (int x = std::max(x0 - 1, 0); x < x0 + cell; ++x) cutKey(count, kr[x]);
      }
      for (int y = std::max(y0 - 1, 0); y < y0 + cell; ++y) {
        std::uint16_t* kd = weight_down_.data() + static_cast<std::size_t>(y) * w;
        std::uint32_t* count = groupCount(y);
        for (int x = x0; x < x0 + cell; ++x) cutKey(count, kd[x]);
      }
    }
  }
}

// The normals compared across a cell are averaged over windows reaching reach + radius cells
// beyond it; near an outline those windows lose the gradients that span it, so a crease line
// ends short of the outline and the two faces it separates stay joined around its end. Each end
// of a line (a crease cell with no crease cell next to it in the line's direction) is traced
// back to find the line's direction and, when an outline cell (a depth-cut or absent pixel edge:
// a depth step, missing depth, the image border) lies within max_cells along it, continued to it
// (bit 8). Ends are few, so only they are visited.
void Segmenter::closeCreases(int gw, int gh, int cell, int max_cells) {
  const int w = width_;
  std::uint8_t* crease = crease_.data();
  const auto at = [&](int i, int j) -> std::uint8_t {
    return i < 0 || j < 0 || i >= gw || j >= gh
               ? 0
               : static_cast<std::uint8_t>(crease[static_cast<std::size_t>(j) * gw + i] & 7);
  };
  const auto outline = [&](int i, int j) {
    if (i < 0 || j < 0 || i >= gw || j >= gh) return true;
    for (int y = j * cell; y < (j + 1) * cell; ++y) {
      const std::uint16_t* kr = weight_right_.data() + static_cast<std::size_t>(y) * w;
      const std::uint16_t* kd = weight_down_.data() + static_cast<std::size_t>(y) * w;
      for (int x = i * cell; x < (i + 1) * cell; ++x) {
        if (kr[x] >= bins_ || kd[x] >= bins_) return true;  // cut, or kAbsent
      }
    }
    return false;
  };
  // From peak (i, j) of a line running along axis `along` (0: x, 1: y), towards `step` (±1): when
  // it is an end (no crease cell beyond it), back along the line for its mean sideways drift per
  // cell, then forward to an outline. Cells are addressed by (a along the axis, s across it).
  const auto extend = [&](int i, int j, int along, int step) {
    const auto index = [&](int a, int s) { return along == 1 ? std::pair(s, a) : std::pair(a, s); };
    const auto crease_at = [&](int a, int s) {
      const auto [ci, cj] = index(a, s);
      return at(ci, cj) != 0;
    };
    const int a0 = along == 1 ? j : i, s0 = along == 1 ? i : j;
    if (crease_at(a0 + step, s0 - 1) || crease_at(a0 + step, s0) || crease_at(a0 + step, s0 + 1)) {
      return;
    }
    int a = a0, side = s0, traced = 0;
    // Trace back: the crease cell straight behind, else the one beside it.
    for (; traced < max_cells; ++traced, a -= step) {
      if (crease_at(a - step, side)) continue;
      if (crease_at(a - step, side - 1)) {
        --side;
      } else if (crease_at(a - step, side + 1)) {
        ++side;
      } else {
        break;
      }
    }
    if (2 * traced < max_cells) return;  // a short fragment (noise), not a line
    const double drift = static_cast<double>(s0 - side) / traced;
    const auto ahead = [&](int k) {
      return index(a0 + k * step, s0 + static_cast<int>(std::lround(drift * k)));
    };
    for (int k = 1; k <= max_cells; ++k) {
      const auto [ci, cj] = ahead(k);
      if (at(ci, cj) != 0) return;  // meets another crease line
      if (!outline(ci, cj)) continue;
      for (int m = 1; m < k; ++m) {
        const auto [mi, mj] = ahead(m);
        crease[static_cast<std::size_t>(mj) * gw + mi] |= 8;
      }
      return;
    }
  };
  const std::size_t cells = static_cast<std::size_t>(gw) * gh;
  forEachMarkedByte(crease, cells, 3, [&](std::size_t cell_index) {  // the peaks
    const int i = static_cast<int>(cell_index % static_cast<std::size_t>(gw));
    const int j = static_cast<int>(cell_index / static_cast<std::size_t>(gw));
    // Peaks along rows (bit 1) lie on lines running down the image; along columns (bit 2), on
    // lines running across.
    for (const int step : {-1, 1}) {
      if (crease[cell_index] & 1) extend(i, j, 1, step);
      if (crease[cell_index] & 2) extend(i, j, 0, step);
    }
  });
}

// Counting sort (thesis 4.3) of all present edges by key (uncut bins, then cut bins), stable in
// edge id (2·pixel + direction). Same order as detail::countingSort, unrolled per pixel; the
// histogram comes from the contour filter's row blocks. The image is scattered as kSortGroups
// groups of rows side by side, each with its own cursors (starting where the groups before it end
// in every key), so that runs of one key (smooth surfaces) do not make one chain of cursor
// increments through memory; the order is the same.
void Segmenter::sortEdges() {
  const std::uint16_t* kr = weight_right_.data();
  const std::uint16_t* kd = weight_down_.data();
  const int keys = 2 * bins_;
  const std::size_t stride = static_cast<std::size_t>(keys) + 1;
  const int blocks = static_cast<int>(histogram_.size() / (stride * kHistograms));
  detail::assignGrowing(cursor_, static_cast<std::size_t>(keys) * kSortGroups, 0);
  // cursor_[g·keys + k]: edges of key k in group g (summed over the thread blocks) ...
  for (int b = 0; b < blocks; ++b) {
    for (int g = 0; g < kSortGroups; ++g) {
      const std::uint32_t* count =
          histogram_.data() + stride * (kHistograms * b + kGroupHistograms * g);
      static_assert(kGroupHistograms == 4);
      std::uint32_t* c = cursor_.data() + static_cast<std::size_t>(keys) * g;
      for (int k = 0; k < keys; ++k) {
        c[k] += count[k] + count[stride + k] + count[2 * stride + k] + count[3 * stride + k];
      }
    }
  }
  // ... then the first place of group g's edges of key k.
  detail::assignGrowing(bin_start_, stride, 0);
  std::uint32_t next = 0;
  for (int k = 0; k < keys; ++k) {
    bin_start_[k] = next;
    for (int g = 0; g < kSortGroups; ++g) {
      std::uint32_t& c = cursor_[static_cast<std::size_t>(keys) * g + k];
      const std::uint32_t count = c;
      c = next;
      next += count;
    }
  }
  bin_start_[keys] = next;
  sorted_.resize(next);
  std::uint32_t* out = sorted_.data();
  auto put = [kr, kd, out](std::uint32_t* cursor, std::size_t p) {
    const auto e = static_cast<std::uint32_t>(2 * p);
    if (kr[p] != kAbsent) out[cursor[kr[p]]++] = e;
    if (kd[p] != kAbsent) out[cursor[kd[p]]++] = e + 1;
  };
  const int group_rows = sortGroupRows(height_);
  std::size_t begin[kSortGroups], length[kSortGroups];
  std::uint32_t* cursors[kSortGroups];
  for (int g = 0; g < kSortGroups; ++g) {
    const int y0 = std::min(height_, g * group_rows);
    const int y1 = std::min(height_, y0 + group_rows);
    begin[g] = static_cast<std::size_t>(y0) * width_;
    length[g] = static_cast<std::size_t>(y1 - y0) * width_;
    cursors[g] = cursor_.data() + static_cast<std::size_t>(keys) * g;
  }
  const std::size_t common = *std::min_element(length, length + kSortGroups);
  for (std::size_t i = 0; i < common; ++i) {
    for (int g = 0; g < kSortGroups; ++g) put(cursors[g], begin[g] + i);
  }
  for (int g = 0; g < kSortGroups; ++g) {
    for (std::size_t i = common; i < length[g]; ++i) put(cursors[g], begin[g] + i);
  }
  uncut_count_ = bin_start_[bins_];
}

int Segmenter::find(int x) {
  int* parent = parent_.data();
  while (parent[x] != x) {  // path halving
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}

int Segmenter::unite(int a, int b) {
  Root* roots = root_.data();
  if (roots[a].size < roots[b].size || (roots[a].size == roots[b].size && b < a)) std::swap(a, b);
  parent_[b] = a;
  roots[a].size += roots[b].size;
  return a;
}

// Felzenszwalb superpixels over the uncut edges in weight order (thesis Algorithm 1, or the
// original rule of Felzenszwalb & Huttenlocher 2004).
template <bool kThesis>
void Segmenter::superpixels() {
  const int n = static_cast<int>(parent_.size());
  // k/|C| with |C| in blocks: k / block² keeps the threshold of a region of the same area.
  const float k = params_.k / static_cast<float>(scale_ * scale_);
  const float initial = kThesis ? params_.T : k;  // original: Int(C) = 0, τ = k/1
  int* parent = parent_.data();
  Root* roots = root_.data();
  for (int i = 0; i < n; ++i) {
    parent[i] = i;
    roots[i] = {1, initial};
  }
  const int w = width_;
  const std::uint32_t* edges = sorted_.data();
  const auto uncut = static_cast<std::uint32_t>(uncut_count_);
  // The endpoints' parents are scattered over 1.2 MB and their roots' data over 2.4 MB (edges are
  // in weight order): prefetch the parents kAhead edges ahead, and kAhead / 2 edges ahead (by
  // then the parents are in cache) the roots they point to, so that the loads overlap.
  constexpr std::uint32_t kAhead = 32;
  auto endpoints = [w](std::uint32_t e) {
    const int p = static_cast<int>(e >> 1);
    return std::pair<int, int>(p, p + ((e & 1u) ? w : 1));
  };
  for (int bin = 0; bin < bins_; ++bin) {
    const float weight = static_cast<float>(bin) * bin_width_;
    const std::uint32_t end = bin_start_[bin + 1];
    for (std::uint32_t i = bin_start_[bin]; i < end; ++i) {
      if (i + kAhead < uncut) {
        const auto [pa, qa] = endpoints(edges[i + kAhead]);
        __builtin_prefetch(parent + pa, 1);
        __builtin_prefetch(parent + qa, 1);
        const auto [pb, qb] = endpoints(edges[i + kAhead / 2]);
        __builtin_prefetch(roots + parent[pb]);
        __builtin_prefetch(roots + parent[qb]);
      }
      const auto [p, q] = endpoints(edges[i]);
      const int parent_p = parent[p], parent_q = parent[q];
      // No early exits ("same parent", "same root": both unpredictable, 18 % and 27 % of the
      // edges): two hops without a branch (a root is its own parent), the rare deeper rest by
      // find(), and one branch for the merge. Branch-free merges were measured slower: their
      // stored sizes and thresholds then depend on the test, which the next edge's loads wait on.
      const int a2 = parent[parent_p], b2 = parent[parent_q];
      const int a = parent[a2] == a2 ? a2 : find(a2);
      const int b = parent[b2] == b2 ? b2 : find(b2);
      int root_p = a, root_q = b;
      if constexpr (kThesis) {
        if (a != b && weight < roots[a].threshold && weight < roots[b].threshold) {
          root_p = root_q = unite(a, b);
          roots[root_p].threshold += k / static_cast<float>(roots[root_p].size);
        }
      } else if (a != b && weight <= roots[a].threshold && weight <= roots[b].threshold) {
        root_p = root_q = unite(a, b);
        roots[root_p].threshold = weight + k / static_cast<float>(roots[root_p].size);
      }
      // Point the endpoints at their roots: neighbours then share them.
      parent[p] = root_p;
      parent[q] = root_q;
    }
  }
}

// Superpixel joining (thesis 4.4): every uncut edge between different superpixels with weight
// below A joins them. Only the sorted prefix below A needs visiting.
void Segmenter::joinSuperpixels() {
  const int w = width_;
  int* parent = parent_.data();
  // Bins whose quantised weight b·bin_width is < A.
  int last_bin = static_cast<int>(std::ceil(params_.A / bin_width_));
  while (last_bin > 0 && static_cast<float>(last_bin - 1) * bin_width_ >= params_.A) --last_bin;
  while (last_bin < bins_ && static_cast<float>(last_bin) * bin_width_ < params_.A) ++last_bin;
  last_bin = std::clamp(last_bin, 0, bins_);
  const std::uint32_t end = bin_start_[last_bin];
  for (std::uint32_t i = 0; i < end; ++i) {
    const std::uint32_t e = sorted_[i];
    const int p = static_cast<int>(e >> 1);
    const int q = p + ((e & 1u) ? w : 1);
    if (parent[p] == parent[q]) continue;
    const int a = find(parent[p]);
    const int b = find(parent[q]);
    parent[p] = a;
    parent[q] = b;
    if (a != b) unite(a, b);
  }
}

namespace {

// Per pixel of one row of the (flattened) forest: 1 when its right edge is present and joins two
// segments, | 2 when its lower edge does (`below` null: the last row).
SEGCAT_CLONES void segmentBoundaryRow(const int* __restrict parent, const int* __restrict below,
                                      const std::uint16_t* __restrict kr,
                                      const std::uint16_t* __restrict kd, int w,
                                      std::uint8_t* __restrict flags) {
  for (int x = 0; x + 1 < w; ++x) {
    flags[x] = (parent[x + 1] != parent[x]) & (kr[x] != kAbsentKey) ? 1 : 0;
  }
  flags[w - 1] = 0;
  if (below == nullptr) return;
  for (int x = 0; x < w; ++x) {
    flags[x] |= (below[x] != parent[x]) & (kd[x] != kAbsentKey) ? 2 : 0;
  }
}

}  // namespace

// Cleanup: segments below D pixels (scaled with the pixel count) join the neighbour across their
// lowest-weight edge, cut or not: edges in (bin, uncut before cut, id) order, merging while one
// side is small. Only edges touching a small segment can ever merge (segments only grow), so those
// are collected by one raster scan and counting-sorted instead of visiting all edges. Then compact
// labels in raster order and the per-segment info.
void Segmenter::cleanup(Segmentation& out) {
  const int n = static_cast<int>(parent_.size());
  const int w = width_;
  int* parent = parent_.data();
  Root* roots = root_.data();
  const int min_size =
      static_cast<int>(std::lround(static_cast<double>(params_.D) * n / kReferencePixels));
  if (min_size > 1) {
    // Flatten (one hop from here on) row by row just ahead of the scan, which reads rows y and
    // y + 1; two hops without a branch first (the superpixels leave most pixels within two hops).
    auto flatten_row = [&](int y) {
      for (int p = y * w, end = p + w; p < end; ++p) {
        const int up = parent[parent[p]];
        parent[p] = parent[up] == up ? up : find(up);
      }
    };
    const std::uint16_t* kr = weight_right_.data();
    const std::uint16_t* kd = weight_down_.data();
    candidates_.clear();
    auto small = [roots, min_size](int root) { return roots[root].size < min_size; };
    // Per row, a byte mask of the present edges between two segments (branch-free); only those
    // are visited, 8 pixels at a time.
    detail::assignGrowing(row_flags_, static_cast<std::size_t>(w) + 8,
                          0);  // zero tail: whole 8-byte words
    std::uint8_t* flags = row_flags_.data();
    flatten_row(0);
    for (int y = 0; y < height_; ++y) {
      const int row = y * w;
      const bool below = y + 1 < height_;
      if (below) flatten_row(y + 1);
      segmentBoundaryRow(parent + row, below ? parent + row + w : nullptr, kr + row, kd + row, w,
                         flags);
      for (int x0 = 0; x0 < w; x0 += 8) {
        std::uint64_t word;
        std::memcpy(&word, flags + x0, sizeof word);
        while (word != 0) {
          const int byte = __builtin_ctzll(word) / 8;
          const int shift = 8 * byte;
          const auto f = static_cast<std::uint32_t>(word >> shift) & 0xFFu;
          word &= ~(std::uint64_t{0xFF} << shift);
          const int p = row + x0 + byte;
          const int a = parent[p];
          if ((f & 1u) && (small(a) || small(parent[p + 1]))) candidates_.push_back(2u * p);
          if ((f & 2u) && (small(a) || small(parent[p + w]))) candidates_.push_back(2u * p + 1u);
        }
      }
    }
    if (!candidates_.empty()) {
      const int bins = bins_;
      const std::uint32_t* cand = candidates_.data();
      detail::countingSort(
          static_cast<std::uint32_t>(candidates_.size()), 2 * bins,
          [&](std::uint32_t i) {
            const std::uint32_t e = cand[i];
            const int key = (e & 1u) ? kd[e >> 1] : kr[e >> 1];
            return key < bins ? 2 * key : 2 * (key - bins) + 1;  // uncut before cut per bin
          },
          cursor_, candidate_order_);
      for (std::uint32_t i : candidate_order_) {
        const std::uint32_t e = cand[i];
        const int p = static_cast<int>(e >> 1);
        const int a = find(p);
        const int b = find(p + ((e & 1u) ? w : 1));
        if (a != b && (small(a) || small(b))) unite(a, b);
      }
    }
  }

  // Compact labels in raster order of first pixel. Pixels with the same parent share the root, so
  // a run of one parent needs one find; the label is kept in the root's (now unused) size as
  // −label. Segment info is accumulated per run of one label within a row.
  out.labels.create(height_, w, CV_32S);
  out.segments.clear();
  bounds_.clear();
  int last_parent = -1, last_label = 0;
  for (int y = 0; y < height_; ++y) {
    int* labels = out.labels.ptr<int>(y);
    const int row = y * w;
    const std::uint8_t* valid = valid_.data() + row;
    int run_label = 0, run_start = 0;
    auto flush = [&](int run_end) {  // the run [run_start, run_end) of run_label
      if (run_label == 0) return;
      SegmentInfo& info = out.segments[run_label - 1];
      info.pixels += run_end - run_start;
      int* b = &bounds_[4 * (run_label - 1)];
      b[0] = std::min(b[0], run_start);
      b[2] = std::max(b[2], run_end - 1);
      b[3] = y;  // raster order: y only grows
    };
    for (int x = 0; x < w; ++x) {
      int label = 0;
      if (valid[x]) {
        const int v = parent[row + x];
        if (v != last_parent) {
          const int root = find(row + x);
          if (roots[root].size >= 0) {  // first pixel of this segment
            out.segments.push_back({});
            bounds_.insert(bounds_.end(), {x, y, x, y});
            roots[root].size = -static_cast<int>(out.segments.size());
          }
          last_parent = v;
          last_label = -roots[root].size;
        }
        label = last_label;
      }
      labels[x] = label;
      if (label != run_label) {
        flush(x);
        run_label = label;
        run_start = x;
      }
    }
    flush(w);
  }
  for (std::size_t i = 0; i < out.segments.size(); ++i) {
    const int* b = &bounds_[4 * i];
    out.segments[i].bbox = cv::Rect(b[0], b[1], b[2] - b[0] + 1, b[3] - b[1] + 1);
  }
}

}  // namespace segcat

namespace segcat {

namespace {

// no_depth[x] = 1 where z[x] is no reading, else 0.
SEGCAT_CLONES void noDepthRow(const float* __restrict z, int w, std::uint8_t* __restrict no_depth) {
  for (int x = 0; x < w; ++x) no_depth[x] = (z[x] > 0.0f) & (z[x] < 1e30f) ? 0 : 1;
}

// last[x] = y where row y has a reading at x.
SEGCAT_CLONES void lastReadingRow(const std::uint8_t* __restrict no_depth, int w, int y,
                                  int* __restrict last) {
  for (int x = 0; x < w; ++x) last[x] = no_depth[x] ? last[x] : y;
}

// The first x in [from, w) with flags[x] set (nextSet) or clear (nextClear), w if none; flags are
// 0/1 bytes followed by 8 zero bytes.
int nextSet(const std::uint8_t* flags, int from, int w) {
  for (int x = from; x < w; x += 8) {
    std::uint64_t word;
    std::memcpy(&word, flags + x, sizeof word);
    if (word != 0) return std::min(w, x + __builtin_ctzll(word) / 8);
  }
  return w;
}
int nextClear(const std::uint8_t* flags, int from, int w) {
  for (int x = from; x < w; x += 8) {
    std::uint64_t word;
    std::memcpy(&word, flags + x, sizeof word);
    word ^= 0x0101010101010101ull;
    if (word != 0) return std::min(w, x + __builtin_ctzll(word) / 8);
  }
  return w;
}

}  // namespace

// Gap filling: a run of at most fill_gap pixels without depth along a row, then along a column
// (of the row-filled depth, never of its own fills), whose two ends would not be cut apart by the
// contour filter (per pixel of distance), gets the linear interpolation of its ends.
const cv::Mat& Segmenter::fillDepth(const cv::Mat& depth) {
  // Blocks: a gap of fill_gap pixels is fill_gap / block blocks (rounded up).
  const int gap = (params_.fill_gap + scale_ - 1) / scale_;
  if (gap <= 0) return depth;
  const DepthThreshold threshold = depthThreshold(params_);
  auto joinable = [&](float a, float b, int distance) {
    return std::fabs(a - b) <= static_cast<float>(distance) * threshold.at(0.5f * (a + b));
  };
  depth.copyTo(filled_depth_);
  const int w = width_, h = height_;
  // Most pixels have depth: per row a byte per pixel marks those without (computed without
  // branches), and only they are visited, 8 bytes at a time.
  detail::assignGrowing(row_flags_, static_cast<std::size_t>(w) + 8,
                        0);  // zero tail: whole 8-byte words
  std::uint8_t* no_depth = row_flags_.data();
  for (int y = 0; y < h; ++y) {
    float* z = filled_depth_.ptr<float>(y);
    noDepthRow(z, w, no_depth);
    // Each maximal run [start, end) without depth, between readings at start − 1 and end.
    for (int x = nextSet(no_depth, 0, w); x < w; x = nextSet(no_depth, x, w)) {
      const int start = x, end = nextClear(no_depth, x, w), run = end - start;
      x = end;
      if (start > 0 && end < w && run <= gap && joinable(z[start - 1], z[end], run + 1)) {
        const int last = start - 1;
        const float a = z[last], step = (z[end] - a) / static_cast<float>(run + 1);
        for (int i = 1; i <= run; ++i) z[last + i] = a + step * static_cast<float>(i);
      }
    }
  }
  // Columns, row by row: the pixel above a gap is the last row-filled reading of that column.
  detail::assignGrowing(column_last_, static_cast<std::size_t>(w), -1);
  for (int y = 0; y < h; ++y) {
    float* z = filled_depth_.ptr<float>(y);
    noDepthRow(z, w, no_depth);
    lastReadingRow(no_depth, w, y, column_last_.data());
    for (int x = nextSet(no_depth, 0, w); x < w; x = nextSet(no_depth, x + 1, w)) {
      const int above = column_last_[static_cast<std::size_t>(x)];
      if (above < 0 || y - above > gap) continue;
      const float a = filled_depth_.ptr<float>(above)[x];
      for (int below = y + 1; below <= std::min(h - 1, above + gap + 1); ++below) {
        const float b = filled_depth_.ptr<float>(below)[x];
        if (!validDepth(b)) continue;
        if (joinable(a, b, below - above)) {
          z[x] = a + (b - a) * static_cast<float>(y - above) / static_cast<float>(below - above);
        }
        break;
      }
    }
  }
  return filled_depth_;
}

namespace {

// Smallest eigenvalue and its eigenvector of the covariance of a region's points (RMS distance²
// from the fitted plane, and the plane's normal) and the middle eigenvalue (the spread across the
// region's long axis: a strip has no normal); false with fewer than 3 points.
bool planeOf(double w, const double* p, const double* pp, double& lambda, Eigen::Vector3d& normal,
             double* middle = nullptr) {
  if (w < 3.0) return false;
  const Eigen::Vector3d m(p[0] / w, p[1] / w, p[2] / w);
  Eigen::Matrix3d c;
  c << pp[0] / w, pp[1] / w, pp[2] / w, pp[1] / w, pp[3] / w, pp[4] / w, pp[2] / w, pp[4] / w,
      pp[5] / w;
  c -= m * m.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(c);
  lambda = std::max(0.0, solver.eigenvalues()(0));
  if (middle) *middle = std::max(0.0, solver.eigenvalues()(1));
  normal = solver.eigenvectors().col(0);
  return true;
}

// Per pixel of one row: 1 when the right neighbour's label differs, | 2 when the lower one's
// does (`below` null: the last row).
SEGCAT_CLONES void labelBoundaryRow(const int* __restrict labels, const int* __restrict below,
                                    int w, std::uint8_t* __restrict boundary) {
  for (int x = 0; x + 1 < w; ++x) boundary[x] = labels[x + 1] != labels[x] ? 1 : 0;
  boundary[w - 1] = 0;
  if (below == nullptr) return;
  for (int x = 0; x < w; ++x) boundary[x] |= below[x] != labels[x] ? 2 : 0;
}

// Calls edge(x, y, down) for every pixel (x, y) whose label differs from its right neighbour's
// (down false) or its lower neighbour's (down true), in raster order, for the rows while
// more_rows() holds. A byte per pixel of a row (labelBoundaryRow, into `flags`: width + 8 bytes
// with a zero tail) says where, and only its nonzero bytes are visited, 8 at a time: most of a
// row is inside a segment.
template <class Edge, class MoreRows>
void forEachLabelBoundary(const cv::Mat& labels, std::uint8_t* flags, Edge&& edge,
                          MoreRows&& more_rows) {
  const int w = labels.cols, h = labels.rows;
  for (int y = 0; y < h && more_rows(); ++y) {
    labelBoundaryRow(labels.ptr<int>(y), y + 1 < h ? labels.ptr<int>(y + 1) : nullptr, w, flags);
    forEachMarkedByte(flags, static_cast<std::size_t>(w), 3, [&](std::size_t i) {
      const int x = static_cast<int>(i);
      if (flags[x] & 1) edge(x, y, false);
      if (flags[x] & 2) edge(x, y, true);
    });
  }
}

SEGCAT_CLONES void relabelRow(int* __restrict labels, int w, const int* __restrict new_label) {
  for (int x = 0; x < w; ++x) labels[x] = new_label[labels[x]];
}

}  // namespace

// SegmentInfo::occluded: over the label boundaries (forEachLabelBoundary), an edge counts for both
// sides' boundary, and as occluded for the farther side when the depths differ by more than the
// contour filter's threshold at their mean. Across an edge to pixels without depth (the sensor's
// shadow beside an occluding edge), the first pixel with depth up to kShadow pixels on decides.
void Segmenter::markOccludedSegments(const cv::Mat& depth, Segmentation& out) {
  const int w = out.labels.cols, h = out.labels.rows;
  const auto labels_count = static_cast<std::size_t>(out.count()) + 1;
  if (w == 0 || h == 0 || depth.size() != out.labels.size() || labels_count < 2) return;
  detail::assignGrowing(region_perimeter_, labels_count, 0);
  detail::assignGrowing(occluded_edges_, labels_count, 0);
  int* boundary_edges = region_perimeter_.data();
  int* occluded = occluded_edges_.data();
  detail::assignGrowing(row_flags_, static_cast<std::size_t>(w) + 8, 0);  // zero tail
  const DepthThreshold threshold = depthThreshold(params_);
  constexpr int kShadow = 8;  // px at 640×480
  const int shadow = std::max(1, static_cast<int>(std::lround(kShadow * w / 640.0)));
  // The depth of the first labelled pixel from (x, y) on in direction (dx, dy) within `shadow`
  // pixels, or 0.
  const auto beyond = [&](int x, int y, int dx, int dy) {
    for (int k = 0; k < shadow; ++k, x += dx, y += dy) {
      if (x < 0 || y < 0 || x >= w || y >= h) return 0.0f;
      if (out.labels.ptr<int>(y)[x] != 0) return depth.ptr<float>(y)[x];
    }
    return 0.0f;
  };
  // The edge from (x, y) to its right or lower neighbour.
  const auto visit = [&](int x, int y, bool down) {
    const int dx = down ? 0 : 1, dy = down ? 1 : 0;
    const int a = out.labels.ptr<int>(y)[x], b = out.labels.ptr<int>(y + dy)[x + dx];
    ++boundary_edges[a];
    ++boundary_edges[b];
    const float za = a != 0 ? depth.ptr<float>(y)[x] : beyond(x - dx, y - dy, -dx, -dy);
    const float zb =
        b != 0 ? depth.ptr<float>(y + dy)[x + dx] : beyond(x + 2 * dx, y + 2 * dy, dx, dy);
    if ((a == 0 && b == 0) || !validDepth(za) || !validDepth(zb)) return;
    const float step = threshold.at(0.5f * (za + zb));
    if (a != 0 && za - zb > step) ++occluded[a];
    if (b != 0 && zb - za > step) ++occluded[b];
  };
  forEachLabelBoundary(out.labels, row_flags_.data(), visit, [] { return true; });
  for (std::size_t l = 1; l < labels_count; ++l) {
    out.segments[l - 1].occluded =
        boundary_edges[l] > 0 ? static_cast<float>(occluded[l]) / boundary_edges[l] : 0.0f;
  }
}

// Region merging: the region adjacency graph of the cleaned-up segments, its edges weighted by
// the cone distance of the two segments' mean colours and visited in increasing order; two regions
// merge under the Felzenszwalb rule (w ≤ Int + merge_k/|R| on both sides) when their boundary is
// mostly not depth-cut and their union lies on one plane (RMS distance within the depth noise,
// and, when both are large enough to have a normal, normals within merge_normal_deg).
void Segmenter::regionPriors(const Segmentation& out, std::span<const PriorSample> prior) {
  const auto regions = static_cast<std::size_t>(out.count()) + 1;
  detail::assignGrowing(region_prior_, regions, 0);
  detail::assignGrowing(region_prior_votes_, regions, 0);
  detail::assignGrowing(region_prior_samples_, regions, 0);
  if (!params_.usesPrior() || prior.empty()) return;
  auto regionOf = [&](const PriorSample& s) {
    if (s.u < 0 || s.v < 0 || s.u >= frame_width_ || s.v >= frame_height_ || s.id <= 0) return 0;
    // Block mode: the block the pixel lies in (the last block takes an odd width's last column).
    return out.labels.at<int>(std::min(s.v / scale_, height_ - 1),
                              std::min(s.u / scale_, width_ - 1));
  };
  // Boyer–Moore majority vote per region, then a count of the candidate: a region's prior is
  // the ID that more than half of its samples carry.
  for (const PriorSample& s : prior) {
    const auto l = static_cast<std::size_t>(regionOf(s));
    if (l == 0) continue;
    ++region_prior_samples_[l];
    if (region_prior_votes_[l] == 0) {
      region_prior_[l] = s.id;
      region_prior_votes_[l] = 1;
    } else {
      region_prior_votes_[l] += region_prior_[l] == s.id ? 1 : -1;
    }
  }
  std::fill(region_prior_votes_.begin(), region_prior_votes_.end(), 0);
  for (const PriorSample& s : prior) {
    const auto l = static_cast<std::size_t>(regionOf(s));
    if (l != 0 && region_prior_[l] == s.id) ++region_prior_votes_[l];
  }
  for (std::size_t l = 1; l < regions; ++l) {
    if (2 * region_prior_votes_[l] <= region_prior_samples_[l]) region_prior_[l] = 0;
  }
}

void Segmenter::mergeRegions(const RgbdFrame& frame, Segmentation& out,
                             std::span<const PriorSample> prior) {
  const int count = out.count();
  if (count < 2) return;
  regionPriors(out, prior);
  const int w = width_, h = height_;
  const auto regions = static_cast<std::size_t>(count) + 1;
  const cv::Mat& depth = params_.fill_gap > 0 ? filled_depth_ : frame.depth;
  const Intrinsics in = frame.intrinsics.width == w && frame.intrinsics.height == h
                            ? frame.intrinsics
                            : frame.intrinsics.scaled(w, h);
  const double fx = in.fx > 0 ? in.fx : 525.0, fy = in.fy > 0 ? in.fy : 525.0;
  const double cx = in.cx, cy = in.cy;

  // 1. Statistics on every second pixel of every second row (plenty for a plane and a mean); on
  // every block in block mode (the same samples per area).
  const int sample_step = scale_ > 1 ? 1 : 2;
  detail::assignGrowing(region_stats_, regions, RegionStats{});
  for (int y = 0; y < h; y += sample_step) {
    const int* labels = out.labels.ptr<int>(y);
    const float* z = depth.ptr<float>(y);
    const std::size_t row = static_cast<std::size_t>(y) * w;
    const double ry = (y - cy) / fy;
    // The sums of the current run of one label are kept in `r` (a copy, stored back when the
    // label changes): the same additions in the same order, without a round trip through memory
    // between the samples of a run.
    int run_label = 0;
    RegionStats r{};
    for (int x = 0; x < w; x += sample_step) {
      const int l = labels[x];
      if (l != run_label) {
        if (run_label != 0) region_stats_[static_cast<std::size_t>(run_label)] = r;
        run_label = l;
        if (l != 0) r = region_stats_[static_cast<std::size_t>(l)];
      }
      if (l == 0) continue;
      r.n += 1;
      r.c[0] += cone_x_[row + x];
      r.c[1] += cone_y_[row + x];
      r.c[2] += cone_v_[row + x];
      const double zz = z[x];
      if (!validDepth(z[x])) continue;
      const double xx = (x - cx) / fx * zz, yy = ry * zz;
      r.w += 1;
      r.p[0] += xx;
      r.p[1] += yy;
      r.p[2] += zz;
      r.pp[0] += xx * xx;
      r.pp[1] += xx * yy;
      r.pp[2] += xx * zz;
      r.pp[3] += yy * yy;
      r.pp[4] += yy * zz;
      r.pp[5] += zz * zz;
    }
    if (run_label != 0) region_stats_[static_cast<std::size_t>(run_label)] = r;
  }

  // 2. Adjacent pairs with their pixel-edge and cut-edge counts (open addressing).
  std::size_t table = 64;
  while (table < 16 * regions) table *= 2;
  detail::assignGrowing(region_pairs_, table, RegionPair{0, 0, 0, 0, {0.0f, 0.0f, 0.0f}});
  const std::size_t mask = table - 1;
  std::size_t pairs = 0;
  const float* cone[3] = {cone_x_.data(), cone_y_.data(), cone_v_.data()};
  const bool with_steps = params_.merge_edge_contrast > 0.0f;
  auto add = [&](int a, int b, int key_value, std::size_t pa, std::size_t pb) {
    const bool cut = key_value >= bins_;
    const int bin = cut ? key_value - bins_ : key_value;
    if (a > b) {
      std::swap(a, b);
      std::swap(pa, pb);
    }
    float step[3] = {0.0f, 0.0f, 0.0f};  // only the contrast test reads it
    if (with_steps) {
      for (int c = 0; c < 3; ++c) step[c] = cone[c][pa] - cone[c][pb];
    }
    const std::uint64_t key = (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b);
    for (std::size_t i = (key * 0x9E3779B97F4A7C15ull) >> 40;; ++i) {
      RegionPair& slot = region_pairs_[i & mask];
      if (slot.key == key) {
        ++slot.edges;
        slot.cut += cut ? 1 : 0;
        slot.bins += bin;
        for (int c = 0; c < 3; ++c) slot.step[c] += step[c];
        return;
      }
      if (slot.key == 0) {
        slot = {key, 1, cut ? 1 : 0, bin, {step[0], step[1], step[2]}};
        ++pairs;
        return;
      }
    }
  };
  detail::assignGrowing(region_perimeter_, regions, 0);
  int* perimeter = region_perimeter_.data();
  detail::assignGrowing(row_flags_, static_cast<std::size_t>(w) + 8, 0);  // zero tail
  forEachLabelBoundary(
      out.labels, row_flags_.data(),
      [&](int x, int y, bool down) {
        const int a = out.labels.ptr<int>(y)[x];
        const int b = down ? out.labels.ptr<int>(y + 1)[x] : out.labels.ptr<int>(y)[x + 1];
        ++perimeter[a];
        ++perimeter[b];
        const std::size_t edge = static_cast<std::size_t>(y) * w + x;
        if (a != 0 && b != 0) {
          // The step is taken one pixel further out on either side: rendered and optical edges
          // spread a colour step over two pixels.
          const std::size_t along = down ? static_cast<std::size_t>(w) : 1;
          std::size_t pa = edge, pb = edge + along;
          if (with_steps) {
            if (down ? y > 0 : x > 0) pa -= along;
            if (down ? y + 2 < h : x + 2 < w) pb += along;
          }
          add(a, b, down ? weight_down_[edge] : weight_right_[edge], pa, pb);
        }
      },
      [&] { return pairs * 2 < table; });

  // 3. Pair weights (mean-colour distance) and their order.
  auto squaredColourDistance = [](const RegionStats& a, const RegionStats& b) {
    double d2 = 0;
    for (int c = 0; c < 3; ++c) {
      const double d = a.c[c] / a.n - b.c[c] / b.n;
      d2 += d * d;
    }
    return d2;
  };
  pair_order_.clear();
  detail::assignGrowing(pair_weight_, table, 0.0f);
  for (std::size_t i = 0; i < table; ++i) {
    const RegionPair& pr = region_pairs_[i];
    if (pr.key == 0) continue;
    const RegionStats& a = region_stats_[pr.key >> 32];
    const RegionStats& b = region_stats_[pr.key & 0xffffffffu];
    if (a.n == 0 || b.n == 0) continue;
    pair_weight_[i] = static_cast<float>(std::sqrt(squaredColourDistance(a, b)));
    pair_order_.push_back(static_cast<std::uint32_t>(i));
  }
  std::sort(pair_order_.begin(), pair_order_.end(), [this](std::uint32_t a, std::uint32_t b) {
    return pair_weight_[a] != pair_weight_[b] ? pair_weight_[a] < pair_weight_[b]
                                              : region_pairs_[a].key < region_pairs_[b].key;
  });

  // 4. Felzenszwalb over the regions, with the boundary and plane tests.
  const double scale = static_cast<double>(kReferencePixels) / (static_cast<double>(w) * h);
  // A region's scale is its thickness, 2·pixels / perimeter (the width of a strip), in pixels at
  // 640×480: texture cut into strips or blocks is thin, an object or a sheet of paper is not.
  const double length_scale = std::sqrt(scale);
  auto thickness = [&](double pixels, double edges) {
    return std::max(1.0, 2.0 * pixels / std::max(edges, 1.0) * length_scale);
  };
  region_parent_.resize(regions);
  region_threshold_.resize(regions);
  region_pixels_.resize(regions);
  for (std::size_t l = 0; l < regions; ++l) {
    region_parent_[l] = static_cast<int>(l);
    region_pixels_[l] = l == 0 ? 1 : out.segments[l - 1].pixels;
    region_threshold_[l] =
        static_cast<float>(params_.merge_k / thickness(region_pixels_[l], perimeter[l]));
  }
  auto find = [this](int x) {
    while (region_parent_[static_cast<std::size_t>(x)] != x) {
      const int up = region_parent_[static_cast<std::size_t>(x)];
      region_parent_[static_cast<std::size_t>(x)] = region_parent_[static_cast<std::size_t>(up)];
      x = up;
    }
    return x;
  };
  // Whether a boundary between regions a and b (sums over all its pixel edges) is an object's
  // outline: strong (mean pixel-edge weight ≥ merge_edge_veto) or stepped (the mean colour step
  // across it ≥ merge_edge_contrast and ≥ merge_edge_step_share of their mean-colour distance),
  // with mean colours at least half that apart (a line between equal colours, a tile joint or a
  // groove, is no outline).
  const double veto = params_.merge_edge_veto, step_min = params_.merge_edge_contrast;
  // The smaller of the two thresholds in use.
  const double least =
      veto > 0.0 && step_min > 0.0 ? std::min(veto, step_min) : std::max(veto, step_min);
  auto outlined = [&](int a, int b, const BoundarySums& sums) {
    const double d2 = squaredColourDistance(region_stats_[static_cast<std::size_t>(a)],
                                            region_stats_[static_cast<std::size_t>(b)]);
    const double n = static_cast<double>(std::max<std::int64_t>(sums.edges, 1));
    const double contrast = std::sqrt(sums.step[0] * sums.step[0] + sums.step[1] * sums.step[1] +
                                      sums.step[2] * sums.step[2]) /
                            n;
    const bool strong = veto > 0.0 && static_cast<double>(sums.bins) * bin_width_ >= veto * n &&
                        d2 >= 0.25 * veto * veto;
    const bool stepped = step_min > 0.0 && contrast >= step_min &&
                         contrast >= params_.merge_edge_step_share * std::sqrt(d2) &&
                         d2 >= 0.25 * step_min * step_min;
    return strong || stepped;
  };
  const auto roots = [&](const RegionPair& pr) {
    return std::pair<int, int>(find(static_cast<int>(pr.key >> 32)),
                               find(static_cast<int>(pr.key & 0xffffffffu)));
  };
  // Adds pair pr, whose roots are (x, y), to the sums of the boundary from x's side.
  const auto accumulate = [](BoundarySums& sums, const RegionPair& pr, bool from_first) {
    sums.edges += pr.edges;
    sums.bins += pr.bins;
    sums.cut += pr.cut;
    for (int c = 0; c < 3; ++c) sums.step[c] += (from_first ? 1.0 : -1.0) * pr.step[c];
  };
  // Whether region r lies on region `outer` (their boundary an outline): r does not reach the
  // image border, and of its boundary with regions other than its holes (regions touching only r
  // or another hole, such as the text lines of a sheet) at least merge_enclosure_share is with
  // `outer` or with other regions it lies on too — coplanar (mostly not depth-cut) and across an
  // outline: a sheet on a wall in pieces, beside a door frame; not a refrigerator's lower door,
  // whose outline with the upper one is a quarter of its boundary. Scans of the segments and the
  // pair table, run only for the few boundaries the cheaper outline tests pass.
  constexpr std::size_t kMaxHoles = 64;
  auto enclosedBy = [&](int r, int outer) {
    for (std::size_t l = 1; l < regions; ++l) {  // r goes on out of view: not enclosed
      const cv::Rect& box = out.segments[l - 1].bbox;
      if ((box.x == 0 || box.y == 0 || box.x + box.width == w || box.y + box.height == h) &&
          find(static_cast<int>(l)) == r) {
        return false;
      }
    }
    enclosure_holes_.clear();
    std::int64_t with_outer = 0;
    for (std::size_t i = 0; i < table; ++i) {
      if (region_pairs_[i].key == 0) continue;
      const auto [x, y] = roots(region_pairs_[i]);
      if (x == y) continue;
      if ((x == r && y == outer) || (x == outer && y == r)) with_outer += region_pairs_[i].edges;
      if (x == r && y != outer) enclosure_holes_.push_back(y);
      if (y == r && x != outer) enclosure_holes_.push_back(x);
      if (enclosure_holes_.size() > kMaxHoles) return false;  // bounds the cost; not a sheet
    }
    std::sort(enclosure_holes_.begin(), enclosure_holes_.end());
    enclosure_holes_.erase(std::unique(enclosure_holes_.begin(), enclosure_holes_.end()),
                           enclosure_holes_.end());
    // Neighbours of r touching something else than r or another neighbour are not holes.
    enclosure_open_.assign(enclosure_holes_.size(), 0);
    enclosure_sums_.assign(enclosure_holes_.size(), BoundarySums{});
    const auto neighbour = [&](int x) {
      const auto it = std::lower_bound(enclosure_holes_.begin(), enclosure_holes_.end(), x);
      return it != enclosure_holes_.end() && *it == x
                 ? static_cast<int>(it - enclosure_holes_.begin())
                 : -1;
    };
    for (std::size_t i = 0; i < table && !enclosure_holes_.empty(); ++i) {
      if (region_pairs_[i].key == 0) continue;
      const auto [x, y] = roots(region_pairs_[i]);
      if (x == y) continue;
      if (x == r || y == r) {
        const int other = x == r ? y : x;
        if (other != outer) {
          accumulate(enclosure_sums_[static_cast<std::size_t>(neighbour(other))], region_pairs_[i],
                     x == r);
        }
        continue;
      }
      const int hx = neighbour(x), hy = neighbour(y);
      if (hx >= 0 && hy < 0) enclosure_open_[static_cast<std::size_t>(hx)] = 1;
      if (hy >= 0 && hx < 0) enclosure_open_[static_cast<std::size_t>(hy)] = 1;
    }
    std::int64_t lying = with_outer, total = with_outer;
    for (std::size_t k = 0; k < enclosure_holes_.size(); ++k) {
      if (!enclosure_open_[k]) continue;
      const BoundarySums& sums = enclosure_sums_[k];
      total += sums.edges;
      const bool coplanar =
          static_cast<double>(sums.cut) <= params_.merge_max_cut * static_cast<double>(sums.edges);
      if (params_.merge_enclosure_share < 1.0f && coplanar &&
          outlined(r, enclosure_holes_[k], sums)) {
        lying += sums.edges;
      }
    }
    if (total == with_outer) return true;
    return static_cast<double>(lying) >= params_.merge_enclosure_share * static_cast<double>(total);
  };
  // An outline is judged on the whole boundary between the two regions (all their members'
  // pairs); a pair of regions found to be one stays apart (later pairs of the same two do not
  // merge them).
  outline_pairs_.clear();
  auto isOutline = [&](int a, int b) {
    const std::uint64_t key = (static_cast<std::uint64_t>(std::min(a, b)) << 32) |
                              static_cast<std::uint32_t>(std::max(a, b));
    if (std::find(outline_pairs_.begin(), outline_pairs_.end(), key) != outline_pairs_.end()) {
      return true;
    }
    const auto a_pixels = region_pixels_[static_cast<std::size_t>(a)];
    const auto b_pixels = region_pixels_[static_cast<std::size_t>(b)];
    if (std::min(thickness(a_pixels, perimeter[a]), thickness(b_pixels, perimeter[b])) <
        params_.merge_edge_min_width) {
      return false;
    }
    const double d2 = squaredColourDistance(region_stats_[static_cast<std::size_t>(a)],
                                            region_stats_[static_cast<std::size_t>(b)]);
    if (d2 < 0.25 * least * least) return false;
    BoundarySums sums;
    for (std::size_t i = 0; i < table; ++i) {
      const RegionPair& pr = region_pairs_[i];
      if (pr.key == 0) continue;
      const auto [x, y] = roots(pr);
      if ((x == a && y == b) || (x == b && y == a)) accumulate(sums, pr, x == a);
    }
    if (!outlined(a, b, sums)) return false;
    if (!(a_pixels < b_pixels ? enclosedBy(a, b) : enclosedBy(b, a))) return false;
    outline_pairs_.push_back(key);
    return true;
  };
  const double cos_max = std::cos(params_.merge_normal_deg * 3.14159265358979 / 180.0);
  for (const std::uint32_t i : pair_order_) {
    const RegionPair& pr = region_pairs_[i];
    const float weight = pair_weight_[i];
    const int a = find(static_cast<int>(pr.key >> 32));
    const int b = find(static_cast<int>(pr.key & 0xffffffffu));
    if (a == b) continue;
    // Hysteresis: regions that were one segment in the previous frame merge more easily, regions
    // that were two less easily.
    const std::int64_t prior_a = region_prior_[static_cast<std::size_t>(a)];
    const std::int64_t prior_b = region_prior_[static_cast<std::size_t>(b)];
    const float bias = prior_a == 0 || prior_b == 0 ? 1.0f
                       : prior_a == prior_b         ? 1.0f + params_.merge_prior_same
                                                    : 1.0f - params_.merge_prior_different;
    // A boundary as weak as the inside of a superpixel (a lighting gradient, compression blocks)
    // separates nothing, whatever the mean colours.
    const bool weak_boundary = static_cast<float>(pr.bins) * bin_width_ <=
                               bias * params_.merge_boundary * static_cast<float>(pr.edges);
    if (!weak_boundary && (weight > bias * region_threshold_[static_cast<std::size_t>(a)] ||
                           weight > bias * region_threshold_[static_cast<std::size_t>(b)])) {
      continue;
    }
    if (static_cast<float>(pr.cut) > params_.merge_max_cut * static_cast<float>(pr.edges)) continue;
    if ((params_.merge_edge_veto > 0.0f || params_.merge_edge_contrast > 0.0f) && isOutline(a, b)) {
      continue;
    }
    RegionStats& ra = region_stats_[static_cast<std::size_t>(a)];
    RegionStats& rb = region_stats_[static_cast<std::size_t>(b)];
    RegionStats u;
    u.n = ra.n + rb.n;
    u.w = ra.w + rb.w;
    for (int c = 0; c < 3; ++c) {
      u.c[c] = ra.c[c] + rb.c[c];
      u.p[c] = ra.p[c] + rb.p[c];
    }
    for (int c = 0; c < 6; ++c) u.pp[c] = ra.pp[c] + rb.pp[c];
    // Geometry: the union lies on one plane (RMS distance within the depth noise), and where
    // both regions span enough points to have a normal, their normals agree.
    double lambda = 0;
    Eigen::Vector3d normal;
    if (!planeOf(u.w, u.p, u.pp, lambda, normal)) continue;
    const double z = u.p[2] / u.w;
    const double tolerance =
        std::max<double>(params_.merge_plane_min, params_.merge_plane_coeff * z * z);
    if (lambda > tolerance * tolerance) continue;
    // A region has a normal when it spans well over the noise across its long axis too.
    constexpr double kMinPoints = 16;
    const double min_spread = 9.0 * tolerance * tolerance;
    double la = 0, lb = 0, ma = 0, mb = 0;
    Eigen::Vector3d na, nb;
    if (ra.w >= kMinPoints && rb.w >= kMinPoints && planeOf(ra.w, ra.p, ra.pp, la, na, &ma) &&
        planeOf(rb.w, rb.p, rb.pp, lb, nb, &mb) && ma > min_spread && mb > min_spread &&
        std::abs(na.dot(nb)) < cos_max) {
      continue;
    }
    // Union: the larger region's label stays root (ties: the smaller label).
    int root = a, child = b;
    if (rb.n > ra.n || (rb.n == ra.n && b < a)) std::swap(root, child);
    region_parent_[static_cast<std::size_t>(child)] = root;
    region_stats_[static_cast<std::size_t>(root)] = u;
    if (region_prior_[static_cast<std::size_t>(root)] == 0) {
      region_prior_[static_cast<std::size_t>(root)] =
          region_prior_[static_cast<std::size_t>(child)];
    }
    const int pixels =
        region_pixels_[static_cast<std::size_t>(a)] + region_pixels_[static_cast<std::size_t>(b)];
    perimeter[root] = std::max(1, perimeter[a] + perimeter[b] - 2 * pr.edges);
    region_pixels_[static_cast<std::size_t>(root)] = pixels;
    region_threshold_[static_cast<std::size_t>(root)] =
        weight + static_cast<float>(params_.merge_k / thickness(pixels, perimeter[root]));
  }

  // 5. Compact labels again in raster order of first pixel: old labels are in that order, so a
  // merged region's first old label is its smallest. A merged segment's info is the union of its
  // members' (pixels summed, bounding boxes joined; the border flag is set afterwards).
  detail::assignGrowing(region_label_, regions, 0);
  int next = 0;
  for (std::size_t l = 1; l < regions; ++l) {
    const auto root = static_cast<std::size_t>(find(static_cast<int>(l)));
    if (region_label_[root] == 0) region_label_[root] = ++next;
    region_label_[l] = region_label_[root];
  }
  if (next == count) return;
  detail::assignGrowing(merged_segments_, static_cast<std::size_t>(next), SegmentInfo{});
  for (std::size_t l = 1; l < regions; ++l) {
    const SegmentInfo& member = out.segments[l - 1];
    SegmentInfo& merged = merged_segments_[static_cast<std::size_t>(region_label_[l]) - 1];
    merged.bbox = merged.pixels == 0 ? member.bbox : (merged.bbox | member.bbox);
    merged.pixels += member.pixels;
  }
  out.segments.swap(merged_segments_);
  for (int y = 0; y < h; ++y) {
    int* labels = out.labels.ptr<int>(y);
    relabelRow(labels, w, region_label_.data());
  }
}

namespace {

// Block mode kernels (2×2 blocks), branch-free over a row of blocks so that they vectorise.

// Colour of the blocks over two rows of BGR pixels: the medoid, the pixel with the smallest sum
// of L1 distances to the other three (the first on ties). A block across an edge takes one side's
// colour, not a mixture between the two (the mean made strips of mixed blocks along every edge
// off the block grid, which bridged the region merging from one surface to the next).
// `p`: planar B, G, R of the two rows as float (6 planes of `stride`); `out`: planar B, G, R of
// the blocks. Branch-free (selects), so that it vectorises.
SEGCAT_CLONES void blockColorRow(const float* __restrict p, std::size_t stride, int bw,
                                 float* __restrict out_b, float* __restrict out_g,
                                 float* __restrict out_r) {
  const float* __restrict pb0 = p;
  const float* __restrict pg0 = p + stride;
  const float* __restrict pr0 = p + 2 * stride;
  const float* __restrict pb1 = p + 3 * stride;
  const float* __restrict pg1 = p + 4 * stride;
  const float* __restrict pr1 = p + 5 * stride;
  for (int i = 0; i < bw; ++i) {
    const float b0 = pb0[2 * i], g0 = pg0[2 * i], r0 = pr0[2 * i];
    const float b1 = pb0[2 * i + 1], g1 = pg0[2 * i + 1], r1 = pr0[2 * i + 1];
    const float b2 = pb1[2 * i], g2 = pg1[2 * i], r2 = pr1[2 * i];
    const float b3 = pb1[2 * i + 1], g3 = pg1[2 * i + 1], r3 = pr1[2 * i + 1];
    auto dist = [](float xb, float xg, float xr, float yb, float yg, float yr) {
      return std::fabs(xb - yb) + std::fabs(xg - yg) + std::fabs(xr - yr);  // exact: small ints
    };
    const float d01 = dist(b0, g0, r0, b1, g1, r1), d02 = dist(b0, g0, r0, b2, g2, r2);
    const float d03 = dist(b0, g0, r0, b3, g3, r3), d12 = dist(b1, g1, r1, b2, g2, r2);
    const float d13 = dist(b1, g1, r1, b3, g3, r3), d23 = dist(b2, g2, r2, b3, g3, r3);
    const float s0 = d01 + d02 + d03, s1 = d01 + d12 + d13;
    const float s2 = d02 + d12 + d23, s3 = d03 + d13 + d23;
    // The first of the smallest sums: (0 or 1) against (2 or 3), ties to the lower index.
    const bool t1 = s1 < s0, t3 = s3 < s2;
    const float m01 = t1 ? s1 : s0, m23 = t3 ? s3 : s2;
    const bool t = m23 < m01;
    out_b[i] = t ? (t3 ? b3 : b2) : (t1 ? b1 : b0);
    out_g[i] = t ? (t3 ? g3 : g2) : (t1 ? g1 : g0);
    out_r[i] = t ? (t3 ? r3 : r2) : (t1 ? r1 : r0);
  }
}

// Depth of the blocks over two rows: the mean of the valid readings within max(fixed, coeff·z²)
// of the nearest one (the front surface), 0 without readings.
SEGCAT_CLONES void blockDepthRow(const float* __restrict z0, const float* __restrict z1, int bw,
                                 float fixed, float coeff, float* __restrict out) {
  constexpr float kFar = std::numeric_limits<float>::infinity();
  for (int i = 0; i < bw; ++i) {
    const float a = z0[2 * i], b = z0[2 * i + 1], c = z1[2 * i], d = z1[2 * i + 1];
    const float ma = (a > 0.0f) & (a < 1e30f) ? a : kFar;  // validDepth
    const float mb = (b > 0.0f) & (b < 1e30f) ? b : kFar;
    const float mc = (c > 0.0f) & (c < 1e30f) ? c : kFar;
    const float md = (d > 0.0f) & (d < 1e30f) ? d : kFar;
    const float nearest = std::min(std::min(ma, mb), std::min(mc, md));
    const float limit = nearest + std::max(fixed, coeff * nearest * nearest);
    const int ia = ma <= limit, ib = mb <= limit, ic = mc <= limit, id = md <= limit;
    const float sum = (ia ? a : 0.0f) + (ib ? b : 0.0f) + (ic ? c : 0.0f) + (id ? d : 0.0f);
    const float count = static_cast<float>(ia + ib + ic + id);
    out[i] = nearest < kFar ? sum / count : 0.0f;
  }
}

// flags[i] = 1 where block i of a row has a label and a 4-neighbour of another nonzero label
// (`up` / `down`: the rows above and below, or the row itself at the image's edge).
SEGCAT_CLONES void blockBoundaryRow(const int* __restrict l, const int* __restrict up,
                                    const int* __restrict down, int bw,
                                    std::uint8_t* __restrict flags) {
  auto other = [](int v, int u) { return (u != 0) & (u != v); };
  for (int i = 1; i + 1 < bw; ++i) {
    const int v = l[i];
    flags[i] =
        (v != 0) & (other(v, l[i - 1]) | other(v, l[i + 1]) | other(v, up[i]) | other(v, down[i]))
            ? 1
            : 0;
  }
  for (const int i : {0, bw - 1}) {
    const int v = l[i];
    const bool side = (i > 0 && other(v, l[i - 1])) || (i + 1 < bw && other(v, l[i + 1]));
    flags[i] = v != 0 && (side || other(v, up[i]) || other(v, down[i])) ? 1 : 0;
  }
}

}  // namespace

// Block mode, reduction (2×2 blocks): per block the rounded mean colour and the mean of the valid
// depth readings on the nearest surface (those within the contour threshold of the nearest
// reading), so that a block across an occlusion edge takes the front surface's depth, not one
// between the two surfaces; 0 without readings. An odd width's or height's last column or row is
// left out (expandLabels() gives it the labels of the blocks beside it).
void Segmenter::reduceToBlocks(const RgbdFrame& frame) {
  const int bw = frame_width_ / 2, bh = frame_height_ / 2;
  block_color_.create(bh, bw, CV_8UC3);
  block_depth_.create(bh, bw, CV_32F);
  const DepthThreshold threshold = depthThreshold(params_);
  // Scratch: planar B, G, R of two pixel rows, then of one row of blocks.
  const auto stride = static_cast<std::size_t>(frame_width_);
  block_stats_.resize(6 * stride + 3 * static_cast<std::size_t>(bw));
  float* planes = block_stats_.data();
  float* out_b = planes + 6 * stride;
  float* out_g = out_b + bw;
  float* out_r = out_g + bw;
  for (int by = 0; by < bh; ++by) {
    for (int r = 0; r < 2; ++r) {
      const std::uint8_t* bgr = frame.color.ptr<std::uint8_t>(2 * by + r);
      float* pb = planes + 3 * stride * r;
      float* pg = pb + stride;
      float* pr = pg + stride;
      for (int x = 0; x < 2 * bw; ++x) {
        pb[x] = bgr[3 * x];
        pg[x] = bgr[3 * x + 1];
        pr[x] = bgr[3 * x + 2];
      }
    }
    blockColorRow(planes, stride, bw, out_b, out_g, out_r);
    std::uint8_t* bc = block_color_.ptr<std::uint8_t>(by);
    for (int i = 0; i < bw; ++i) {
      bc[3 * i] = static_cast<std::uint8_t>(out_b[i]);
      bc[3 * i + 1] = static_cast<std::uint8_t>(out_g[i]);
      bc[3 * i + 2] = static_cast<std::uint8_t>(out_r[i]);
    }
    blockDepthRow(frame.depth.ptr<float>(2 * by), frame.depth.ptr<float>(2 * by + 1), bw,
                  threshold.fixed, threshold.coeff, block_depth_.ptr<float>(by));
  }
}

// Block mode, expansion: every pixel takes its block's label (0 only where the whole block has
// no reading and the gap filling did not fill it). In a block beside another segment's block,
// each pixel is refined: it takes the label of the block beside it towards its corner (left or
// right, above or below, or the diagonal one) whose mean colour and depth it resembles most:
// cost = squared BGR distance, + a constant above any colour distance where the depths differ by
// more than the contour threshold (own block first, so it wins ties). Labels are then compacted
// in raster order of first pixel and the segment info is computed at full resolution, as
// cleanup() does.
void Segmenter::expandLabels(const RgbdFrame& frame, Segmentation& out) {
  const int bw = width_, bh = height_, fw = frame_width_, fh = frame_height_;
  const cv::Mat& block_labels = block_out_.labels;
  const DepthThreshold threshold = depthThreshold(params_);
  // Blocks with a 4-neighbour block of another segment (label 0 aside), + 8 zero bytes.
  const auto blocks = static_cast<std::size_t>(bw) * bh;
  detail::assignGrowing(block_flags_, blocks + 8, std::uint8_t{0});
  for (int by = 0; by < bh; ++by) {
    const int* l = block_labels.ptr<int>(by);
    blockBoundaryRow(l, by > 0 ? block_labels.ptr<int>(by - 1) : l,
                     by + 1 < bh ? block_labels.ptr<int>(by + 1) : l, bw,
                     block_flags_.data() + static_cast<std::size_t>(by) * bw);
  }
  detail::assignGrowing(block_map_, static_cast<std::size_t>(block_out_.count()) + 1, 0);
  int* map = block_map_.data();
  out.labels.create(fh, fw, CV_32S);
  out.segments.clear();
  bounds_.clear();
  constexpr int kFar = 1 << 24;  // above any squared BGR distance (3·255² < 2^18)
  for (int y = 0; y < fh; ++y) {
    const int by = std::min(y >> 1, bh - 1);
    const int vy = y == 2 * by ? by - 1 : by + 1;  // the block row towards this pixel's side
    const int* l = block_labels.ptr<int>(by);
    const int* lv = vy >= 0 && vy < bh ? block_labels.ptr<int>(vy) : nullptr;
    const std::uint8_t* bc = block_color_.ptr<std::uint8_t>(by);
    const std::uint8_t* bcv = lv ? block_color_.ptr<std::uint8_t>(vy) : nullptr;
    const float* bz = block_depth_.ptr<float>(by);
    const float* bzv = lv ? block_depth_.ptr<float>(vy) : nullptr;
    const std::uint8_t* flags = block_flags_.data() + static_cast<std::size_t>(by) * bw;
    const std::uint8_t* c = frame.color.ptr<std::uint8_t>(y);
    const float* z = frame.depth.ptr<float>(y);
    int* labels = out.labels.ptr<int>(y);
    // 1. The blocks' labels (block label space), then the refined pixels of boundary blocks.
    for (int bx = 0; bx < bw; ++bx) labels[2 * bx] = labels[2 * bx + 1] = l[bx];
    if (fw > 2 * bw) labels[fw - 1] = l[bw - 1];
    auto cost = [&](int x, const std::uint8_t* mean, float mean_z) {
      int d = 0;
      for (int k = 0; k < 3; ++k) {
        const int e = static_cast<int>(c[3 * x + k]) - static_cast<int>(mean[k]);
        d += e * e;
      }
      const float zz = z[x];
      const bool apart = (zz > 0.0f) & (zz < 1e30f) &
                         (std::fabs(zz - mean_z) > threshold.at(0.5f * (zz + mean_z)));
      return d + (apart ? kFar : 0);  // branch-free: the outcome is unpredictable
    };
    auto refine = [&](int bx, int x, int hx) {
      // Candidates in the order own, beside, above/below, diagonal (a corner pixel whose row
      // and column neighbours are both mixed); a later one wins only when strictly cheaper.
      const int own = l[bx];
      int label = own;
      int best = cost(x, bc + 3 * bx, bz[bx]);
      auto consider = [&](int candidate, const std::uint8_t* mean, float mean_z) {
        if (candidate == 0 || candidate == own) return;
        const int d = cost(x, mean, mean_z);
        label = d < best ? candidate : label;
        best = std::min(best, d);
      };
      const bool has_h = hx >= 0 && hx < bw;
      if (has_h) consider(l[hx], bc + 3 * hx, bz[hx]);
      if (lv) {
        consider(lv[bx], bcv + 3 * bx, bzv[bx]);
        if (has_h) consider(lv[hx], bcv + 3 * hx, bzv[hx]);
      }
      labels[x] = label;
    };
    for (int b0 = 0; b0 < bw; b0 += 8) {
      std::uint64_t word;
      std::memcpy(&word, flags + b0, sizeof word);
      while (word != 0) {
        const int byte = __builtin_ctzll(word) / 8;
        word &= ~(std::uint64_t{0xFF} << (8 * byte));
        const int bx = b0 + byte;
        if (bx >= bw) break;
        refine(bx, 2 * bx, bx - 1);
        refine(bx, 2 * bx + 1, bx + 1);
        if (bx == bw - 1 && fw > 2 * bw) refine(bx, fw - 1, bw);
      }
    }
    // 2. Compact labels in raster order of first pixel, and the segment info per run of one
    // label (a run of one block label is a run of one output label).
    int last_raw = -1, run_label = 0, run_start = 0;
    auto flush = [&](int run_end) {  // the run [run_start, run_end) of run_label
      if (run_label == 0) return;
      SegmentInfo& info = out.segments[static_cast<std::size_t>(run_label) - 1];
      info.pixels += run_end - run_start;
      int* b = &bounds_[4 * (static_cast<std::size_t>(run_label) - 1)];
      b[0] = std::min(b[0], run_start);
      b[2] = std::max(b[2], run_end - 1);
      b[3] = y;  // raster order: y only grows
    };
    for (int x = 0; x < fw; ++x) {
      const int raw = labels[x];
      if (raw != last_raw) {
        flush(x);
        last_raw = raw;
        run_start = x;
        run_label = 0;
        if (raw != 0) {
          int& m = map[raw];
          if (m == 0) {  // first pixel of this segment
            out.segments.push_back({});
            bounds_.insert(bounds_.end(), {x, y, x, y});
            m = static_cast<int>(out.segments.size());
          }
          run_label = m;
        }
      }
      labels[x] = run_label;
    }
    flush(fw);
  }
  for (std::size_t i = 0; i < out.segments.size(); ++i) {
    const int* b = &bounds_[4 * i];
    out.segments[i].bbox = cv::Rect(b[0], b[1], b[2] - b[0] + 1, b[3] - b[1] + 1);
  }
}

}  // namespace segcat
