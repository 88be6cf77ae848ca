// Object coverage (issue 14, deliverable 4): the union of the segments lying at least half inside a
// ground-truth object, IoU with the object; exact values on hand-made label images.
#include "segcat/eval_segmentation.hpp"
#include "segcat/synth.hpp"

#include <gtest/gtest.h>

namespace segcat::eval {
namespace {

// A 10 × 10 ground truth: object 2 in columns 0..3 (40 px), the rest structure (1).
cv::Mat truthWithObjectOnTheLeft() {
  cv::Mat truth(10, 10, CV_32S, cv::Scalar(1));
  truth.colRange(0, 4).setTo(2);
  return truth;
}

TEST(ObjectCoverage, OverSegmentationKeepsFullCoverage) {
  const cv::Mat truth = truthWithObjectOnTheLeft();
  cv::Mat predicted(10, 10, CV_32S, cv::Scalar(9));
  predicted(cv::Rect(0, 0, 4, 3)).setTo(1);  // the object in 3 segments: 12, 12, 16 px
  predicted(cv::Rect(0, 3, 4, 3)).setTo(2);
  predicted(cv::Rect(0, 6, 4, 4)).setTo(3);
  const auto scores = scoreObjects(predicted, truth, 2);
  ASSERT_EQ(scores.size(), 1u);
  EXPECT_EQ(scores[0].object, 2);
  EXPECT_EQ(scores[0].pixels, 40);
  EXPECT_DOUBLE_EQ(scores[0].coverage, 1.0);
  EXPECT_DOUBLE_EQ(scores[0].best_iou, 16.0 / 40.0);
}

TEST(ObjectCoverage, ASegmentLeakingAsMuchOutsideHalvesIt) {
  const cv::Mat truth = truthWithObjectOnTheLeft();
  cv::Mat predicted(10, 10, CV_32S, cv::Scalar(9));
  predicted.colRange(0, 8).setTo(4);  // the object (40 px) and 40 px of structure: half inside
  const auto scores = scoreObjects(predicted, truth, 2);
  ASSERT_EQ(scores.size(), 1u);
  EXPECT_DOUBLE_EQ(scores[0].coverage, 0.5);
  EXPECT_DOUBLE_EQ(scores[0].best_iou, 0.5);
}

TEST(ObjectCoverage, ASegmentMostlyOutsideDoesNotCount) {
  const cv::Mat truth = truthWithObjectOnTheLeft();
  cv::Mat predicted(10, 10, CV_32S, cv::Scalar(9));
  predicted.colRange(0, 9).setTo(4);  // 40 px inside, 50 outside: mostly outside
  auto scores = scoreObjects(predicted, truth, 2);
  ASSERT_EQ(scores.size(), 1u);
  EXPECT_DOUBLE_EQ(scores[0].coverage, 0.0);
  EXPECT_DOUBLE_EQ(scores[0].best_iou, 40.0 / 90.0);
  // Mixed: A 20 px inside; B 10 inside + 4 outside (counts, adds 4 false pixels); C 10 inside +
  // 11 outside (mostly outside: the object loses its 10 px). Union 34 px, 30 inside.
  predicted.setTo(9);
  predicted(cv::Rect(0, 0, 4, 5)).setTo(1);
  predicted(cv::Rect(0, 5, 2, 5)).setTo(2);  // rows 5..9 of the object: B left, C right
  predicted(cv::Rect(2, 5, 2, 5)).setTo(3);
  predicted(cv::Rect(4, 0, 1, 4)).setTo(2);  // B: 4 px outside
  predicted(cv::Rect(4, 4, 1, 6)).setTo(3);  // C: 6 px outside
  predicted(cv::Rect(5, 5, 1, 5)).setTo(3);  // C: 5 more outside
  scores = scoreObjects(predicted, truth, 2);
  ASSERT_EQ(scores.size(), 1u);
  EXPECT_DOUBLE_EQ(scores[0].coverage, 30.0 / (40.0 + 34.0 - 30.0));
  EXPECT_DOUBLE_EQ(scores[0].best_iou, 20.0 / 40.0);
}

TEST(ObjectCoverage, IgnoresPixelsWithoutGroundTruthAndAgreesWithBestIou) {
  cv::Mat truth = truthWithObjectOnTheLeft();
  truth(cv::Rect(4, 0, 1, 10)).setTo(0);  // no depth: ignored for the segments' sizes too
  truth(cv::Rect(8, 0, 2, 10)).setTo(3);  // a second object, 20 px, with no segment inside
  cv::Mat predicted(10, 10, CV_32S, cv::Scalar(0));
  predicted.colRange(0, 5).setTo(5);          // 40 px inside object 2, 10 px on ignored pixels
  predicted(cv::Rect(5, 0, 5, 10)).setTo(6);  // 30 px structure + 20 px of object 3: outside
  const auto scores = scoreObjects(predicted, truth, 2);
  ASSERT_EQ(scores.size(), 2u);
  EXPECT_DOUBLE_EQ(scores[0].coverage, 1.0);
  EXPECT_EQ(scores[1].object, 3);
  EXPECT_DOUBLE_EQ(scores[1].coverage, 0.0);
  EXPECT_DOUBLE_EQ(scores[1].best_iou, 20.0 / 50.0);
  std::vector<double> best;
  appendBestIou(predicted, truth, 2, best);
  ASSERT_EQ(best.size(), 2u);
  EXPECT_DOUBLE_EQ(best[0], scores[0].best_iou);
  EXPECT_DOUBLE_EQ(best[1], scores[1].best_iou);
}

TEST(ObjectCoverage, MeasureQualityReportsLargeSyntheticObjectsApart) {
  EXPECT_TRUE(isLargeCategory(synth::kDoor));
  EXPECT_TRUE(isLargeCategory(synth::kFileCabinet));
  EXPECT_TRUE(isLargeCategory(synth::kChair));
  EXPECT_TRUE(isLargeCategory(synth::kRefrigerator));
  EXPECT_FALSE(isLargeCategory(synth::kPaper));
  EXPECT_FALSE(isLargeCategory(synth::kBackground));
  EXPECT_FALSE(isLargeCategory(synth::kDistractor));
  LabelledFrame f;
  f.objects = truthWithObjectOnTheLeft();
  f.objects(cv::Rect(8, 0, 2, 10)).setTo(3);
  f.category = {-1, -1, synth::kDoor, synth::kPaper};  // object 2 a door, object 3 paper
  f.frame.depth = cv::Mat(10, 10, CV_32F, cv::Scalar(1.0f));
  f.frame.color = cv::Mat(10, 10, CV_8UC3, cv::Scalar(0, 0, 0));
  // The door in two segments (coverage 1, best IoU 0.5); the paper inside a segment twice its size.
  const MethodQuality q = measureQuality({f}, [](const RgbdFrame&, cv::Mat& labels) {
    labels.create(10, 10, CV_32S);
    labels.setTo(1);
    labels(cv::Rect(0, 0, 4, 5)).setTo(2);
    labels(cv::Rect(0, 5, 4, 5)).setTo(3);
    labels(cv::Rect(6, 0, 4, 10)).setTo(4);
  });
  EXPECT_EQ(q.objects.objects, 2);
  EXPECT_DOUBLE_EQ(q.objects.mean_best_iou, (0.5 + 0.5) / 2);
  EXPECT_DOUBLE_EQ(q.mean_coverage, (1.0 + 0.5) / 2);
  EXPECT_EQ(q.large.objects, 1);
  EXPECT_DOUBLE_EQ(q.large.mean_best_iou, 0.5);
  EXPECT_DOUBLE_EQ(q.large_mean_coverage, 1.0);
}

}  // namespace
}  // namespace segcat::eval
