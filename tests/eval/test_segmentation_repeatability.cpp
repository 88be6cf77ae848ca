// Segment repeatability under the ideal (oracle) tracker and the depth-hole stress frames (issue
// 14, deliverable 4): exact values on hand-made views and rendered synthetic sequences.
#include "segcat/eval_segmentation.hpp"
#include "segcat/synth.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace segcat::eval {
namespace {

TEST(DepthHoles, BlanksEveryNthRowAndColumnExactly) {
  RgbdFrame frame;
  frame.depth = cv::Mat(9, 10, CV_32F, cv::Scalar(2.5f));
  frame.color = cv::Mat(9, 10, CV_8UC3, cv::Scalar(1, 2, 3));
  frame.world_from_camera = Eigen::Isometry3d(Eigen::Translation3d(1, 2, 3));
  const RgbdFrame holed = withDepthHoles(frame, 4);
  for (int y = 0; y < 9; ++y) {
    for (int x = 0; x < 10; ++x) {
      const bool hole = y % 4 == 0 || x % 4 == 0;  // rows 0, 4, 8; columns 0, 4, 8
      EXPECT_EQ(holed.depth.at<float>(y, x), hole ? 0.0f : 2.5f) << x << "," << y;
    }
  }
  EXPECT_EQ(cv::countNonZero(holed.depth == 0), 3 * 10 + 3 * 6);
  EXPECT_EQ(cv::countNonZero(frame.depth != 2.5f), 0);  // the input is untouched
  EXPECT_EQ(holed.color.data, frame.color.data);        // colour shared
  ASSERT_TRUE(holed.world_from_camera);
  EXPECT_TRUE(holed.world_from_camera->isApprox(*frame.world_from_camera));
  EXPECT_EQ(cv::countNonZero(withDepthHoles(frame, 2).depth), 4 * 5);  // odd rows × odd columns
  EXPECT_THROW(withDepthHoles(frame, 1), Error);
}

// A fronto-parallel wall 2 m away filling a 640 × 480 image (fx 500), camera at world x = `x`.
RgbdFrame wallFrame(double x, int index) {
  RgbdFrame frame;
  frame.intrinsics = {500.0, 500.0, 320.0, 240.0, 640, 480};
  frame.depth = cv::Mat(480, 640, CV_32F, cv::Scalar(2.0f));
  frame.color = cv::Mat(480, 640, CV_8UC3, cv::Scalar(90, 90, 90));
  frame.world_from_camera = Eigen::Isometry3d(Eigen::Translation3d(x, 0, 0));
  frame.index = index;
  frame.name = "wall" + std::to_string(index);
  return frame;
}

// A fixed 8 × 8 grid of labels (80 × 60 px cells), whatever the image shows.
cv::Mat gridLabels() {
  cv::Mat labels(480, 640, CV_32S);
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) labels.at<int>(y, x) = 1 + (y / 60) * 8 + x / 80;
  return labels;
}

TEST(Repeatability, FixedGridOnAMovingWallScoresTheShareOfPixelsStayingInTheirCell) {
  // The camera moves 16 mm right per frame: the wall moves exactly 4 px left (500 · 0.016 / 2).
  RepeatabilityParams params;
  params.offsets = {1, 2};
  RepeatabilityMeter meter(params);
  for (int i = 0; i < 3; ++i) meter.add(wallFrame(0.016 * i, i), gridLabels());
  const RepeatabilityResult& r = meter.result();
  EXPECT_EQ(r.frames, 3);
  EXPECT_DOUBLE_EQ(r.segments_per_frame, 64.0);
  ASSERT_EQ(r.warp.count(1), 1u);
  ASSERT_EQ(r.warp.count(2), 1u);
  // t+1 (2 pairs): columns 4..639 land inside; the first 4 columns of cells 1..7 land in the cell
  // to their left, which the oracle gave its own ID (it receives 76 columns from itself, 4 from
  // its right neighbour). Same per cell: 76 of 80 columns.
  const WarpSurvival& w1 = r.warp.at(1);
  EXPECT_EQ(w1.compared, 2 * 636 * 480);
  EXPECT_EQ(w1.same, 2 * 8 * 76 * 480);
  EXPECT_DOUBLE_EQ(w1.share(), 608.0 / 636.0);
  // t+2 (1 pair): the IDs are carried through frame 1, the shift is 8 px.
  const WarpSurvival& w2 = r.warp.at(2);
  EXPECT_EQ(w2.compared, 632 * 480);
  EXPECT_DOUBLE_EQ(w2.share(), 8.0 * 72 / 632);
  EXPECT_EQ(w1.segments, 2 * 64);
  EXPECT_EQ(w1.changed, 0);
}

