#include "segcat/segmentation.hpp"

#include "segmentation/counting_sort.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

namespace segcat {

namespace json_detail {
// The macro defines inline functions; the exported ones below forward to them.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(SegmenterParams, T, k, A, D, depth_threshold,
                                                depth_adaptive, depth_noise_coeff, hsv_bins, rule,
                                                threads)
}  // namespace json_detail

void to_json(nlohmann::json& j, const SegmenterParams& p) {
  json_detail::to_json(j, p);
}
void from_json(const nlohmann::json& j, SegmenterParams& p) {
  json_detail::from_json(j, p);
}

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point& start) {
  const auto now = Clock::now();
  const double ms = std::chrono::duration<double, std::milli>(now - start).count();
  start = now;
  return ms;
}

constexpr int kHueStepsPerSector = 512;  // cos/sin table resolution: 60°/512 = 0.12°
constexpr int kHueSteps = 6 * kHueStepsPerSector;
constexpr float kMaxConeDistance = 2.0f;  // two opposite fully saturated hues
constexpr int kReferencePixels = 640 * 480;

// Runs fn(row_begin, row_end) over [0, rows) on `threads` threads (contiguous row blocks, so the
// result is identical whatever the thread count as long as fn writes only its own rows).
template <class Fn>
void parallelRows(int rows, int threads, Fn fn) {
  threads = std::clamp(threads, 1, std::max(1, rows));
  if (threads == 1) {
    fn(0, rows);
    return;
  }
  std::vector<std::thread> workers;
  workers.reserve(static_cast<std::size_t>(threads - 1));
  const int block = (rows + threads - 1) / threads;
  for (int t = 1; t < threads; ++t) {
    const int begin = std::min(rows, t * block);
    const int end = std::min(rows, begin + block);
    workers.emplace_back([&fn, begin, end] { fn(begin, end); });
  }
  fn(0, std::min(rows, block));
  for (auto& w : workers) w.join();
}

inline bool validDepth(float z) {
  return z > 0.0f && z < 1e30f;
}  // false for NaN too

}  // namespace

Segmenter::Segmenter(SegmenterParams params) : params_(std::move(params)) {
  if (params_.rule != "thesis" && params_.rule != "felzenszwalb") {
    throw Error("segmenter", "rule must be 'thesis' or 'felzenszwalb', got '" + params_.rule + "'");
  }
  if (params_.hsv_bins < 2 || params_.hsv_bins > 65535) {
    throw Error("segmenter",
                "hsv_bins must be in [2, 65535], got " + std::to_string(params_.hsv_bins));
  }
  if (!(params_.depth_threshold > 0.0f) || params_.D < 0 || params_.threads < 1) {
    throw Error("segmenter", "depth_threshold must be > 0, D >= 0 and threads >= 1");
  }
  bins_ = params_.hsv_bins;
  bin_width_ = kMaxConeDistance / static_cast<float>(bins_ - 1);
  cos_lut_.resize(kHueSteps);
  sin_lut_.resize(kHueSteps);
  for (int i = 0; i < kHueSteps; ++i) {
    const double angle = 2.0 * M_PI * i / kHueSteps;
    cos_lut_[i] = static_cast<float>(std::cos(angle));
    sin_lut_[i] = static_cast<float>(std::sin(angle));
  }
}

int Segmenter::edgeBin(std::uint32_t edge) const {
  const std::size_t p = edge >> 1;
  return (edge & 1u) ? weight_down_[p] : weight_right_[p];
}

