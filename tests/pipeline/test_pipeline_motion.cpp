// The Pipeline's motion compensation: odometry on real 7-Scenes frames against the dataset's
// poses, the motion source per frame, and "pose" without poses as an error.
#include "segcat/config.hpp"
#include "segcat/io.hpp"
#include "segcat/motion.hpp"
#include "segcat/pipeline.hpp"
#include "segcat/synth.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <numbers>

namespace segcat {
namespace {

// `count` frames of a 7-Scenes folder from `start`, `step` apart.
std::vector<RgbdFrame> readFrames(const std::filesystem::path& dir, int start, int step,
                                  int count) {
  SourceOptions o;
  o.start = start;
  o.step = step;
  o.count = count;
  auto source = openSource(dir.string(), o);
  std::vector<RgbdFrame> frames(static_cast<std::size_t>(count));
  for (RgbdFrame& f : frames) EXPECT_TRUE(source->next(f));
  return frames;
}

// Frames a and b of a 7-Scenes folder.
std::pair<RgbdFrame, RgbdFrame> readPair(const std::filesystem::path& dir, int a, int b) {
  std::vector<RgbdFrame> frames = readFrames(dir, a, b - a, 2);
  return {std::move(frames[0]), std::move(frames[1])};
}

double degrees(const Eigen::Isometry3d& t) {
  return Eigen::AngleAxisd(t.rotation()).angle() * 180.0 / std::numbers::pi;
}

TEST(Odometry, SevenScenesFramesAgreeWithTheDatasetPoses) {
  SEGCAT_SHARED_DATA(dir, "7scenes-redkitchen-tsdf");
  // Consecutive frames (30 Hz) and frames 5 apart; ICP at 160×120 (MotionParams defaults).
  for (const auto& [a, b, tol_m, tol_deg] :
       {std::tuple{40, 41, 0.01, 0.5}, std::tuple{100, 105, 0.02, 1.0}}) {
    const auto [prev, cur] = readPair(dir, a, b);
    ASSERT_TRUE(prev.world_from_camera && cur.world_from_camera);
    const Eigen::Isometry3d truth = cur.world_from_camera->inverse() * *prev.world_from_camera;
    const std::optional<Eigen::Isometry3d> est = estimateOdometry(prev, cur);
    ASSERT_TRUE(est) << "frames " << a << ", " << b;
    const Eigen::Isometry3d error = est->inverse() * truth;
    EXPECT_LT(error.translation().norm(), tol_m)
        << "frames " << a << "," << b << ": moved " << truth.translation().norm() << " m";
    EXPECT_LT(degrees(error), tol_deg) << "frames " << a << "," << b;
    // The estimate carries real motion, not the identity.
    EXPECT_LT((est->translation() - truth.translation()).norm(),
              0.5 * truth.translation().norm() + 0.002);
  }
}

TEST(PipelineMotion, SourcesPerFrameAndPoseRequired) {
  synth::SynthParams params;
  params.setResolution(160, 120);
  const synth::Scene scene = synth::makeScene("tabletop-static", 1);
  auto poses = synth::makeCameraPath(scene, synth::PathKind::orbit, 4, 1, params.path);
  synth::SynthSource source(scene, poses, params, 1);
  Config config;
  Pipeline automatic(config);  // auto: poses
  config.motion.source = "none";
  Pipeline none(config);
  config.motion.source = "pose";
  Pipeline pose(config);
  RgbdFrame frame;
  for (int i = 0; source.next(frame); ++i) {
    const MotionSource expected = i == 0 ? MotionSource::none : MotionSource::pose;
    EXPECT_EQ(automatic.process(frame).motion.source, expected);
    EXPECT_EQ(pose.process(frame).motion.source, expected);
    EXPECT_EQ(none.process(frame).motion.source, MotionSource::none);
    EXPECT_GE(automatic.result().timing_ms.motion, 0.0);
  }
  frame.world_from_camera.reset();
  EXPECT_THROW(pose.process(frame), Error);
  // auto without a pose: odometry (or its counted failure).
  const MotionSource s = automatic.process(frame).motion.source;
  EXPECT_TRUE(s == MotionSource::odometry || s == MotionSource::failed || s == MotionSource::none);
}

// A wall 2 m in front of the camera (identity pose), its left half grey 120 and its right half
// 120 + step, with ±3 colour noise.
RgbdFrame twoGreyWall(int step, int index) {
  RgbdFrame f;
  f.index = index;
  f.intrinsics = Intrinsics{};
  f.world_from_camera = Eigen::Isometry3d::Identity();
  f.depth.create(480, 640, CV_32F);
  f.depth.setTo(2.0f);
  f.color.create(480, 640, CV_8UC3);
  test::paintGreyHalves(f.color, step, 4 + static_cast<unsigned>(index));
  return f;
}

TEST(PipelineMotion, ThePreviousFramesSegmentsAreTheSegmentersPrior) {
  // Frame 0: a 26-level step, two segments with two track IDs. Frame 1: a 14-level step, which
  // on its own is weak enough to merge; moved by the (zero) camera motion, the previous
  // frame says the halves were two, so they stay two. Without motion there is no prior.
  Config config;
  config.segmenter.merge_prior_different = 0.5f;
  config.motion.source = "pose";
  Pipeline pipeline(config);
  config.motion.source = "none";
  Pipeline no_motion(config);
  auto halves = [](const PipelineResult& r) {
    return r.segmentation.labels.at<int>(240, 100) == r.segmentation.labels.at<int>(240, 540) ? 1
                                                                                              : 2;
  };
  EXPECT_EQ(halves(pipeline.process(twoGreyWall(26, 0))), 2);
  EXPECT_EQ(halves(no_motion.process(twoGreyWall(26, 0))), 2);
  EXPECT_EQ(halves(pipeline.process(twoGreyWall(14, 1))), 2);
  EXPECT_EQ(halves(no_motion.process(twoGreyWall(14, 1))), 1);
  // After reset() the pipeline has no previous frame: the frame is segmented on its own.
  pipeline.reset();
  EXPECT_EQ(halves(pipeline.process(twoGreyWall(14, 1))), 1);
}

// prepare() ahead of process(), as the stream runner calls them on two threads: frame n + 1 is
// prepared before frame n is processed, so its region merge still gets frame n's prior, and the
// results equal process() alone (7-Scenes frames with their poses, then the prior-bound wall).
TEST(PipelineMotion, PreparingTheNextFrameAheadGivesTheSameResults) {
  SEGCAT_SHARED_DATA(dir, "7scenes-redkitchen-tsdf");
  const std::vector<RgbdFrame> frames = readFrames(dir, 100, 1, 6);
  Config config;
  Pipeline alone(config), ahead(config);
  ahead.prepare(frames[0]);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (i + 1 < frames.size()) ahead.prepare(frames[i + 1]);
    const PipelineResult& a = alone.process(frames[i]);
    const PipelineResult& b = ahead.process(frames[i]);
    EXPECT_EQ(cv::countNonZero(a.segmentation.labels != b.segmentation.labels), 0) << i;
    ASSERT_EQ(a.tracked.segments.size(), b.tracked.segments.size()) << i;
    for (std::size_t s = 0; s < a.tracked.segments.size(); ++s) {
      EXPECT_EQ(a.tracked.segments[s].id, b.tracked.segments[s].id) << i;
      EXPECT_EQ(a.tracked.segments[s].consistent, b.tracked.segments[s].consistent) << i;
    }
  }
  // The prior reaches a prepared frame: prepared before frame 0 was processed, frame 1's halves
  // still stay two because frame 0 had them apart.
  config.segmenter.merge_prior_different = 0.5f;
  config.motion.source = "pose";
  Pipeline pipeline(config);
  const RgbdFrame f0 = twoGreyWall(26, 0), f1 = twoGreyWall(14, 1);
  pipeline.prepare(f0);
  pipeline.prepare(f1);
  auto halves = [](const PipelineResult& r) {
    return r.segmentation.labels.at<int>(240, 100) == r.segmentation.labels.at<int>(240, 540) ? 1
                                                                                              : 2;
  };
  EXPECT_EQ(halves(pipeline.process(f0)), 2);
  EXPECT_EQ(halves(pipeline.process(f1)), 2);
  // A frame processed without prepare() is segmented whole; after reset() nothing is pending.
  pipeline.prepare(f0);
  pipeline.reset();
  EXPECT_EQ(halves(pipeline.process(f1)), 1);
}

TEST(PipelineMotion, ConfigHasTheMotionSection) {
  const nlohmann::json j = configToJson(Config{});
  ASSERT_TRUE(j.contains("motion"));
  EXPECT_EQ(j["motion"]["source"], "auto");
  EXPECT_EQ(j["motion"]["odometry"], "icp");
  EXPECT_TRUE(j["tracker"].contains("depth_tolerance"));
  EXPECT_EQ(configFromJson({{"motion", {{"source", "none"}}}}, "c.json").motion.source, "none");
  EXPECT_THROW(configFromJson({{"motion", {{"source", "gps"}}}}, "c.json"), Error);
}

}  // namespace
}  // namespace segcat