TEST(Repeatability, OracleTakesTheMajorityIdLargestSegmentFirstAndOneToOne) {
  // Frame 0: left half (label 1) and right half (label 2). Frame 1, same pose: three segments —
  // columns 0..199 (label 1), 200..329 (label 2), 330..639 (label 3). Label 3 (310 columns) is
  // the largest and takes the right half's ID; label 1 (200) the left half's; label 2 (130) gets
  // its majority (the left half's, 120 columns against 10), already taken: a new ID.
  RepeatabilityParams params;
  params.offsets = {1};
  RepeatabilityMeter meter(params);
  cv::Mat halves(480, 640, CV_32S, cv::Scalar(1));
  halves.colRange(320, 640).setTo(2);
  meter.add(wallFrame(0, 0), halves);
  cv::Mat thirds(480, 640, CV_32S, cv::Scalar(1));
  thirds.colRange(200, 330).setTo(2);
  thirds.colRange(330, 640).setTo(3);
  meter.add(wallFrame(0, 1), thirds);
  const WarpSurvival& w = meter.result().warp.at(1);
  EXPECT_EQ(w.compared, 640 * 480);
  EXPECT_EQ(w.same, (200 + 310) * 480);

  OracleTracker oracle;
  TrackedView a;
  a.labels = halves;
  a.depth = cv::Mat(480, 640, CV_32F, cv::Scalar(2.0f));
  a.intrinsics = wallFrame(0, 0).intrinsics;
  oracle.track(a);
  EXPECT_EQ(a.ids, (std::vector<std::int64_t>{1, 2}));  // fresh, largest first (ties: lower)
  TrackedView b = a;
  b.labels = thirds;
  oracle.track(b);
  EXPECT_EQ(b.ids, (std::vector<std::int64_t>{1, 3, 2}));
}

TEST(Repeatability, NeedsPosesAndCv32sLabels) {
  RepeatabilityMeter meter;
  RgbdFrame frame = wallFrame(0, 0);
  EXPECT_THROW(meter.add(frame, cv::Mat(480, 640, CV_16U, cv::Scalar(1))), Error);
  frame.world_from_camera.reset();
  EXPECT_THROW(meter.add(frame, gridLabels()), Error);
  EXPECT_THROW(RepeatabilityMeter(RepeatabilityParams{{0}}), Error);
}

// A rendered synthetic sequence without sensor noise: the tabletop seen from its static camera,
// moving `step` m to the side per frame.
std::unique_ptr<synth::SynthSource> tabletop(double step, int frames) {
  synth::Scene scene = synth::makeScene("tabletop-static", 1);
  synth::SynthParams params;
  params.sensor.enabled = false;
  params.setResolution(320, 240);
  const Eigen::Isometry3d start = synth::lookAt(scene.rig.static_eye, scene.rig.target);
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < frames; ++i) poses.push_back(start * Eigen::Translation3d(step * i, 0, 0));
  return std::make_unique<synth::SynthSource>(scene, poses, params, 1);
}

TEST(Repeatability, StaticNoiseFreeRenderingRepeatsExactly) {
  RepeatabilityParams params;
  params.offsets = {1, 3};
  auto still = tabletop(0.0, 4);
  const RepeatabilityReport r = measureRepeatability(*still, SegmenterParams{}, params);
  EXPECT_EQ(r.original.frames, 4);
  EXPECT_GT(r.original.segments_per_frame, 1.0);
  EXPECT_GT(r.original.warp.at(1).compared, 30000);
  EXPECT_DOUBLE_EQ(r.original.warp.at(1).share(), 1.0);  // the same frame, the same segments
  EXPECT_DOUBLE_EQ(r.original.warp.at(3).share(), 1.0);
  EXPECT_EQ(r.holes.frames, 0);  // not asked for
}

TEST(Repeatability, TinyCameraMoveKeepsAlmostEveryPixel) {
  RepeatabilityParams params;
  params.offsets = {1, 4};
  params.holes = 4;
  auto moving = tabletop(0.002, 5);  // 2 mm per frame
  const RepeatabilityReport r = measureRepeatability(*moving, SegmenterParams{}, params);
  // 0.986 / 0.984 measured: a crease's cut pixels join one face or the other as the view moves.
  EXPECT_GE(r.original.warp.at(1).share(), 0.98);
  EXPECT_GE(r.original.warp.at(4).share(), 0.98);
  EXPECT_EQ(r.holes.frames, 5);  // measured on the holed frames too (no threshold: issue 14)
  EXPECT_GT(r.holes.segments_per_frame, 0.0);
}

TEST(Repeatability, CommandLineNamesAnInputWithoutPoses) {
  if (std::string(SEGCAT_BINARY).empty()) GTEST_SKIP() << "built without the command line";
  test::TempDir dir;
  cv::imwrite((dir / "c.png").string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(10, 20, 30)));
  cv::imwrite((dir / "d.png").string(), cv::Mat(48, 64, CV_16U, cv::Scalar(5000)));
  const auto r = test::runSegcat("eval repeatability " + test::shellQuote(dir.path()) +
                                 " --color c.png --depth d.png --depth-scale 5000 "
                                 "--intrinsics 50,50,32,24 --quiet");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err.rfind("segcat: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("no camera pose"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;  // one line
}

}  // namespace
}  // namespace segcat::eval