void Segmenter::segment(const RgbdFrame& frame, Segmentation& out) {
  auto start = Clock::now();
  const auto call_start = start;
  timing_ = {};
  const cv::Mat& color = frame.color;
  const cv::Mat& depth = frame.depth;
  if (color.empty() && depth.empty()) {
    out.labels.release();
    out.segments.clear();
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
  width_ = color.cols;
  height_ = color.rows;
  const std::size_t n = static_cast<std::size_t>(width_) * height_;
  if (cone_x_.size() != n) {
    cone_x_.resize(n);
    cone_y_.resize(n);
    cone_v_.resize(n);
    weight_right_.resize(n);
    weight_down_.resize(n);
    state_right_.resize(n);
    state_down_.resize(n);
    valid_.resize(n);
    nodes_.resize(n);
    label_of_root_.resize(n);
    sorted_.reserve(2 * n);
  }

  buildGraph(color, depth);
  timing_.graph = msSince(start);
  contourFilter(depth);
  timing_.contour_filter = msSince(start);
  sortEdges();
  timing_.sort = msSince(start);
  superpixels();
  timing_.union_find = msSince(start);
  joinSuperpixels();
  timing_.joining = msSince(start);
  cleanup(out);
  timing_.cleanup = msSince(start);
  timing_.total = std::chrono::duration<double, std::milli>(Clock::now() - call_start).count();
}

// Graph (thesis 4.1): HSV-cone coordinates per pixel, then the quantised distance of each pixel to
// its right and lower neighbour. Edges off the image get weight 0 and state "absent" later.
void Segmenter::buildGraph(const cv::Mat& color, const cv::Mat& /*depth*/) {
  const int w = width_;
  const float inv255 = 1.0f / 255.0f;
  parallelRows(height_, params_.threads, [&](int row_begin, int row_end) {
    for (int y = row_begin; y < row_end; ++y) {
      const std::uint8_t* bgr = color.ptr<std::uint8_t>(y);
      float* cx = cone_x_.data() + static_cast<std::size_t>(y) * w;
      float* cy = cone_y_.data() + static_cast<std::size_t>(y) * w;
      float* cv = cone_v_.data() + static_cast<std::size_t>(y) * w;
      for (int x = 0; x < w; ++x) {
        const int b = bgr[3 * x], g = bgr[3 * x + 1], r = bgr[3 * x + 2];
        const int mx = std::max(r, std::max(g, b));
        const int mn = std::min(r, std::min(g, b));
        const int chroma = mx - mn;  // v·s·255
        float hue = 0.0f;            // in sectors of 60°, [0, 6)
        if (chroma > 0) {
          const float inv = 1.0f / static_cast<float>(chroma);
          if (mx == r) {
            hue = static_cast<float>(g - b) * inv;  // [-1, 1]
            if (hue < 0.0f) hue += 6.0f;
          } else if (mx == g) {
            hue = 2.0f + static_cast<float>(b - r) * inv;
          } else {
            hue = 4.0f + static_cast<float>(r - g) * inv;
          }
        }
        int step = static_cast<int>(hue * kHueStepsPerSector + 0.5f);
        if (step >= kHueSteps) step -= kHueSteps;
        const float vs = static_cast<float>(chroma) * inv255;
        cx[x] = vs * cos_lut_[step];
        cy[x] = vs * sin_lut_[step];
        cv[x] = static_cast<float>(mx) * inv255;
      }
    }
  });
  const float inv_bin = 1.0f / bin_width_;
  const int max_bin = bins_ - 1;
  parallelRows(height_, params_.threads, [&](int row_begin, int row_end) {
    for (int y = row_begin; y < row_end; ++y) {
      const std::size_t row = static_cast<std::size_t>(y) * w;
      const float* cx = cone_x_.data() + row;
      const float* cy = cone_y_.data() + row;
      const float* cv = cone_v_.data() + row;
      std::uint16_t* wr = weight_right_.data() + row;
      std::uint16_t* wd = weight_down_.data() + row;
      for (int x = 0; x + 1 < w; ++x) {
        const float dx = cx[x + 1] - cx[x], dy = cy[x + 1] - cy[x], dv = cv[x + 1] - cv[x];
        const int bin = static_cast<int>(std::sqrt(dx * dx + dy * dy + dv * dv) * inv_bin + 0.5f);
        wr[x] = static_cast<std::uint16_t>(std::min(bin, max_bin));
      }
      wr[w - 1] = 0;
      if (y + 1 < height_) {
        for (int x = 0; x < w; ++x) {
          const float dx = cx[x + w] - cx[x], dy = cy[x + w] - cy[x], dv = cv[x + w] - cv[x];
          const int bin = static_cast<int>(std::sqrt(dx * dx + dy * dy + dv * dv) * inv_bin + 0.5f);
          wd[x] = static_cast<std::uint16_t>(std::min(bin, max_bin));
        }
      } else {
        std::fill(wd, wd + w, std::uint16_t{0});
      }
    }
  });
}

// Contour filter (thesis 4.2): an edge with an endpoint without depth is absent; an edge across a
// depth step larger than the threshold is cut (kept only for the small-segment cleanup).
void Segmenter::contourFilter(const cv::Mat& depth) {
  const int w = width_;
  const float fixed = params_.depth_threshold;
  const bool adaptive = params_.depth_adaptive;
  const float coeff = params_.depth_noise_coeff * 0.25f;  // applied to (z_a + z_b)², i.e. 4·z_mean²
  auto state = [fixed, adaptive, coeff](float za, float zb) -> std::uint8_t {
    if (!validDepth(za) || !validDepth(zb)) return 0;
    float threshold = fixed;
    if (adaptive) threshold = std::max(fixed, coeff * (za + zb) * (za + zb));
    return std::fabs(za - zb) > threshold ? 2 : 1;
  };
  parallelRows(height_, params_.threads, [&](int row_begin, int row_end) {
    for (int y = row_begin; y < row_end; ++y) {
      const float* z = depth.ptr<float>(y);
      const std::size_t row = static_cast<std::size_t>(y) * w;
      std::uint8_t* sr = state_right_.data() + row;
      std::uint8_t* sd = state_down_.data() + row;
      std::uint8_t* valid = valid_.data() + row;
      for (int x = 0; x < w; ++x) valid[x] = validDepth(z[x]) ? 1 : 0;
      for (int x = 0; x + 1 < w; ++x) sr[x] = state(z[x], z[x + 1]);
      sr[w - 1] = 0;
      if (y + 1 < height_) {
        const float* z_below = depth.ptr<float>(y + 1);
        for (int x = 0; x < w; ++x) sd[x] = state(z[x], z_below[x]);
      } else {
        std::fill(sd, sd + w, std::uint8_t{0});
      }
    }
  });
}

// Counting sort (thesis 4.3) of all present edges by (uncut before cut, bin), stable in edge id.
void Segmenter::sortEdges() {
  const std::uint8_t* sr = state_right_.data();
  const std::uint8_t* sd = state_down_.data();
  const std::uint16_t* wr = weight_right_.data();
  const std::uint16_t* wd = weight_down_.data();
  const int bins = bins_;
  const auto count = static_cast<std::uint32_t>(2 * cone_x_.size());
  detail::countingSort(
      count, 2 * bins,
      [=](std::uint32_t e) -> int {
        const std::size_t p = e >> 1;
        const int s = (e & 1u) ? sd[p] : sr[p];
        const int bin = (e & 1u) ? wd[p] : wr[p];
        return s == 0 ? -1 : (s - 1) * bins + bin;
      },
      bin_start_, sorted_);
  uncut_count_ = bin_start_[bins];
}

int Segmenter::find(int x) {
  Node* nodes = nodes_.data();
  while (nodes[x].parent != x) {  // path halving
    nodes[x].parent = nodes[nodes[x].parent].parent;
    x = nodes[x].parent;
  }
  return x;
}

int Segmenter::unite(int a, int b) {
  Node* nodes = nodes_.data();
  if (nodes[a].size < nodes[b].size || (nodes[a].size == nodes[b].size && b < a)) std::swap(a, b);
  nodes[b].parent = a;
  nodes[a].size += nodes[b].size;
  return a;
}

// Felzenszwalb superpixels over the uncut edges in weight order (thesis Algorithm 1, or the
// original rule of Felzenszwalb & Huttenlocher 2004).
void Segmenter::superpixels() {
  const int n = static_cast<int>(nodes_.size());
  const bool thesis = params_.rule == "thesis";
  const float initial = thesis ? params_.T : params_.k;  // original: Int(C) = 0, τ = k/1
  Node* nodes = nodes_.data();
  for (int i = 0; i < n; ++i) nodes[i] = {i, 1, initial};
  const int w = width_;
  const float k = params_.k;
  for (int bin = 0; bin < bins_; ++bin) {
    const float weight = static_cast<float>(bin) * bin_width_;
    const std::uint32_t end = bin_start_[bin + 1];
    for (std::uint32_t i = bin_start_[bin]; i < end; ++i) {
      const std::uint32_t e = sorted_[i];
      const int p = static_cast<int>(e >> 1);
      const int q = p + ((e & 1u) ? w : 1);
      const int a = find(p);
      const int b = find(q);
      if (a == b) continue;
      if (thesis) {
        if (weight < nodes[a].threshold && weight < nodes[b].threshold) {
          const int root = unite(a, b);
          nodes[root].threshold += k / static_cast<float>(nodes[root].size);
        }
      } else if (weight <= nodes[a].threshold && weight <= nodes[b].threshold) {
        const int root = unite(a, b);
        nodes[root].threshold = weight + k / static_cast<float>(nodes[root].size);
      }
    }
  }
}

// Superpixel joining (thesis 4.4): every uncut edge between different superpixels with weight
// below A joins them. Only the sorted prefix below A needs visiting.
void Segmenter::joinSuperpixels() {
  const int w = width_;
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
    const int a = find(p);
    const int b = find(q);
    if (a != b) unite(a, b);
  }
}

