// The optimised segmenter against a straightforward reference implementation written from the
// algorithm description (docs/segmentation.md): scalar per-edge weights, std::stable_sort, a plain
// union-find, a cleanup that visits every edge, labels by a raster scan. Equality is exact (labels
// and segment info), on synthetic and real frames, for both rules and 1 or 2 threads. The
// reference is compiled without target_clones or vectorisation hints, so this also checks that the
// AVX2 kernels give the same bins as plain scalar IEEE arithmetic (determinism across machines).
#include "segcat/io.hpp"
#include "segcat/segmentation.hpp"
#include "segcat/synth.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

namespace segcat {
namespace {

// HSV-cone point of one BGR pixel, the same formula as the segmenter's row kernel.
void conePoint(float b, float g, float r, float& cx, float& cy, float& cv) {
  constexpr float kPi = 3.14159265358979f;
  constexpr float kInv255 = 1.0f / 255.0f;
  const float mx = std::max(r, std::max(g, b));
  const float mn = std::min(r, std::min(g, b));
  const float chroma = mx - mn;
  float h0;  // hue sextant in [-1, 5]
  if (mx == r) {
    h0 = 0.0f + (g - b) / std::max(chroma, 1.0f);
  } else if (mx == g) {
    h0 = 2.0f + (b - r) / std::max(chroma, 1.0f);
  } else {
    h0 = 4.0f + (r - g) / std::max(chroma, 1.0f);
  }
  const float hue = h0 > 3.0f ? h0 - 6.0f : h0;
  const float angle = hue * (kPi / 3.0f);
  const bool reflect = std::fabs(angle) > 0.5f * kPi;
  // Same operation sequence as the kernel's arithmetic select (a + 1·(±π − 2a), or a + 0·(…)).
  const float a = angle + (reflect ? 1.0f : 0.0f) * ((angle > 0.0f ? kPi : -kPi) - 2.0f * angle);
  const float a2 = a * a;
  const float sin_a =
      a * (1.0f + a2 * (-1.0f / 6 + a2 * (1.0f / 120 + a2 * (-1.0f / 5040 + a2 / 362880))));
  const float cos_a =
      1.0f + a2 * (-0.5f + a2 * (1.0f / 24 + a2 * (-1.0f / 720 + a2 * (1.0f / 40320))));
  const float vs = chroma * kInv255;
  cx = vs * (reflect ? -1.0f : 1.0f) * cos_a;
  cy = vs * sin_a;
  cv = mx * kInv255;
}

struct ReferenceForest {
  std::vector<int> parent, size;
  std::vector<float> threshold;
  int find(int x) {
    int root = x;
    while (parent[root] != root) root = parent[root];
    while (parent[x] != root) x = std::exchange(parent[x], root);
    return root;
  }
  // Union by size; equal sizes keep the smaller index as root (the segmenter's documented rule).
  int unite(int a, int b) {
    if (size[a] < size[b] || (size[a] == size[b] && b < a)) std::swap(a, b);
    parent[b] = a;
    size[a] += size[b];
    return a;
  }
};

Segmentation referenceSegment(const RgbdFrame& frame, const SegmenterParams& params) {
  const int w = frame.color.cols, h = frame.color.rows, n = w * h;
  const int bins = params.hsv_bins;
  const float bin_width = 2.0f / static_cast<float>(bins - 1);
  const float inv_bin = 1.0f / bin_width;
  std::vector<float> cx(n), cy(n), cv(n), z(n);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const cv::Vec3b c = frame.color.at<cv::Vec3b>(y, x);
      conePoint(c[0], c[1], c[2], cx[y * w + x], cy[y * w + x], cv[y * w + x]);
      z[y * w + x] = frame.depth.at<float>(y, x);
    }
  }
  auto valid = [&](int p) { return z[p] > 0.0f && z[p] < 1e30f; };
  const float fixed = params.depth_adaptive ? params.depth_threshold_min : params.depth_threshold;
  const float coeff = params.depth_adaptive ? params.depth_noise_coeff * 0.25f : 0.0f;
  // Every edge once (id 2·p + {0 right, 1 down}) with its bin and whether depth cuts it.
  struct Edge {
    std::uint32_t id;
    int p, q, bin;
    bool cut;
  };
  std::vector<Edge> edges;
  for (int p = 0; p < n; ++p) {
    const int x = p % w, y = p / w;
    for (int dir = 0; dir < 2; ++dir) {
      if (dir == 0 && x + 1 >= w) continue;
      if (dir == 1 && y + 1 >= h) continue;
      const int q = p + (dir == 0 ? 1 : w);
      if (!valid(p) || !valid(q)) continue;
      const float dx = cx[q] - cx[p], dy = cy[q] - cy[p], dv = cv[q] - cv[p];
      const int bin = std::min(
          static_cast<int>(std::sqrt(dx * dx + dy * dy + dv * dv) * inv_bin + 0.5f), bins - 1);
      const float zs = z[p] + z[q];
      const bool cut = std::fabs(z[p] - z[q]) > std::max(fixed, coeff * zs * zs);
      edges.push_back({static_cast<std::uint32_t>(2 * p + dir), p, q, bin, cut});
    }
  }
  ReferenceForest forest;
  forest.parent.resize(n);
  std::iota(forest.parent.begin(), forest.parent.end(), 0);
  forest.size.assign(n, 1);
  const bool thesis = params.rule == "thesis";
  forest.threshold.assign(n, thesis ? params.T : params.k);

