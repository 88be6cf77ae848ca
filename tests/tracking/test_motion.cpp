// Motion-compensated particles (SPEC §5, docs/tracking.md): particles follow a known camera motion,
// land on the surfaces they sampled, and drop where the depth disagrees; without motion the
// depth-taking tracker is the image-space one.
#include "label_fixtures.hpp"
#include "segcat/features.hpp"
#include "segcat/motion.hpp"
#include "segcat/synth.hpp"
#include "segcat/tracking.hpp"

#include <gtest/gtest.h>

#include <map>
#include <set>

namespace segcat {
namespace {

using test::segmentationFromLabels;

struct Frame {
  RgbdFrame rgbd;
  Segmentation seg;
  std::vector<SegmentFeatureVector> sfvs;
};

// A wall at z = 2 m with `strips` vertical strips 3 px wide (narrower than a cell), each its own
// colour and segment, the whole picture shifted right by `shift` px.
Frame strips(int shift, int count = 12) {
  Frame f;
  f.rgbd.intrinsics = Intrinsics{};
  f.rgbd.depth = cv::Mat(480, 640, CV_32F, cv::Scalar(2.0f));
  f.rgbd.color = cv::Mat(480, 640, CV_8UC3, cv::Scalar(180, 180, 170));
  cv::Mat labels(480, 640, CV_32S, cv::Scalar(1));
  for (int k = 0; k < count; ++k) {
    const cv::Rect box(60 + 45 * k + shift, 100, 3, 120);
    f.rgbd.color(box).setTo(cv::Scalar(20 * k, 200 - 15 * k, 40 + 10 * k));
    labels(box).setTo(k + 2);
  }
  f.seg = segmentationFromLabels(labels);
  FeatureExtractor().extract(f.rgbd, f.seg, f.sfvs);
  return f;
}

// The camera motion that shifts a fronto-parallel surface at depth z right by `shift` px.
Eigen::Isometry3d shiftMotion(int shift, double z = 2.0) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(shift * z / Intrinsics{}.fx, 0, 0);
  return t;
}

TrackedFrame trackWith(ParticleTracker& tracker, const Frame& f,
                       const std::optional<Eigen::Isometry3d>& motion) {
  TrackedFrame out;
  tracker.track(f.seg, f.sfvs, f.rgbd.depth, f.rgbd.intrinsics, motion, out);
  return out;
}

TEST(MotionTracker, ThinStripsKeepTheirIdsUnderAKnownCameraMotion) {
  ParticleTracker moved, still;
  const Frame f0 = strips(0);
  const TrackedFrame m0 = trackWith(moved, f0, std::nullopt);
  TrackedFrame s0;
  still.track(f0.seg, f0.sfvs, s0);
  int kept = 0, lost_still = 0, with_particles = 0;
  TrackedFrame m, s;
  // Four frames, each shifting the strips 13 px further right.
  std::vector<std::int64_t> first(m0.segments.size());
  for (std::size_t k = 0; k < first.size(); ++k) first[k] = m0.segments[k].id;
  for (int i = 1; i <= 4; ++i) {
    const Frame f = strips(13 * i);
    m = trackWith(moved, f, shiftMotion(13));
    still.track(f.seg, f.sfvs, s);
    // A 13 px shift sends two particles into ~23 % of the cells: ~77 % of the cells keep a mover.
    EXPECT_GT(moved.movedParticles(), 3300) << "frame " << i;
  }
  for (std::size_t k = 1; k < m.segments.size(); ++k) {
    if (m0.segments[k].particles == 0) continue;  // no particle ever sampled this strip
    ++with_particles;
    if (m.segments[k].id == first[k]) ++kept;
    if (s.segments[k].id != s0.segments[k].id) ++lost_still;
  }
  EXPECT_GE(with_particles, 8);
  EXPECT_EQ(kept, with_particles);            // with motion: every sampled strip keeps its ID
  EXPECT_GE(lost_still, with_particles / 2);  // image space: the strips' IDs are lost
  EXPECT_EQ(m.segments[0].id, first[0]);      // the wall
  EXPECT_TRUE(m.segments[0].consistent);
}

TEST(MotionTracker, ParticlesOnDisagreeingDepthOrOffImageAreDropped) {
  const Frame f = strips(0);
  {
    ParticleTracker tracker;
    trackWith(tracker, f, std::nullopt);
    trackWith(tracker, f, Eigen::Isometry3d::Identity());
    EXPECT_EQ(tracker.movedParticles(), 80 * 60);  // every cell has depth
  }
  {
    // Predicted 0.3 m nearer than measured (beyond max(0.04, 0.01·z²)): nobody votes.
    ParticleTracker tracker;
    const TrackedFrame t0 = trackWith(tracker, f, std::nullopt);
    Eigen::Isometry3d forward = Eigen::Isometry3d::Identity();
    forward.translation().z() = -0.3;
    const TrackedFrame t1 = trackWith(tracker, f, forward);
    EXPECT_EQ(tracker.movedParticles(), 0);
    EXPECT_NE(t1.segments[0].id, t0.segments[0].id);  // fresh particles: a new ID
  }
  {
    // Half a frame to the left: half of the particles leave the image.
    ParticleTracker tracker;
    trackWith(tracker, f, std::nullopt);
    trackWith(tracker, f, shiftMotion(-320));
    EXPECT_EQ(tracker.movedParticles(), 40 * 60);
  }
  {
    // Landing where there is no depth.
    ParticleTracker tracker;
    trackWith(tracker, f, std::nullopt);
    Frame holes = strips(0);
    holes.rgbd.depth(cv::Rect(0, 0, 320, 480)).setTo(0.0f);
    trackWith(tracker, holes, Eigen::Isometry3d::Identity());
    EXPECT_EQ(tracker.movedParticles(), 40 * 60);
  }
}

TEST(MotionTracker, WithoutMotionTheDepthTrackerIsTheImageSpaceTracker) {
  ParticleTracker image, depth;
  for (int i = 0; i < 12; ++i) {
    const Frame f = strips(-4 * i);
    TrackedFrame a, b;
    image.track(f.seg, f.sfvs, a);
    depth.track(f.seg, f.sfvs, f.rgbd.depth, f.rgbd.intrinsics, std::nullopt, b);
    ASSERT_EQ(a.segments.size(), b.segments.size());
    for (std::size_t s = 0; s < a.segments.size(); ++s) {
      EXPECT_EQ(a.segments[s].id, b.segments[s].id);
      EXPECT_EQ(a.segments[s].mean_lifetime, b.segments[s].mean_lifetime);
      EXPECT_EQ(a.segments[s].particles, b.segments[s].particles);
    }
    EXPECT_EQ(depth.movedParticles(), 0);
  }
}

TEST(MotionTracker, SameSeedSameResultAndBadDepthIsAnError) {
  auto run = [] {
    ParticleTracker tracker;
    std::vector<std::int64_t> ids;
    trackWith(tracker, strips(0), std::nullopt);
    for (int i = 1; i < 6; ++i) {
      for (const TrackedSegment& s : trackWith(tracker, strips(7 * i), shiftMotion(7)).segments) {
        ids.push_back(s.id);
        ids.push_back(static_cast<std::int64_t>(s.mean_lifetime * 1000));
      }
    }
    return ids;
  };
  EXPECT_EQ(run(), run());
  ParticleTracker tracker;
  const Frame f = strips(0);
  TrackedFrame out;
  const cv::Mat small(240, 320, CV_32F, cv::Scalar(1.0f));
  EXPECT_THROW(tracker.track(f.seg, f.sfvs, small, f.rgbd.intrinsics, std::nullopt, out), Error);
}

// The ground-truth part labels of a noise-free rendered hand-held sequence (static office, exact
// poses) as the segmentation: with the poses' motion every large part keeps its track ID.
TEST(MotionTracker, RenderedHandheldSequenceKeepsPartIdsWithPoseMotion) {
  synth::SynthParams params;
  params.setResolution(320, 240);
  params.sensor.enabled = false;
  params.shading = false;
  const synth::Scene scene = synth::makeScene("office-tour", 2);
  const std::vector<Eigen::Isometry3d> poses =
      synth::makeCameraPath(scene, synth::PathKind::handheld, 40, 2, params.path);
  synth::Renderer renderer(scene, params, 2);
  // The thesis's features: with the shape in the score, what keeps the IDs is the compensation.
  ParticleTracker with_pose(withThesisFeatures()), without(withThesisFeatures());
  FeatureExtractor extractor;
  std::map<int, std::int64_t> last_pose, last_none;  // part id → its track ID last frame
  std::set<int> last_whole;
  int compared = 0, changed_pose = 0, changed_none = 0;
  RgbdFrame frame;
  synth::FrameTruth truth;
  std::optional<Eigen::Isometry3d> previous;
  for (int i = 0; i < static_cast<int>(poses.size()); i += 2) {  // 15 Hz: larger steps
    renderer.render(poses[static_cast<std::size_t>(i)], i, frame, truth);
    // Labels 1..S over the visible parts.
    cv::Mat labels(truth.parts.size(), CV_32S, cv::Scalar(0));
    std::map<int, int> label_of;
    std::vector<int> part_of{0};
    for (int v = 0; v < labels.rows; ++v) {
      for (int u = 0; u < labels.cols; ++u) {
        const int part = truth.parts.at<std::uint16_t>(v, u);
        if (part == 0 || frame.depth.at<float>(v, u) <= 0) continue;
        auto [it, added] = label_of.emplace(part, static_cast<int>(label_of.size()) + 1);
        if (added) part_of.push_back(part);
        labels.at<int>(v, u) = it->second;
      }
    }
    const Segmentation seg = segmentationFromLabels(labels);
    std::vector<SegmentFeatureVector> sfvs;
    extractor.extract(frame, seg, sfvs);
    std::optional<Eigen::Isometry3d> motion;
    if (previous) motion = frame.world_from_camera->inverse() * *previous;
    previous = frame.world_from_camera;
    TrackedFrame a, b;
    with_pose.track(seg, sfvs, frame.depth, frame.intrinsics, motion, a);
    without.track(seg, sfvs, b);
    std::map<int, std::int64_t> now_pose, now_none;
    std::set<int> now_whole;
    for (std::size_t s = 0; s < seg.segments.size(); ++s) {
      const int part = part_of[s + 1];
      now_pose[part] = a.segments[s].id;
      now_none[part] = b.segments[s].id;
      // Parts wholly in view in both frames (a part entering or leaving the view changes its shape
      // features, and the thesis's score rightly falls).
      const bool whole = !seg.segments[s].touches_border && seg.segments[s].pixels >= 1000;
      if (whole) now_whole.insert(part);
      if (!whole || !last_whole.count(part)) continue;
      ++compared;
      if (last_pose[part] != a.segments[s].id) ++changed_pose;
      if (last_none[part] != b.segments[s].id) ++changed_none;
    }
    last_pose = now_pose;
    last_none = now_none;
    last_whole = now_whole;
  }
  ASSERT_GT(compared, 30);
  EXPECT_EQ(changed_pose, 0) << changed_pose << " of " << compared;
  EXPECT_GT(changed_none, changed_pose) << changed_none << " of " << compared;
}

TEST(MotionParams, JsonRoundTripAndNames) {
  MotionParams p;
  p.source = "odometry";
  p.odometry_width = 320;
  nlohmann::json j = p;
  const MotionParams q = j.get<MotionParams>();
  EXPECT_EQ(q.source, "odometry");
  EXPECT_EQ(q.odometry_width, 320);
  EXPECT_STREQ(motionSourceName(MotionSource::failed), "failed");
  MotionParams bad;
  bad.source = "gps";
  EXPECT_THROW(MotionEstimator{bad}, Error);
  FrameMotion m;
  EXPECT_TRUE(motionToJson(m)["current_from_previous"].is_null());
  m.source = MotionSource::pose;
  m.current_from_previous = shiftMotion(10);
  const nlohmann::json mj = motionToJson(m);
  EXPECT_EQ(mj["source"], "pose");
  ASSERT_EQ(mj["current_from_previous"].size(), 16u);
  EXPECT_NEAR(mj["current_from_previous"][3].get<double>(), 10 * 2.0 / 525.0, 1e-6);
  EXPECT_EQ(mj["current_from_previous"][15].get<double>(), 1.0);
}

TEST(MotionEstimator, PoseMotionAndMissingPose) {
  MotionParams p;
  p.source = "pose";
  MotionEstimator estimator(p);
  RgbdFrame a;
  a.depth = cv::Mat(48, 64, CV_32F, cv::Scalar(1.0f));
  a.color = cv::Mat(48, 64, CV_8UC3, cv::Scalar(1, 2, 3));
  a.intrinsics = Intrinsics{}.scaled(64, 48);
  a.world_from_camera = Eigen::Isometry3d::Identity();
  RgbdFrame b = a;
  b.world_from_camera->translation() = Eigen::Vector3d(0.1, 0, 0);  // camera moved +x
  EXPECT_EQ(estimator.estimate(a).source, MotionSource::none);      // first frame
  const FrameMotion m = estimator.estimate(b);
  ASSERT_EQ(m.source, MotionSource::pose);
  EXPECT_NEAR(m.current_from_previous->translation().x(), -0.1, 1e-12);  // points move −x
  RgbdFrame c = b;
  c.world_from_camera.reset();
  c.name = "frame-7";
  try {
    estimator.estimate(c);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), "frame-7");
  }
  // auto falls back to odometry without poses; on a featureless flat frame it may fail, which
  // is counted, never thrown.
  MotionEstimator automatic;
  EXPECT_EQ(automatic.estimate(c).source, MotionSource::none);
  const FrameMotion second = automatic.estimate(c);
  EXPECT_TRUE(second.source == MotionSource::odometry || second.source == MotionSource::failed);
  EXPECT_EQ(automatic.odometryFrames(), 1);
  EXPECT_EQ(automatic.failures(), second.source == MotionSource::failed ? 1 : 0);
}

}  // namespace
}  // namespace segcat
