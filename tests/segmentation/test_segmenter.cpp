// Exact synthetic frames for the segmenter (SPEC §3): every expected segment is known by
// construction.
#include "segcat/segmentation.hpp"
#include "segmentation/counting_sort.hpp"

#include "uniform_frame.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>
#include <set>

namespace segcat {
namespace {

using test::makeFrame;

// Adds uniform colour noise of ±amplitude per channel (deterministic seed).
void addColorNoise(cv::Mat& color, int amplitude, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> noise(-amplitude, amplitude);
  for (auto it = color.begin<cv::Vec3b>(); it != color.end<cv::Vec3b>(); ++it) {
    for (int c = 0; c < 3; ++c) (*it)[c] = cv::saturate_cast<std::uint8_t>((*it)[c] + noise(rng));
  }
}

// The set of distinct labels inside `rect`.
std::set<int> labelsIn(const Segmentation& s, cv::Rect rect) {
  std::set<int> out;
  for (int y = rect.y; y < rect.y + rect.height; ++y) {
    for (int x = rect.x; x < rect.x + rect.width; ++x) out.insert(s.labels.at<int>(y, x));
  }
  return out;
}

// Labels are 0 exactly where depth is missing, compact 1..S, and SegmentInfo matches the image.
void expectConsistent(const RgbdFrame& frame, const Segmentation& s) {
  ASSERT_EQ(s.labels.type(), CV_32S);
  ASSERT_EQ(s.labels.size(), frame.depth.size());
  std::vector<SegmentInfo> recomputed(s.segments.size());
  std::vector<bool> seen(s.segments.size(), false);
  for (int y = 0; y < s.labels.rows; ++y) {
    for (int x = 0; x < s.labels.cols; ++x) {
      const float z = frame.depth.at<float>(y, x);
      const int l = s.labels.at<int>(y, x);
      const bool valid = z > 0.0f && std::isfinite(z);
      ASSERT_EQ(l != 0, valid) << "at " << x << "," << y;
      if (!valid) continue;
      ASSERT_GE(l, 1);
      ASSERT_LE(l, s.count());
      SegmentInfo& r = recomputed[l - 1];
      r.bbox = seen[l - 1] ? (r.bbox | cv::Rect(x, y, 1, 1)) : cv::Rect(x, y, 1, 1);
      seen[l - 1] = true;
      ++r.pixels;
    }
  }
  markBorderSegments(s.labels, recomputed, SegmenterParams{});  // tested on its own below
  for (std::size_t i = 0; i < s.segments.size(); ++i) {
    EXPECT_TRUE(seen[i]) << "label " << i + 1 << " unused";
    EXPECT_EQ(s.segments[i].pixels, recomputed[i].pixels);
    EXPECT_EQ(s.segments[i].bbox, recomputed[i].bbox);
    EXPECT_EQ(s.segments[i].touches_border, recomputed[i].touches_border);
  }
}

TEST(Segmenter, PlanarPatchesSeparatedByDepthStepsGiveExactSegments) {
  // Three vertical 40-px stripes; the outer two share a colour, so only depth separates them from
  // the middle one's neighbours... and a fourth patch of another colour at the same depth.
  RgbdFrame frame = makeFrame(160, 60, {40, 40, 200}, 1.0f);
  frame.depth(cv::Rect(40, 0, 40, 60)).setTo(1.2f);                      // step 20 cm
  frame.depth(cv::Rect(80, 0, 40, 60)).setTo(1.4f);                      // step 20 cm
  frame.color(cv::Rect(80, 0, 40, 60)).setTo(cv::Scalar(200, 60, 30));   // blue-ish
  frame.color(cv::Rect(120, 0, 40, 60)).setTo(cv::Scalar(30, 200, 30));  // green, depth 1.0
  frame.depth(cv::Rect(120, 0, 40, 60)).setTo(1.0f);                     // step 40 cm
  Segmenter segmenter;
  Segmentation s;
  segmenter.segment(frame, s);
  expectConsistent(frame, s);
  ASSERT_EQ(s.count(), 4);
  for (int i = 0; i < 4; ++i) {
    const cv::Rect stripe(40 * i, 0, 40, 60);
    const auto labels = labelsIn(s, stripe);
    ASSERT_EQ(labels.size(), 1u) << "stripe " << i;
    EXPECT_EQ(*labels.begin(), i + 1);  // raster order of first appearance
    EXPECT_EQ(s.segments[i].bbox, stripe);
    EXPECT_EQ(s.segments[i].pixels, 40 * 60);
    EXPECT_TRUE(s.segments[i].touches_border);
  }
}

// Real sensors' registered depth leaves a band without depth along the sides (8–45 px at 640×480):
// a surface cut by the image edge ends at the band, not at the image border.
TEST(MarkBorderSegments, ASegmentReachingABandWithoutDepthTouchesTheBorder) {
  const int w = 160, h = 120;
  cv::Mat labels(h, w, CV_32S, cv::Scalar(3));  // 3: the background plane
  labels.colRange(w - 12, w).setTo(0);          // the band: 12 columns without depth
  const cv::Rect middle(40, 30, 60, 60), at_band(120, 30, 26, 60), short_of_band(102, 95, 42, 10);
  labels(middle).setTo(1);
  labels(at_band).setTo(2);        // ends at column 145, 2 px before the band's first column (148)
  labels(short_of_band).setTo(4);  // ends at column 143
  std::vector<SegmentInfo> segments = {{middle.area(), middle, false},
                                       {at_band.area(), at_band, false},
                                       {0, cv::Rect(0, 0, w - 12, h), false},
                                       {short_of_band.area(), short_of_band, false}};
  markBorderSegments(labels, segments, SegmenterParams{});
  EXPECT_FALSE(segments[0].touches_border);
  EXPECT_TRUE(segments[1].touches_border);  // within 2 px of the band: a ragged edge
  EXPECT_TRUE(segments[2].touches_border);  // the image border
  EXPECT_FALSE(segments[3].touches_border);

  // A band wider than border_band_max_share of the side is an object without depth, not the
  // sensor's margin: only the share counts (here 5 % of 160 = 8 columns, inner edge at 151).
  SegmenterParams narrow;
  narrow.border_band_max_share = 0.05f;
  for (SegmentInfo& s : segments) s.touches_border = false;
  markBorderSegments(labels, segments, narrow);
  EXPECT_FALSE(segments[1].touches_border);
  EXPECT_TRUE(segments[2].touches_border);

  // Without a band the image border alone counts.
  labels.colRange(w - 12, w).setTo(3);
  for (SegmentInfo& s : segments) s.touches_border = false;
  markBorderSegments(labels, segments, SegmenterParams{});
  EXPECT_FALSE(segments[1].touches_border);
  EXPECT_FALSE(segments[3].touches_border);
}

TEST(Segmenter, DepthStepSeparatesIdenticalColour) {
  // Same noisy colour everywhere; a closed 6 cm step around a square must keep it apart.
  RgbdFrame frame = makeFrame(120, 100, {90, 120, 150}, 2.0f);
  addColorNoise(frame.color, 6, 7);
  const cv::Rect inner(30, 30, 50, 40);
  frame.depth(inner).setTo(2.06f);
  SegmenterParams params;
  params.A = 0.5f;  // joining would merge everything of this colour if the cut let it
  Segmenter segmenter(params);
  Segmentation s;
  segmenter.segment(frame, s);
  expectConsistent(frame, s);
  const auto inside = labelsIn(s, inner);
  std::set<int> outside;
  for (int y = 0; y < 100; ++y) {
    for (int x = 0; x < 120; ++x) {
      if (!inner.contains({x, y})) outside.insert(s.labels.at<int>(y, x));
    }
  }
  for (int l : inside) EXPECT_EQ(outside.count(l), 0u) << "label " << l << " crosses the step";
  EXPECT_EQ(inside.size(), 1u);
  EXPECT_EQ(outside.size(), 1u);

  // A 4 cm step is below the threshold: one segment.
  frame.depth(inner).setTo(2.04f);
  segmenter.segment(frame, s);
  EXPECT_EQ(s.count(), 1);
}

TEST(Segmenter, NoSuperpixelCrossesADepthCut) {
  // With joining and cleanup off, no uncut path crosses a closed cut: every cut edge separates.
  RgbdFrame frame = makeFrame(100, 80, {120, 120, 120}, 1.5f);
  addColorNoise(frame.color, 20, 3);
  frame.depth(cv::Rect(20, 10, 30, 50)).setTo(1.6f);
  frame.depth(cv::Rect(60, 20, 30, 30)).setTo(1.3f);
  SegmenterParams params;
  params.A = 0.0f;
  params.D = 0;
  Segmenter segmenter(params);
  Segmentation s;
  segmenter.segment(frame, s);
  for (int y = 0; y < 80; ++y) {
    for (int x = 0; x < 100; ++x) {
      const float z = frame.depth.at<float>(y, x);
      if (x + 1 < 100 && std::fabs(z - frame.depth.at<float>(y, x + 1)) > 0.05f) {
        ASSERT_NE(s.labels.at<int>(y, x), s.labels.at<int>(y, x + 1));
      }
      if (y + 1 < 80 && std::fabs(z - frame.depth.at<float>(y + 1, x)) > 0.05f) {
        ASSERT_NE(s.labels.at<int>(y, x), s.labels.at<int>(y + 1, x));
      }
    }
  }
}

// Hue sweeps red -> yellow -> green over 320 px at constant depth (1 or 2 levels per px); `blue`
// is the constant third channel.
RgbdFrame hueRamp(int blue) {
  RgbdFrame frame = makeFrame(320, 60, {0, 0, 0}, 1.0f);
  for (int x = 0; x < 320; ++x) {
    const int t = x * 510 / 319;
    const int r = t <= 255 ? 255 : 510 - t;
    const int g = std::min(t, 255);
    frame.color.col(x).setTo(cv::Scalar(blue, g, r));
  }
  return frame;
}

TEST(Segmenter, SmoothColourRampIsOneSegment) {
  // Blue 0: chroma stays 255, so every column step is the same HSV-cone distance (bins 2 and 4
  // alternating). The default rule keeps it one segment.
  const RgbdFrame frame = hueRamp(0);
  Segmenter segmenter;
  Segmentation s;
  segmenter.segment(frame, s);
  expectConsistent(frame, s);
  EXPECT_EQ(s.count(), 1);
}

TEST(Segmenter, RampWhoseRateJumpsSplitsUnderTheOriginalRuleOnly) {
  // Blue 30: while g (left end) or r (right end) is below 30 the minimum channel moves too, so
  // the cone distance per column is 1.5x larger there (bins 3/6 against 2/4). Under the original
  // rule a large segment's threshold tends to its largest internal edge (k/|C| -> 0), so the
  // 282-column middle (bin 4, τ = 4 bins + k/16920, k 32) rejects the bin-6 steps: 3 segments.
  // The thesis rule's thresholds only grow (T += k/N): one segment. Region merging (on by
  // default) joins the three coplanar pieces across their weak boundaries. docs/segmentation.md.
  const RgbdFrame frame = hueRamp(30);
  Segmentation s;
  SegmenterParams original;
  original.merge_k = 0.0f;
  Segmenter(original).segment(frame, s);
  expectConsistent(frame, s);
  ASSERT_EQ(s.count(), 3);
  EXPECT_EQ(s.segments[0].bbox, cv::Rect(0, 0, 19, 60));
  EXPECT_EQ(s.segments[1].bbox, cv::Rect(19, 0, 282, 60));
  EXPECT_EQ(s.segments[2].bbox, cv::Rect(301, 0, 19, 60));
  SegmenterParams thesis = original;
  thesis.rule = "thesis";
  thesis.k = 0.01f;
  Segmenter(thesis).segment(frame, s);
  EXPECT_EQ(s.count(), 1);
  Segmenter(SegmenterParams{}).segment(frame, s);
  EXPECT_EQ(s.count(), 1);
}

TEST(Segmenter, TwentyPixelIslandMergesIntoItsNeighbour) {
  RgbdFrame frame = makeFrame(640, 480, {60, 60, 60}, 1.0f);
  const cv::Rect left(0, 0, 320, 480);
  frame.color(left).setTo(cv::Scalar(200, 40, 40));
  const cv::Rect island(100, 200, 5, 4);  // 20 px of a very different colour inside `left`
  frame.color(island).setTo(cv::Scalar(0, 255, 255));
  SegmenterParams params;  // thesis rule with small k: the island is a superpixel of its own
  params.rule = "thesis";
  params.k = 0.01f;
  params.D = 0;
  Segmentation s;
  Segmenter(params).segment(frame, s);
  ASSERT_EQ(s.count(), 3);  // without cleanup the island is its own segment
  EXPECT_EQ(s.segments[s.labels.at<int>(201, 101) - 1].pixels, 20);

  params.D = 30;  // at 640×480
  Segmenter segmenter(params);
  segmenter.segment(frame, s);
  expectConsistent(frame, s);
  ASSERT_EQ(s.count(), 2);
  EXPECT_EQ(labelsIn(s, left).size(), 1u);
  EXPECT_EQ(s.segments[s.labels.at<int>(0, 0) - 1].pixels, 320 * 480);
}

TEST(Segmenter, EveryEdgeStoredOnceAndSortedByWeight) {
  RgbdFrame frame = makeFrame(640, 480, {10, 100, 200}, 1.0f);
  addColorNoise(frame.color, 30, 11);
  frame.depth(cv::Rect(300, 0, 340, 480)).setTo(3.0f);  // 480 cut right edges
  Segmenter segmenter;
  Segmentation s;
  segmenter.segment(frame, s);
  const auto& edges = segmenter.sortedEdges();
  ASSERT_EQ(edges.size(), 613280u);
  EXPECT_EQ(segmenter.uncutEdgeCount(), 613280u - 480u);
  std::vector<std::uint32_t> unique = edges;
  std::sort(unique.begin(), unique.end());
  EXPECT_EQ(std::unique(unique.begin(), unique.end()), unique.end());
  for (std::size_t i = 1; i < edges.size(); ++i) {
    if (i == segmenter.uncutEdgeCount()) continue;  // the cut list starts again at bin 0
    ASSERT_LE(segmenter.edgeBin(edges[i - 1]), segmenter.edgeBin(edges[i]));
    if (segmenter.edgeBin(edges[i - 1]) == segmenter.edgeBin(edges[i])) {
      ASSERT_LT(edges[i - 1], edges[i]);  // stable
    }
  }
}

TEST(CountingSort, AgreesWithStableSort) {
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> key(-1, 99);
  std::vector<int> keys(20000);
  for (int& k : keys) k = key(rng);
  std::vector<std::uint32_t> start, order;
  detail::countingSort(
      static_cast<std::uint32_t>(keys.size()), 100, [&](std::uint32_t i) { return keys[i]; }, start,
      order);
  std::vector<std::uint32_t> reference;
  for (std::uint32_t i = 0; i < keys.size(); ++i) {
    if (keys[i] >= 0) reference.push_back(i);
  }
  std::stable_sort(reference.begin(), reference.end(),
                   [&](std::uint32_t a, std::uint32_t b) { return keys[a] < keys[b]; });
  EXPECT_EQ(order, reference);
  ASSERT_EQ(start.size(), 101u);
  for (int k = 0; k < 100; ++k) {
    for (std::uint32_t i = start[k]; i < start[k + 1]; ++i) ASSERT_EQ(keys[order[i]], k);
  }
}

RgbdFrame clutteredFrame() {
  RgbdFrame frame = makeFrame(640, 480, {80, 110, 140}, 1.2f);
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> pos(0, 600), size(10, 120), col(0, 255);
  std::uniform_real_distribution<float> z(0.5f, 4.0f);
  for (int i = 0; i < 60; ++i) {
    const cv::Rect r =
        cv::Rect(pos(rng), pos(rng) * 480 / 640, size(rng), size(rng)) & cv::Rect(0, 0, 640, 480);
    frame.color(r).setTo(cv::Scalar(col(rng), col(rng), col(rng)));
    frame.depth(r).setTo(i % 7 == 0 ? 0.0f : z(rng));
  }
  addColorNoise(frame.color, 12, 9);
  return frame;
}

TEST(Segmenter, DeterministicAndIndependentOfThreadCount) {
  const RgbdFrame frame = clutteredFrame();
  for (const char* rule : {"thesis", "felzenszwalb"}) {
    SegmenterParams params;
    params.rule = rule;
    params.depth_adaptive = std::string(rule) == "thesis";
    Segmenter one(params);
    params.threads = 2;
    Segmenter two(params);
    Segmentation a, b, c;
    one.segment(frame, a);
    one.segment(frame, b);  // second call reuses the buffers
    two.segment(frame, c);
    expectConsistent(frame, a);
    EXPECT_GT(a.count(), 20) << rule;
    EXPECT_EQ(cv::countNonZero(a.labels != b.labels), 0) << rule;
    EXPECT_EQ(cv::countNonZero(a.labels != c.labels), 0) << rule;
    EXPECT_EQ(a.count(), c.count());
  }
}

// segment() in two halves, prepare() and finish(), gives the same labels and segment info, also
// with two frames in flight on two segmenters (prepared A, prepared B, finished A, finished B),
// in block mode, and for an empty frame; finish() needs a prepare() before it.
TEST(Segmenter, PrepareAndFinishGiveTheSameAsSegment) {
  const RgbdFrame first = clutteredFrame();
  RgbdFrame second = clutteredFrame();
  cv::flip(first.color, second.color, 1);
  cv::flip(first.depth, second.depth, 1);
  for (const int block : {1, 2}) {
    SegmenterParams params;
    params.block = block;
    Segmenter whole(params), a(params), b(params);
    Segmentation expected_first, expected_second, split_first, split_second;
    whole.segment(first, expected_first);
    whole.segment(second, expected_second);
    a.prepare(first, split_first);
    b.prepare(second, split_second);
    a.finish(first, split_first);
    b.finish(second, split_second);
    for (const auto& [expected, split] :
         {std::pair{&expected_first, &split_first}, std::pair{&expected_second, &split_second}}) {
      EXPECT_GT(expected->count(), 20) << block;
      EXPECT_EQ(cv::countNonZero(expected->labels != split->labels), 0) << block;
      ASSERT_EQ(expected->count(), split->count()) << block;
      for (std::size_t i = 0; i < expected->segments.size(); ++i) {
        EXPECT_EQ(expected->segments[i].pixels, split->segments[i].pixels);
        EXPECT_EQ(expected->segments[i].bbox, split->segments[i].bbox);
        EXPECT_EQ(expected->segments[i].touches_border, split->segments[i].touches_border);
      }
    }
    EXPECT_GT(a.lastTiming().merging, 0.0);
    EXPECT_GE(a.lastTiming().total, a.lastTiming().union_find + a.lastTiming().merging);
    EXPECT_THROW(a.finish(first, split_first), Error);  // already finished
    RgbdFrame mismatch = first;
    mismatch.depth = first.depth(cv::Rect(0, 0, 64, 48)).clone();
    EXPECT_THROW(a.prepare(mismatch, split_first), Error);
    EXPECT_THROW(a.finish(mismatch, split_first), Error);  // a failed prepare leaves nothing
    Segmentation empty;
    a.prepare(RgbdFrame{}, empty);
    a.finish(RgbdFrame{}, empty);
    EXPECT_TRUE(empty.labels.empty());
    EXPECT_EQ(empty.count(), 0);
  }
}

TEST(Segmenter, ThesisAndOriginalRuleDiffer) {
  // The rules give different superpixels on the same noisy frame (the option really switches).
  const RgbdFrame frame = clutteredFrame();
  SegmenterParams thesis, original;
  thesis.A = original.A = 0.0f;
  thesis.D = original.D = 0;
  thesis.rule = "thesis";
  thesis.k = 0.01f;
  original.rule = "felzenszwalb";
  Segmentation a, b;
  Segmenter(thesis).segment(frame, a);
  Segmenter(original).segment(frame, b);
  EXPECT_NE(a.count(), b.count());
}

TEST(Segmenter, BadAndDegenerateInput) {
  Segmenter segmenter;
  Segmentation s;
  segmenter.segment(RgbdFrame{}, s);  // empty
  EXPECT_EQ(s.count(), 0);

  RgbdFrame invalid = makeFrame(64, 48, {1, 2, 3}, 0.0f);
  invalid.depth.at<float>(3, 3) = std::numeric_limits<float>::quiet_NaN();
  segmenter.segment(invalid, s);
  EXPECT_EQ(s.count(), 0);
  EXPECT_EQ(cv::countNonZero(s.labels), 0);

  RgbdFrame one = makeFrame(1, 1, {1, 2, 3}, 1.0f);
  segmenter.segment(one, s);
  ASSERT_EQ(s.count(), 1);
  EXPECT_EQ(s.segments[0].bbox, cv::Rect(0, 0, 1, 1));
  EXPECT_TRUE(s.segments[0].touches_border);

  RgbdFrame row = makeFrame(50, 1, {1, 2, 3}, 1.0f);
  row.depth.colRange(25, 50).setTo(2.0f);
  segmenter.segment(row, s);
  expectConsistent(row, s);
  EXPECT_EQ(s.count(), 2);
  RgbdFrame column = makeFrame(1, 50, {1, 2, 3}, 1.0f);
  segmenter.segment(column, s);
  EXPECT_EQ(s.count(), 1);

  RgbdFrame mismatch = makeFrame(64, 48, {1, 2, 3}, 1.0f);
  mismatch.depth = cv::Mat(48, 63, CV_32F, cv::Scalar(1.0f));
  EXPECT_THROW(segmenter.segment(mismatch, s), Error);
  RgbdFrame wrong_type = makeFrame(64, 48, {1, 2, 3}, 1.0f);
  wrong_type.depth.convertTo(wrong_type.depth, CV_16U);
  EXPECT_THROW(segmenter.segment(wrong_type, s), Error);
  SegmenterParams bad;
  bad.rule = "nope";
  EXPECT_THROW(Segmenter{bad}, Error);
}

TEST(Segmenter, ColourAndDepthSizeMismatchIsAnErrorNamingTheFrame) {
  Segmenter segmenter;
  Segmentation s;
  RgbdFrame frame = makeFrame(64, 48, {1, 2, 3}, 1.0f);
  frame.name = "frame-000007";
  frame.depth = cv::Mat(47, 64, CV_32F, cv::Scalar(1.0f));
  try {
    segmenter.segment(frame, s);
    FAIL() << "no Error for 64x48 colour with 64x47 depth";
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), "frame-000007");
    EXPECT_NE(std::string(e.what()).find("64x48"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("64x47"), std::string::npos) << e.what();
  }
  frame.color.release();  // depth without colour
  EXPECT_THROW(segmenter.segment(frame, s), Error);
  // The segmenter still works on a good frame afterwards.
  segmenter.segment(makeFrame(64, 48, {1, 2, 3}, 1.0f), s);
  EXPECT_EQ(s.count(), 1);
}

TEST(SegmenterParams, JsonRoundTrip) {
  SegmenterParams p;
  p.T = 0.5f;
  p.rule = "felzenszwalb";
  const nlohmann::json j = p;
  const auto q = j.get<SegmenterParams>();
  EXPECT_FLOAT_EQ(q.T, 0.5f);
  EXPECT_EQ(q.rule, "felzenszwalb");
  EXPECT_EQ(q.D, 30);
}

}  // namespace
}  // namespace segcat