// Cleanup: segments below D pixels (scaled with the pixel count) join the neighbour across their
// lowest-weight edge, cut or not, by visiting all edges in weight order (uncut and cut lists
// merged). Then compact labels in raster order and the per-segment info.
void Segmenter::cleanup(Segmentation& out) {
  const int n = static_cast<int>(nodes_.size());
  const int w = width_;
  Node* nodes = nodes_.data();
  const int min_size =
      static_cast<int>(std::lround(static_cast<double>(params_.D) * n / kReferencePixels));
  if (min_size > 1) {
    // Only pixels with depth count: one without is a lone root that never merges.
    int small = 0;
    for (int i = 0; i < n; ++i) {
      if (valid_[i] && nodes[i].parent == i && nodes[i].size < min_size) ++small;
    }
    const std::uint32_t uncut_end = static_cast<std::uint32_t>(uncut_count_);
    const auto total = static_cast<std::uint32_t>(sorted_.size());
    std::uint32_t u = 0, c = uncut_end;
    while (small > 0 && (u < uncut_end || c < total)) {
      std::uint32_t e;
      if (c >= total || (u < uncut_end && edgeBin(sorted_[u]) <= edgeBin(sorted_[c]))) {
        e = sorted_[u++];
      } else {
        e = sorted_[c++];
      }
      const int p = static_cast<int>(e >> 1);
      const int q = p + ((e & 1u) ? w : 1);
      const int a = find(p);
      const int b = find(q);
      if (a == b) continue;
      const bool small_a = nodes[a].size < min_size;
      const bool small_b = nodes[b].size < min_size;
      if (!small_a && !small_b) continue;
      const int root = unite(a, b);
      small -= static_cast<int>(small_a) + static_cast<int>(small_b);
      if (nodes[root].size < min_size) ++small;
    }
  }

  out.labels.create(height_, w, CV_32S);
  out.segments.clear();
  bounds_.clear();
  std::fill(label_of_root_.begin(), label_of_root_.end(), 0);
  for (int y = 0; y < height_; ++y) {
    int* labels = out.labels.ptr<int>(y);
    const bool border_row = y == 0 || y == height_ - 1;
    for (int x = 0; x < w; ++x) {
      const int p = y * w + x;
      if (!valid_[p]) {
        labels[x] = 0;
        continue;
      }
      const int root = find(p);
      int label = label_of_root_[root];
      if (label == 0) {
        out.segments.push_back({});
        bounds_.insert(bounds_.end(), {x, y, x, y});
        label = static_cast<int>(out.segments.size());
        label_of_root_[root] = label;
      }
      labels[x] = label;
      SegmentInfo& info = out.segments[label - 1];
      ++info.pixels;
      int* b = &bounds_[4 * (label - 1)];
      b[0] = std::min(b[0], x);
      b[2] = std::max(b[2], x);
      b[3] = y;  // raster order: y only grows
      if (border_row || x == 0 || x == w - 1) info.touches_border = true;
    }
  }
  for (std::size_t i = 0; i < out.segments.size(); ++i) {
    const int* b = &bounds_[4 * i];
    out.segments[i].bbox = cv::Rect(b[0], b[1], b[2] - b[0] + 1, b[3] - b[1] + 1);
  }
}

}  // namespace segcat
