// Block mode of the segmenter (SegmenterParams::block = 2, docs/segmentation.md "Block mode"): the
// labels stay at the frame's resolution with the full-resolution contract, the output does not
// depend on the thread count, and on an image whose 2×2 blocks are uniform it gives the segments of
// full resolution.
#include "segcat/io.hpp"
#include "segcat/segmentation.hpp"
#include "segcat/synth.hpp"
#include "test_support.hpp"

#include "uniform_frame.hpp"

#include <gtest/gtest.h>

#include <random>
#include <set>

namespace segcat {
namespace {

SegmenterParams blockParams(int block, int threads = 1) {
  SegmenterParams p;
  p.block = block;
  p.threads = threads;
  return p;
}

using test::makeFrame;

// The block-mode contract: labels of the frame's size, never 0 on a pixel with depth (0 on a 2×2
// block without any reading, unless the gap filling filled it), compact 1..S in raster order of
// first pixel, and SegmentInfo matching the image.
void expectBlockContract(const RgbdFrame& frame, const Segmentation& s) {
  ASSERT_EQ(s.labels.type(), CV_32S);
  ASSERT_EQ(s.labels.size(), frame.depth.size());
  const int w = frame.depth.cols, h = frame.depth.rows;
  std::vector<SegmentInfo> recomputed(s.segments.size());
  std::vector<bool> seen(s.segments.size(), false);
  int next_new = 1;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const float z = frame.depth.at<float>(y, x);
      const int l = s.labels.at<int>(y, x);
      if (z > 0.0f && std::isfinite(z)) {
        ASSERT_NE(l, 0) << "at " << x << "," << y;
      }
      if (l == 0) continue;
      ASSERT_GE(l, 1);
      ASSERT_LE(l, s.count());
      if (!seen[l - 1]) {
        ASSERT_EQ(l, next_new) << "labels not in raster order of first pixel at " << x << "," << y;
        ++next_new;
      }
      SegmentInfo& r = recomputed[l - 1];
      r.bbox = seen[l - 1] ? (r.bbox | cv::Rect(x, y, 1, 1)) : cv::Rect(x, y, 1, 1);
      seen[l - 1] = true;
      ++r.pixels;
    }
  }
  markBorderSegments(s.labels, recomputed, SegmenterParams{});
  for (std::size_t i = 0; i < s.segments.size(); ++i) {
    EXPECT_TRUE(seen[i]) << "label " << i + 1 << " unused";
    EXPECT_EQ(s.segments[i].pixels, recomputed[i].pixels);
    EXPECT_EQ(s.segments[i].bbox, recomputed[i].bbox);
    EXPECT_EQ(s.segments[i].touches_border, recomputed[i].touches_border);
  }
}

void expectSame(const Segmentation& a, const Segmentation& b, const std::string& what) {
  ASSERT_EQ(a.labels.size(), b.labels.size()) << what;
  EXPECT_EQ(cv::countNonZero(a.labels != b.labels), 0) << what;
  ASSERT_EQ(a.count(), b.count()) << what;
  for (int i = 0; i < a.count(); ++i) {
    EXPECT_EQ(a.segments[i].pixels, b.segments[i].pixels) << what << " label " << i + 1;
    EXPECT_EQ(a.segments[i].bbox, b.segments[i].bbox) << what << " label " << i + 1;
    EXPECT_EQ(a.segments[i].touches_border, b.segments[i].touches_border) << what;
  }
}

// Rectangles of random colour and depth (some without depth) on a noisy background.
RgbdFrame clutter(cv::Size size, unsigned seed) {
  RgbdFrame frame = makeFrame(size.width, size.height, {90, 110, 130}, 2.0f);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> noise(-4, 4);
  for (auto it = frame.color.begin<cv::Vec3b>(); it != frame.color.end<cv::Vec3b>(); ++it) {
    for (int c = 0; c < 3; ++c) (*it)[c] = cv::saturate_cast<std::uint8_t>((*it)[c] + noise(rng));
  }
  std::uniform_int_distribution<int> px(0, size.width - 1), py(0, size.height - 1), col(0, 255);
  std::uniform_real_distribution<float> z(0.5f, 4.0f);
  for (int i = 0; i < 60; ++i) {
    const cv::Rect r =
        cv::Rect(px(rng), py(rng), 3 + px(rng) / 5, 3 + py(rng) / 5) & cv::Rect({}, size);
    frame.color(r).setTo(cv::Scalar(col(rng), col(rng), col(rng)));
    frame.depth(r).setTo(i % 9 == 0 ? 0.0f : z(rng));
  }
  return frame;
}

TEST(SegmenterBlock, LabelsHaveTheFramesSizeAndTheFullResolutionContract) {
  for (const cv::Size size : {cv::Size(640, 480), cv::Size(97, 61), cv::Size(320, 241)}) {
    const RgbdFrame frame = clutter(size, 11);
    Segmenter segmenter(blockParams(2));
    Segmentation s;
    segmenter.segment(frame, s);
    SCOPED_TRACE(std::to_string(size.width) + "x" + std::to_string(size.height));
    expectBlockContract(frame, s);
    EXPECT_GT(s.count(), 10);
    cv::Mat cuts;
    segmenter.depthCutMask(cuts);
    EXPECT_EQ(cuts.size(), frame.depth.size());
    EXPECT_GT(cv::countNonZero(cuts), 0);
  }
}