  // Superpixels over the uncut edges by weight (stable: ties in id order).
  std::vector<Edge> uncut;
  for (const Edge& e : edges) {
    if (!e.cut) uncut.push_back(e);
  }
  std::stable_sort(uncut.begin(), uncut.end(),
                   [](const Edge& a, const Edge& b) { return a.bin < b.bin; });
  for (const Edge& e : uncut) {
    const int a = forest.find(e.p), b = forest.find(e.q);
    if (a == b) continue;
    const float weight = static_cast<float>(e.bin) * bin_width;
    if (thesis && weight < forest.threshold[a] && weight < forest.threshold[b]) {
      const int root = forest.unite(a, b);
      forest.threshold[root] += params.k / static_cast<float>(forest.size[root]);
    } else if (!thesis && weight <= forest.threshold[a] && weight <= forest.threshold[b]) {
      const int root = forest.unite(a, b);
      forest.threshold[root] = weight + params.k / static_cast<float>(forest.size[root]);
    }
  }
  // Joining below A.
  for (const Edge& e : uncut) {
    if (!(static_cast<float>(e.bin) * bin_width < params.A)) continue;
    const int a = forest.find(e.p), b = forest.find(e.q);
    if (a != b) forest.unite(a, b);
  }
  // Cleanup over every edge by (bin, uncut before cut, id).
  const int min_size = static_cast<int>(std::lround(static_cast<double>(params.D) * n / 307200));
  if (min_size > 1) {
    std::stable_sort(edges.begin(), edges.end(), [](const Edge& a, const Edge& b) {
      return 2 * a.bin + (a.cut ? 1 : 0) < 2 * b.bin + (b.cut ? 1 : 0);
    });
    for (const Edge& e : edges) {
      const int a = forest.find(e.p), b = forest.find(e.q);
      if (a != b && (forest.size[a] < min_size || forest.size[b] < min_size)) forest.unite(a, b);
    }
  }
  Segmentation out;
  out.labels = cv::Mat(h, w, CV_32S, cv::Scalar(0));
  std::vector<int> label_of_root(n, 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int p = y * w + x;
      if (!valid(p)) continue;
      int& label = label_of_root[forest.find(p)];
      if (label == 0) {
        out.segments.push_back({0, cv::Rect(x, y, 1, 1), false});
        label = out.count();
      }
      out.labels.at<int>(y, x) = label;
      SegmentInfo& info = out.segments[label - 1];
      ++info.pixels;
      info.bbox |= cv::Rect(x, y, 1, 1);
    }
  }
  markBorderSegments(out.labels, out.segments, params);
  return out;
}

void expectIdentical(const Segmentation& a, const Segmentation& b, const std::string& what) {
  ASSERT_EQ(a.labels.size(), b.labels.size()) << what;
  EXPECT_EQ(cv::countNonZero(a.labels != b.labels), 0) << what;
  ASSERT_EQ(a.count(), b.count()) << what;
  for (int i = 0; i < a.count(); ++i) {
    ASSERT_EQ(a.segments[i].pixels, b.segments[i].pixels) << what << " segment " << i + 1;
    ASSERT_EQ(a.segments[i].bbox, b.segments[i].bbox) << what << " segment " << i + 1;
    ASSERT_EQ(a.segments[i].touches_border, b.segments[i].touches_border) << what;
  }
}

