#include "segcat/core.hpp"
#include "segcat/objects.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "sfv_fixtures.hpp"
namespace segcat {
namespace {

using test::unitFloors;

SegmentFeatureVector panel(float length, float width, Eigen::Vector3f centroid) {
  return test::panelSfv(length, width, centroid, 30, 50, 200);
}

MatchCandidate seg(int label, int track, const SegmentFeatureVector& s, bool consistent = true,
                   bool border = false) {
  return test::matchCandidate(label, s, 500, consistent, track, border);
}

// A two-drawer cabinet (tracks 7 and 8) and a distractor (track 9), at depth z, drawer length l.
std::vector<MatchCandidate> cabinetFrame(float z, float l, bool consistent, bool border = false,
                                         int track_a = 7, int track_b = 8) {
  return {seg(1, track_a, panel(l, 0.3f, {0, 0, z}), consistent, border),
          seg(2, track_b, panel(l, 0.3f, {0, 0.32f, z}), consistent),
          seg(3, 9, panel(1.5f, 1.0f, {1, 0, z + 1}), true)};
}

// The thesis's rule: a selected segment missing from a frame stops learning at once.
LearnerParams stopAtOnce() {
  LearnerParams p;
  p.max_missing_frames = 0;
  return p;
}

TEST(TemplateLearner, WarmsUpThenSamplesUntilASegmentIsLost) {
  const int selected[] = {1, 2};
  TemplateLearner learner(cabinetFrame(2.0f, 0.5f, false), selected, std::nullopt, stopAtOnce(),
                          unitFloors());
  EXPECT_EQ(learner.status(), TemplateLearner::Status::kWarmingUp);
  EXPECT_EQ(learner.trackIds(), (std::vector<std::int64_t>{7, 8}));
  learner.addFrame(cabinetFrame(2.0f, 0.5f, false), std::nullopt);
  EXPECT_EQ(learner.samples(), 0);
  learner.addFrame(cabinetFrame(2.0f, 0.50f, true), std::nullopt);
  learner.addFrame(cabinetFrame(2.1f, 0.52f, true), std::nullopt);
  // A frame where drawer 0 touches the border gives no sample but does not stop learning.
  learner.addFrame(cabinetFrame(2.1f, 0.52f, true, true), std::nullopt);
  EXPECT_EQ(learner.status(), TemplateLearner::Status::kSampling);
  learner.addFrame(cabinetFrame(2.2f, 0.54f, true), std::nullopt);
  EXPECT_EQ(learner.samples(), 3);
  EXPECT_EQ(learner.currentLabels(), (std::vector<int>{1, 2}));
  // Drawer 1 is gone (its track ID vanished, nothing similar nearby): learning stops.
  std::vector<MatchCandidate> lost = cabinetFrame(2.2f, 0.54f, true);
  lost.erase(lost.begin() + 1);
  EXPECT_EQ(learner.addFrame(lost, std::nullopt), TemplateLearner::Status::kStopped);
  EXPECT_NE(learner.stopReason().find("track ID 8"), std::string::npos) << learner.stopReason();
  learner.addFrame(cabinetFrame(2.2f, 0.54f, true), std::nullopt);
  EXPECT_EQ(learner.samples(), 3);
  const ObjectTemplate& t = learner.objectTemplate();
  ASSERT_EQ(t.segmentCount(), 2);
  EXPECT_NEAR(t.segments[0].mean(kLength), 0.52, 1e-6);
  EXPECT_NEAR(t.segments[0].stddev(kLength), std::sqrt(0.0008 / 3.0), 1e-6);
  EXPECT_NEAR(t.edge(0, 1).mean(kDistance), 0.32, 1e-6);
  EXPECT_NEAR(t.edge(0, 1).mean(kNormalDot), 1.0, 1e-6);
}

TEST(TemplateLearner, ANewTrackIdOfTheSameSurfaceIsFollowed) {
  const int selected[] = {1, 2};
  TemplateLearner learner(cabinetFrame(2.0f, 0.5f, true), selected, std::nullopt, stopAtOnce(),
                          unitFloors());
  EXPECT_EQ(learner.samples(), 1);
  // Sparse keyframe: the tracker re-labelled drawer 0 (track 7 → 40), which moved 0.2 m.
  learner.addFrame(cabinetFrame(2.2f, 0.5f, true, false, 40, 8), std::nullopt);
  EXPECT_EQ(learner.status(), TemplateLearner::Status::kSampling);
  EXPECT_EQ(learner.samples(), 2);
  EXPECT_EQ(learner.reassociations(), 1);
  EXPECT_EQ(learner.trackIds(), (std::vector<std::int64_t>{40, 8}));

  LearnerParams strict = stopAtOnce();
  strict.reassociate = false;
  TemplateLearner plain(cabinetFrame(2.0f, 0.5f, true), selected, std::nullopt, strict,
                        unitFloors());
  EXPECT_EQ(plain.addFrame(cabinetFrame(2.2f, 0.5f, true, false, 40, 8), std::nullopt),
            TemplateLearner::Status::kStopped);
}

TEST(TemplateLearner, ReassociationNeedsSimilarShapeAndPlausibleMotion) {
  const int selected[] = {1, 2};
  // The re-labelled segment is twice as long: not the same drawer.
  TemplateLearner a(cabinetFrame(2.0f, 0.5f, true), selected, std::nullopt, stopAtOnce(),
                    unitFloors());
  std::vector<MatchCandidate> frame = cabinetFrame(2.0f, 0.5f, true, false, 40, 8);
  frame[0].sfv = panel(1.0f, 0.3f, {0, 0, 2.0f});
  EXPECT_EQ(a.addFrame(frame, std::nullopt), TemplateLearner::Status::kStopped);
  // Same shape but 2 m away, without poses: too far.
  TemplateLearner b(cabinetFrame(2.0f, 0.5f, true), selected, std::nullopt, stopAtOnce(),
                    unitFloors());
  frame = cabinetFrame(2.0f, 0.5f, true, false, 40, 8);
  frame[0].sfv.centroid = {2, 0, 2};
  EXPECT_EQ(b.addFrame(frame, std::nullopt), TemplateLearner::Status::kStopped);
  // With poses the camera motion is compensated: the camera moved 2 m left, the drawer appears
  // 2 m to the right in the camera frame; the distance to drawer 1 must still match the edge.
  Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d moved = Eigen::Isometry3d::Identity();
  moved.translation() = Eigen::Vector3d(-2, 0, 0);
  TemplateLearner c(cabinetFrame(2.0f, 0.5f, true), selected, start, {}, unitFloors());
  frame = cabinetFrame(2.0f, 0.5f, true, false, 40, 81);
  for (auto& s : frame) s.sfv.centroid.x() += 2.0f;
  EXPECT_EQ(c.addFrame(frame, moved), TemplateLearner::Status::kSampling);
  EXPECT_EQ(c.reassociations(), 2);
}

TEST(TemplateLearner, AMissingSegmentIsWaitedForUpToMaxMissingFrames) {
  const int selected[] = {1, 2};
  LearnerParams p;
  p.max_missing_frames = 2;
  TemplateLearner learner(cabinetFrame(2.0f, 0.5f, true), selected, std::nullopt, p, unitFloors());
  std::vector<MatchCandidate> without_drawer_1 = cabinetFrame(2.0f, 0.5f, true);
  without_drawer_1.erase(without_drawer_1.begin() + 1);
  // Missing for one frame (occluded): no sample, no stop; it comes back under its track ID.
  EXPECT_EQ(learner.addFrame(without_drawer_1, std::nullopt), TemplateLearner::Status::kSampling);
  EXPECT_EQ(learner.samples(), 1);
  EXPECT_EQ(learner.currentLabels(), (std::vector<int>{1, 0}));
  learner.addFrame(cabinetFrame(2.0f, 0.5f, true), std::nullopt);
  EXPECT_EQ(learner.samples(), 2);
  EXPECT_EQ(learner.currentLabels(), (std::vector<int>{1, 2}));
  // Missing two frames in a row is still waited for; the third stops learning.
  EXPECT_EQ(learner.addFrame(without_drawer_1, std::nullopt), TemplateLearner::Status::kSampling);
  EXPECT_EQ(learner.addFrame(without_drawer_1, std::nullopt), TemplateLearner::Status::kSampling);
  EXPECT_EQ(learner.addFrame(without_drawer_1, std::nullopt), TemplateLearner::Status::kStopped);
  EXPECT_NE(learner.stopReason().find("track ID 8) was lost after 3 frame(s) (missing 3 frames"),
            std::string::npos)
      << learner.stopReason();
  EXPECT_EQ(learner.samples(), 2);
}

// With frame times the wait is also max_missing_seconds since the segment was last seen, so it
// does not shrink to 0.1 s at 30 Hz; times that do not increase fall back to counting frames.
// 32 Hz: the frame times are exact in binary, so 0.5 s is exactly 16 frames.
TEST(TemplateLearner, WithFrameTimesAMissingSegmentIsWaitedForMaxMissingSeconds) {
  const int selected[] = {1, 2};
  LearnerParams p;  // max_missing_frames 3
  p.max_missing_seconds = 0.5;
  std::vector<MatchCandidate> without_drawer_1 = cabinetFrame(2.0f, 0.5f, true);
  without_drawer_1.erase(without_drawer_1.begin() + 1);
  int frame = 0;
  auto at = [&frame] { return 100.0 + frame++ / 32.0; };
  TemplateLearner learner(cabinetFrame(2.0f, 0.5f, true), selected, std::nullopt, p, unitFloors(),
                          at());  // frame 0: seen
  // Hidden on frames 1-12 (last seen 0.375 s before frame 12): waited for, no sample.
  for (int k = 0; k < 12; ++k) {
    ASSERT_EQ(learner.addFrame(without_drawer_1, std::nullopt, at()),
              TemplateLearner::Status::kSampling)
        << frame;
  }
  EXPECT_EQ(learner.samples(), 1);
  EXPECT_EQ(learner.addFrame(cabinetFrame(2.0f, 0.5f, true), std::nullopt, at()),
            TemplateLearner::Status::kSampling);  // frame 13: back, a sample
  EXPECT_EQ(learner.samples(), 2);
  // Hidden again from frame 14: frame 29 is 16/32 = 0.5 s after frame 13, still waited for;
  // frame 30 (0.53 s) stops.
  for (int k = 14; k <= 29; ++k) {
    ASSERT_EQ(learner.addFrame(without_drawer_1, std::nullopt, at()),
              TemplateLearner::Status::kSampling)
        << frame;
  }
  EXPECT_EQ(learner.addFrame(without_drawer_1, std::nullopt, at()),
            TemplateLearner::Status::kStopped);
  EXPECT_NE(learner.stopReason().find("(missing 17 frames in a row)"), std::string::npos)
      << learner.stopReason();

  // Frame times that stand still (a source without times gives 0 to every frame): 3 frames.
  TemplateLearner frozen(cabinetFrame(2.0f, 0.5f, true), selected, std::nullopt, p, unitFloors(),
                         0.0);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(frozen.addFrame(without_drawer_1, std::nullopt, 0.0),
              TemplateLearner::Status::kSampling);
  }
  EXPECT_EQ(frozen.addFrame(without_drawer_1, std::nullopt, 0.0),
            TemplateLearner::Status::kStopped);
}

TEST(TemplateLearner, AMissingSegmentIsReFoundWhereItWasLastSeen) {
  // The camera moves 2 m left per frame; drawer 1 is hidden in frame 1 and comes back in frame 2
  // under a new track ID, 4 m to the right in the camera frame: its position is predicted from
  // the pose it was last seen in, not from the previous frame's.
  const int selected[] = {1, 2};
  LearnerParams p;
  p.max_missing_frames = 1;
  Eigen::Isometry3d pose[3];
  for (int i = 0; i < 3; ++i) {
    pose[i] = Eigen::Isometry3d::Identity();
    pose[i].translation() = Eigen::Vector3d(-2.0 * i, 0, 0);
  }
  TemplateLearner learner(cabinetFrame(2.0f, 0.5f, true), selected, pose[0], p, unitFloors());
  std::vector<MatchCandidate> hidden = cabinetFrame(2.0f, 0.5f, true);
  hidden.erase(hidden.begin() + 1);
  for (auto& s : hidden) s.sfv.centroid.x() += 2.0f;
  EXPECT_EQ(learner.addFrame(hidden, pose[1]), TemplateLearner::Status::kSampling);
  std::vector<MatchCandidate> back = cabinetFrame(2.0f, 0.5f, true, false, 7, 81);
  for (auto& s : back) s.sfv.centroid.x() += 4.0f;
  EXPECT_EQ(learner.addFrame(back, pose[2]), TemplateLearner::Status::kSampling);
  EXPECT_EQ(learner.trackIds(), (std::vector<std::int64_t>{7, 81}));
  EXPECT_EQ(learner.samples(), 2);
}

TEST(TemplateLearner, StopsWhenTheSelectionNeverBecomesConsistent) {
  const int selected[] = {1};
  LearnerParams p;
  p.max_warmup_frames = 3;
  TemplateLearner learner(cabinetFrame(2.0f, 0.5f, false), selected, std::nullopt, p, unitFloors());
  for (int i = 0; i < 2; ++i) learner.addFrame(cabinetFrame(2.0f, 0.5f, false), std::nullopt);
  EXPECT_EQ(learner.status(), TemplateLearner::Status::kWarmingUp);
  learner.addFrame(cabinetFrame(2.0f, 0.5f, false), std::nullopt);
  EXPECT_EQ(learner.status(), TemplateLearner::Status::kStopped);
  EXPECT_NE(learner.stopReason().find("within 3 frames"), std::string::npos);
}

TEST(TemplateLearner, MaxSamplesAndBadSelections) {
  const int selected[] = {3};
  LearnerParams p;
  p.max_samples = 2;
  TemplateLearner learner(cabinetFrame(2.0f, 0.5f, true), selected, std::nullopt, p, unitFloors());
  learner.addFrame(cabinetFrame(2.0f, 0.5f, true), std::nullopt);
  EXPECT_EQ(learner.status(), TemplateLearner::Status::kStopped);
  EXPECT_EQ(learner.samples(), 2);
  const int missing[] = {5};
  EXPECT_THROW(TemplateLearner(cabinetFrame(2, 0.5f, true), missing, std::nullopt), Error);
  EXPECT_THROW(TemplateLearner(cabinetFrame(2, 0.5f, true), std::span<const int>{}, std::nullopt),
               Error);
  std::vector<MatchCandidate> untracked = cabinetFrame(2, 0.5f, true);
  untracked[2].track_id = -1;
  EXPECT_THROW(TemplateLearner(untracked, selected, std::nullopt), Error);
}

// A 6x4 frame: label 1 the left half, 2 the right half (one pixel without depth).
Segmentation smallSegmentation() {
  Segmentation s;
  s.labels = cv::Mat(4, 6, CV_32S, cv::Scalar(1));
  s.labels(cv::Rect(3, 0, 3, 4)).setTo(2);
  s.labels.at<int>(0, 5) = 0;
  s.segments = {SegmentInfo{12, cv::Rect(0, 0, 3, 4), true},
                SegmentInfo{11, cv::Rect(3, 0, 3, 4), true}};
  return s;
}

TEST(Selection, PointsBoxesAndMasks) {
  const Segmentation s = smallSegmentation();
  const cv::Point both[] = {{4, 3}, {0, 0}, {1, 1}};
  EXPECT_EQ(selectAtPoints(s, both, "f"), (std::vector<int>{1, 2}));
  const cv::Point no_depth[] = {{5, 0}};
  try {
    selectAtPoints(s, no_depth, "frame 3");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), "frame 3");
    EXPECT_NE(e.reason().find("(5, 0) has no depth"), std::string::npos);
  }
  const cv::Point outside[] = {{6, 0}};
  EXPECT_THROW(selectAtPoints(s, outside, "f"), Error);

  EXPECT_EQ(selectInBox(s, cv::Rect(0, 0, 3, 4), 0.5, "f"), std::vector<int>{1});
  EXPECT_EQ(selectInBox(s, cv::Rect(2, 0, 4, 4), 0.5, "f"), std::vector<int>{2});
  EXPECT_EQ(selectInBox(s, cv::Rect(-5, -5, 50, 50), 0.5, "f"), (std::vector<int>{1, 2}));
  EXPECT_THROW(selectInBox(s, cv::Rect(10, 10, 3, 3), 0.5, "f"), Error);  // outside
  EXPECT_THROW(selectInBox(s, cv::Rect(0, 0, 1, 1), 0.5, "f"), Error);    // nothing mostly in
  EXPECT_THROW(selectInBox(s, cv::Rect(0, 0, 0, 3), 0.5, "f"), Error);    // empty

  cv::Mat mask = cv::Mat::zeros(4, 6, CV_8U);
  mask(cv::Rect(3, 0, 3, 4)).setTo(255);
  EXPECT_EQ(selectInMask(s, mask, 0.5, "m.png"), std::vector<int>{2});
  cv::Mat color;
  cv::cvtColor(mask, color, cv::COLOR_GRAY2BGR);
  EXPECT_EQ(selectInMask(s, color, 0.5, "m.png"), std::vector<int>{2});
  EXPECT_THROW(selectInMask(s, cv::Mat::zeros(5, 6, CV_8U), 0.5, "m.png"), Error);
  EXPECT_THROW(selectInMask(s, cv::Mat::zeros(4, 6, CV_8U), 0.5, "m.png"), Error);
}

}  // namespace
}  // namespace segcat
