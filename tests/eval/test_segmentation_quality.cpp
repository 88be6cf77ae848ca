// The best-IoU metric, the mOSD loader, and the segmentation quality regression on mOSD test*.
#include "segcat/eval_segmentation.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <set>

namespace segcat::eval {
namespace {

TEST(BestIou, ExactValuesOnHandMadeLabels) {
  cv::Mat truth(4, 8, CV_32S, cv::Scalar(2));  // object 2 on the left half, table (1) right
  truth.colRange(4, 8).setTo(1);
  truth.at<int>(0, 0) = 0;  // no ground truth: ignored
  cv::Mat predicted(4, 8, CV_32S, cv::Scalar(7));
  predicted.colRange(2, 8).setTo(9);  // label 7 covers half of object 2 (cols 0-1)
  std::vector<double> objects, with_table;
  appendBestIou(predicted, truth, 2, objects);
  appendBestIou(predicted, truth, 1, with_table);
  ASSERT_EQ(objects.size(), 1u);
  // Object 2: 15 px; label 7: 7 px inside it (8 minus the ignored one) -> IoU 7/15;
  // label 9: 8 px of object 2 and 16 of the table -> 8 / (15 + 24 - 8).
  EXPECT_DOUBLE_EQ(objects[0], 8.0 / 31.0 > 7.0 / 15.0 ? 8.0 / 31.0 : 7.0 / 15.0);
  ASSERT_EQ(with_table.size(), 2u);
  EXPECT_DOUBLE_EQ(with_table[0], 16.0 / 24.0);  // the table vs label 9
  const QualityScore s = summarise({1.0, 0.6, 0.2, 0.85});
  EXPECT_EQ(s.objects, 4);
  EXPECT_DOUBLE_EQ(s.mean_best_iou, (1.0 + 0.6 + 0.2 + 0.85) / 4);
  EXPECT_DOUBLE_EQ(s.share_50, 0.75);
  EXPECT_DOUBLE_EQ(s.share_80, 0.5);
}

TEST(Mosd, LoaderMapsLabelsAndFitsIntrinsics) {
  SEGCAT_SHARED_DATA(dir, "pcl-mosd-labeled/test");
  const LabelledFrame f = loadMosdCloud((dir / "test0.pcd").string());
  ASSERT_EQ(f.frame.color.size(), cv::Size(640, 480));
  ASSERT_EQ(f.objects.type(), CV_32S);
  std::set<int> ids;
  for (auto it = f.objects.begin<int>(); it != f.objects.end<int>(); ++it) ids.insert(*it);
  EXPECT_TRUE(ids.count(0));  // NaN points
  EXPECT_TRUE(ids.count(1));  // the table
  EXPECT_GE(ids.size(), 3u);  // at least one object
  for (int id : ids) EXPECT_LT(id, 30);
  // Depth 0 exactly where there is no ground truth (both come from the NaN points).
  EXPECT_EQ(cv::countNonZero((f.frame.depth > 0) != (f.objects > 0)), 0);
  EXPECT_NEAR(f.frame.intrinsics.fx, 525.0, 40.0);  // Kinect-class focal length
  EXPECT_THROW(loadMosdCloud((dir / "missing.pcd").string()), Error);
}

// Mean best IoU (objects) of the default SegmenterParams on mOSD test* (docs/segmentation.md,
// "Persistence measures"; issue 14 keeps it >= 0.50 as a guard for small objects).
constexpr double kMeasuredMeanBestIou = 0.551;

TEST(Mosd, SegmenterQualityRegression) {
  SEGCAT_SHARED_DATA(dir, "pcl-mosd-labeled/test");
  const auto test = loadMosdFolder(dir.string(), "test");
  const MethodQuality q = segmenterQuality(test, SegmenterParams{}, "segcat");
  EXPECT_EQ(q.objects.objects, 66);
  // Measured with the defaults (docs/segmentation.md): minus a small margin.
  EXPECT_GE(q.objects.mean_best_iou, kMeasuredMeanBestIou - 0.02);
}

}  // namespace
}  // namespace segcat::eval

namespace segcat::eval {
namespace {

// Both PCL comparators label a real cloud: several components, 0 exactly where there is no depth,
// and a peer reused over frames gives the same labels as a fresh one (PCL's segment() keeps stale
// labels in a reused label cloud: wrong components or a crash before the fix).
TEST(PclPeer, BothComparatorsLabelAMosdCloudAndCanBeReused) {
  SEGCAT_SHARED_DATA(dir, "pcl-mosd-labeled/test");
  const LabelledFrame f0 = loadMosdCloud((dir / "test0.pcd").string());
  const LabelledFrame f1 = loadMosdCloud((dir / "test16.pcd").string());
  for (const std::string comparator : {"euclidean", "rgb-plane"}) {
    PclOrganizedParams params;
    params.comparator = comparator;
    params.depth_dependent = false;
    params.distance_threshold = 0.005f;
    PclOrganizedSegmenter pcl(params);
    cv::Mat first, other, again;
    pcl.segment(f0.frame, first);
    pcl.segment(f1.frame, other);
    pcl.segment(f0.frame, again);
    ASSERT_EQ(first.type(), CV_32S) << comparator;
    ASSERT_EQ(first.size(), f0.frame.depth.size()) << comparator;
    EXPECT_EQ(cv::countNonZero(first != again), 0) << comparator;
    double max_label = 0;
    cv::minMaxLoc(first, nullptr, &max_label);
    EXPECT_GE(max_label, 3) << comparator;
    EXPECT_EQ(cv::countNonZero((first > 0) & (f0.frame.depth <= 0)), 0) << comparator;
  }
}

// The peer lives in a module loaded on first use; a missing one is an error naming the path
// tried. In a fresh process (the "threadsafe" death test re-runs the binary), as the module stays
// loaded once it is.
TEST(PclPeer, AMissingModuleIsAnErrorNamingItsPath) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        setenv("SEGCAT_PCL_PEER", "/nonexistent/libsegcat_pcl_peer.so", 1);
        try {
          PclOrganizedSegmenter pcl;
        } catch (const Error& e) {
          std::fprintf(stderr, "%s|%s\n", e.file().c_str(), e.reason().c_str());
          std::exit(3);
        }
        std::exit(0);
      },
      testing::ExitedWithCode(3), "/nonexistent/libsegcat_pcl_peer.so.PCL peer module not found");
}

}  // namespace
}  // namespace segcat::eval