// Parameter sets covering both rules, joining on and off, fixed and adaptive depth threshold.
// The reference covers the thesis's stages; gap filling, the slope test, the crease filter and
// region merging are off here and tested by their exact properties in test_segmenter_geometry.cpp.
SegmenterParams thesisStages(SegmenterParams p = {}) {
  p.fill_gap = 0;
  p.depth_slope = false;
  p.crease_deg = 0.0f;
  p.merge_k = 0.0f;
  return p;
}

std::vector<std::pair<std::string, SegmenterParams>> parameterSets() {
  std::vector<std::pair<std::string, SegmenterParams>> sets;
  sets.emplace_back("defaults", thesisStages());
  SegmenterParams thesis = thesisStages();
  thesis.rule = "thesis";
  thesis.T = 0.03f;
  thesis.k = 0.01f;
  thesis.A = 0.04f;
  thesis.depth_adaptive = false;
  thesis.threads = 2;
  sets.emplace_back("thesis, joining, fixed depth, 2 threads", thesis);
  SegmenterParams original = thesisStages();
  original.k = 2.0f;
  original.A = 0.02f;
  original.D = 80;
  sets.emplace_back("felzenszwalb k 2, joining, D 80", original);
  return sets;
}

void checkFrame(const RgbdFrame& frame, const std::string& name) {
  for (const auto& [what, params] : parameterSets()) {
    Segmenter segmenter(params);
    Segmentation ours;
    segmenter.segment(frame, ours);
    const Segmentation reference = referenceSegment(frame, params);
    EXPECT_GT(reference.count(), 1) << name;
    expectIdentical(ours, reference, name + ", " + what);
    if (what == "defaults") {
      segmenter.segment(frame, ours);  // reused buffers
      expectIdentical(ours, reference, name + ", " + what + ", second call");
    }
  }
}

TEST(SegmenterReference, SyntheticClutterAndOddSizes) {
  std::mt19937 rng(17);
  for (cv::Size size : {cv::Size(640, 480), cv::Size(97, 61), cv::Size(1, 40), cv::Size(40, 1)}) {
    RgbdFrame frame;
    frame.color.create(size, CV_8UC3);
    frame.depth.create(size, CV_32F);
    cv::randu(frame.color, 0, 40);
    frame.color += cv::Scalar(60, 110, 150);
    frame.depth.setTo(1.5f);
    std::uniform_int_distribution<int> pos(0, std::max(size.width, size.height)), col(0, 255);
    std::uniform_real_distribution<float> z(0.5f, 4.0f);
    for (int i = 0; i < 50; ++i) {
      const cv::Rect r =
          cv::Rect(pos(rng), pos(rng), 1 + pos(rng) / 4, 1 + pos(rng) / 4) & cv::Rect({}, size);
      frame.color(r).setTo(cv::Scalar(col(rng), col(rng), col(rng)));
      frame.depth(r).setTo(i % 9 == 0 ? 0.0f : z(rng));
    }
    checkFrame(frame, std::to_string(size.width) + "x" + std::to_string(size.height));
  }
}

TEST(SegmenterReference, RenderedTabletopFrame) {
  const synth::Scene scene = synth::makeScene("tabletop-static", 3);
  synth::SynthParams params;
  const auto poses = synth::makeCameraPath(scene, synth::PathKind::still, 1, 3, params.path);
  synth::SynthSource source(scene, poses, params, 3);
  RgbdFrame frame;
  ASSERT_TRUE(source.next(frame));
  checkFrame(frame, "tabletop-static");
}

TEST(SegmenterReference, SevenScenesFrame) {
  SEGCAT_SHARED_DATA(dir, "7scenes-redkitchen-tsdf");
  SourceOptions options;
  options.start = 150;  // a cluttered view of the kitchen
  options.count = 1;
  auto source = openSource(dir.string(), options);
  RgbdFrame frame;
  ASSERT_TRUE(source->next(frame));
  checkFrame(frame, "7-Scenes frame 150");
}

}  // namespace
}  // namespace segcat
