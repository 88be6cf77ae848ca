#include "label_fixtures.hpp"
#include "segcat/tracking_eval.hpp"

#include <gtest/gtest.h>

namespace segcat {
namespace {

cv::Mat halves(int split) {
  cv::Mat labels(100, 100, CV_32S, cv::Scalar(1));
  labels(cv::Rect(split, 0, 100 - split, 100)).setTo(2);
  return labels;
}

TEST(SegmentJaccard, IdenticalConsistentSegmentsScoreOne) {
  const cv::Mat a = halves(50);
  const auto j = segmentJaccard(a, a, {true, true});
  ASSERT_EQ(j.size(), 2u);
  EXPECT_DOUBLE_EQ(j[0], 1.0);
  EXPECT_DOUBLE_EQ(j[1], 1.0);
}

TEST(SegmentJaccard, TakesTheConsistentSegmentOverlappingMost) {
  const cv::Mat a = halves(50);
  const cv::Mat b = halves(60);  // segment 1 grew to 60 columns
  auto j = segmentJaccard(a, b, {true, true});
  EXPECT_DOUBLE_EQ(j[0], 50.0 / 60.0);
  // Segment 2 of a (columns 50..99) meets b's 1 in 10 columns and b's 2 in 40: b's 2 it is.
  EXPECT_DOUBLE_EQ(j[1], 40.0 / 50.0);
  j = segmentJaccard(a, b, {false, true});  // b's 1 not consistent: b's 2 is the one
  EXPECT_DOUBLE_EQ(j[0], 0.0);
  EXPECT_DOUBLE_EQ(j[1], 40.0 / 50.0);
  j = segmentJaccard(a, b, {false, false});
  EXPECT_DOUBLE_EQ(j[0] + j[1], 0.0);
  EXPECT_EQ(segmentJaccard(a, b, {true, true}, 5001).size(), 0u);
  EXPECT_DOUBLE_EQ(segmentJaccardOf(2, a, b, {false, true}), 0.8);
  EXPECT_THROW(segmentJaccard(a, cv::Mat(50, 50, CV_32S, cv::Scalar(1)), {true}), Error);
}

TEST(SegmentJaccard, SizePairingTakesTheLargestConsistentSegmentTouching) {
  // A 10x10 square (label 3 of a) moved 2 px right in b, on the boundary of b's big segment 1
  // (columns 0..79 less the square) and b's 2 (columns 80..99).
  cv::Mat a = halves(50);
  a(cv::Rect(75, 0, 10, 10)).setTo(3);
  cv::Mat b = halves(80);
  b(cv::Rect(77, 0, 10, 10)).setTo(3);
  // The square of a meets b's 1 in 20 px and b's 3 in 80 px.
  auto j = segmentJaccard(a, b, {true, true, true});
  ASSERT_EQ(j.size(), 3u);
  EXPECT_DOUBLE_EQ(j[2], 80.0 / 120.0);
  j = segmentJaccard(a, b, {true, true, true}, 1, JaccardPairing::largest_segment);
  EXPECT_DOUBLE_EQ(j[2], 20.0 / (100.0 + 7970.0 - 20.0));
  // Only consistent segments count: without b's 1 the largest touching one is b's 3.
  j = segmentJaccard(a, b, {false, true, true}, 1, JaccardPairing::largest_segment);
  EXPECT_DOUBLE_EQ(j[2], 80.0 / 120.0);
  EXPECT_DOUBLE_EQ(segmentJaccardOf(3, a, b, {true, true, true}, JaccardPairing::largest_segment),
                   20.0 / 8050.0);
}

TEST(ObjectSegments, PicksTheBestIouSegmentPerObject) {
  const cv::Mat labels = halves(50);
  cv::Mat objects = cv::Mat::zeros(100, 100, CV_16U);
  objects(cv::Rect(0, 0, 40, 100)).setTo(1);   // inside segment 1: IoU 0.8
  objects(cv::Rect(90, 90, 10, 10)).setTo(3);  // tiny part of segment 2: IoU 0.02
  const ObjectSegments o = objectSegments(labels, objects, 0.5);
  ASSERT_EQ(o.best_label.size(), 3u);
  EXPECT_EQ(o.best_label[0], 1);
  EXPECT_DOUBLE_EQ(o.iou[0], 0.8);
  EXPECT_EQ(o.best_label[1], 0);  // absent
  EXPECT_EQ(o.best_label[2], 0);  // below min_iou
  EXPECT_NEAR(o.iou[2], 0.02, 1e-12);
}

// A wall 3 m away seen from two camera positions 0.2 m apart.
TrackedView wallView(double camera_x, std::int64_t left_id, std::int64_t right_id) {
  TrackedView view;
  RgbdFrame frame;
  cv::Mat labels;
  // The wall's left half (x < 0 in the world) is label 1, the right half label 2.
  test::renderRectangle({-1.5 - camera_x, 0, 3}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                        3.0, 3.0, {100, 100, 100}, 1, frame, labels);
  test::renderRectangle({1.5 - camera_x, 0, 3}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                        3.0, 3.0, {100, 100, 100}, 2, frame, labels);
  view.labels = labels;
  view.depth = frame.depth;
  view.intrinsics = frame.intrinsics;
  view.ids = {left_id, right_id};
  view.consistent = {true, false};
  view.length = {3.0f, 3.0f};
  view.world_from_camera = Eigen::Isometry3d(Eigen::Translation3d(camera_x, 0, 0));
  return view;
}

TEST(WarpSurvival, FollowsThePoseAndComparesTrackIds) {
  const TrackedView a = wallView(0.0, 7, 8);
  const TrackedView b = wallView(0.2, 7, 8);
  WarpSurvival w = warpSurvival(a, b);
  EXPECT_GT(w.compared, 250000);  // most of the image overlaps
  EXPECT_GT(w.share(), 0.999);    // only pixels on the seam may round to the other half
  EXPECT_GT(w.compared_consistent, 100000);
  EXPECT_EQ(w.segments, 2);
  EXPECT_EQ(w.changed, 0);
  // The right half got a new ID: its pixels no longer survive.
  const TrackedView c = wallView(0.2, 7, 9);
  w = warpSurvival(a, c);
  EXPECT_NEAR(w.share(), static_cast<double>(w.compared_consistent) / w.compared, 0.01);
  EXPECT_GT(w.shareConsistent(), 0.999);
  EXPECT_EQ(w.changed, 1);
  EXPECT_EQ(w.changed_long, 1);
  // Without the pose the warp is wrong by 0.2 m at 3 m = 35 px: the seam region fails.
  TrackedView wrong = c;
  wrong.world_from_camera = Eigen::Isometry3d::Identity();
  EXPECT_LT(warpSurvival(a, wrong).share(), w.share());
}

}  // namespace
}  // namespace segcat