TEST(SegmenterBlock, OutputDoesNotDependOnTheThreadCountOrOnReuse) {
  const RgbdFrame a = clutter({640, 480}, 3), b = clutter({640, 480}, 4);
  Segmenter one(blockParams(2, 1)), two(blockParams(2, 2));
  Segmentation s1, s2, fresh;
  for (const RgbdFrame* f : {&a, &b, &a}) {
    one.segment(*f, s1);
    two.segment(*f, s2);
    Segmenter(blockParams(2)).segment(*f, fresh);
    expectSame(s1, s2, "1 vs 2 threads");
    expectSame(s1, fresh, "reused vs fresh segmenter");
  }
}

TEST(SegmenterBlock, RealFramesDoNotDependOnTheThreadCount) {
  SEGCAT_SHARED_DATA(dir, "7scenes-redkitchen-tsdf");
  SourceOptions options;
  options.start = 150;
  options.count = 2;
  auto source = openSource(dir.string(), options);
  Segmenter one(blockParams(2, 1)), two(blockParams(2, 2));
  Segmentation s1, s2;
  for (RgbdFrame f; source->next(f);) {
    one.segment(f, s1);
    two.segment(f, s2);
    expectBlockContract(f, s1);
    expectSame(s1, s2, "7-Scenes, 1 vs 2 threads");
    // Far fewer segments than pixels, and a similar count to full resolution.
    Segmentation full;
    Segmenter(blockParams(1)).segment(f, full);
    EXPECT_GT(s1.count(), full.count() / 2);
    EXPECT_LT(s1.count(), full.count() * 2);
  }
}

TEST(SegmenterBlock, AnImageOfUniformBlocksGivesTheFullResolutionSegments) {
  // Patches of distinct colour and depth whose edges lie on even coordinates: every 2×2 block is
  // uniform, so the blocks see the same surfaces and the labels are those of full resolution.
  RgbdFrame frame = makeFrame(320, 240, {60, 60, 180}, 1.5f);
  frame.color(cv::Rect(40, 30, 120, 90)).setTo(cv::Scalar(40, 170, 40));
  frame.depth(cv::Rect(40, 30, 120, 90)).setTo(1.2f);
  frame.color(cv::Rect(200, 100, 80, 100)).setTo(cv::Scalar(200, 60, 60));  // colour only
  frame.depth(cv::Rect(60, 160, 100, 60)).setTo(1.0f);                      // depth only
  frame.depth(cv::Rect(240, 20, 40, 40)).setTo(0.0f);                       // no reading
  Segmentation full, blocks;
  Segmenter(blockParams(1)).segment(frame, full);
  Segmenter(blockParams(2)).segment(frame, blocks);
  EXPECT_EQ(full.count(), 4);  // background, green, blue, the nearer patch
  expectSame(full, blocks, "uniform 2x2 blocks");
}

TEST(SegmenterBlock, BoundariesOffTheBlockGridFollowTheFullResolutionEdges) {
  // A square at odd coordinates, apart in colour and depth: the refinement gives every pixel of
  // the blocks it cuts through to the side whose depth and colour it has.
  RgbdFrame frame = makeFrame(320, 240, {60, 60, 180}, 2.0f);
  const cv::Rect square(101, 71, 61, 47);
  frame.color(square).setTo(cv::Scalar(40, 170, 40));
  frame.depth(square).setTo(1.5f);
  Segmentation s;
  Segmenter(blockParams(2)).segment(frame, s);
  expectBlockContract(frame, s);
  ASSERT_EQ(s.count(), 2);
  EXPECT_EQ(s.segments[1].bbox, square);
  EXPECT_EQ(s.segments[1].pixels, square.area());
}

TEST(SegmenterBlock, ImagesTooSmallForBlocksAreSegmentedAtFullResolution) {
  for (const cv::Size size : {cv::Size(1, 40), cv::Size(40, 1), cv::Size(15, 15)}) {
    const RgbdFrame frame = clutter(size, 5);
    Segmentation full, blocks;
    Segmenter(blockParams(1)).segment(frame, full);
    Segmenter(blockParams(2)).segment(frame, blocks);
    expectSame(full, blocks, std::to_string(size.width) + "x" + std::to_string(size.height));
  }
}

TEST(SegmenterBlock, BlockSizesOtherThanOneAndTwoAreRejected) {
  EXPECT_THROW(Segmenter(blockParams(0)), Error);
  EXPECT_THROW(Segmenter(blockParams(3)), Error);
  SegmenterParams p;
  nlohmann::json j = p;
  EXPECT_EQ(j.at("block"), 1);
  j["block"] = 2;
  EXPECT_EQ(j.get<SegmenterParams>().block, 2);
}

}  // namespace
}  // namespace segcat
