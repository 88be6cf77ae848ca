// Measures of temporal consistency (thesis 6.1, SPEC §8): Table 6.1's Jaccard similarity of
// segments between frames, Table 6.2's ID changes, and on moving real sequences the share of pixels
// whose track ID survives when a frame is warped into a later one with depth and poses.
#pragma once

#include "segcat/core.hpp"

#include <opencv2/core.hpp>

#include <cstdint>
#include <functional>
#include <vector>

namespace segcat {

// Which consistent segment m of frame j a segment n of frame i is compared with (Table 6.1's
// "largest consistent segment that intersects"): the one sharing most pixels with n (our reading),
// or the largest one by its own size that touches n (the literal one).
enum class JaccardPairing { most_overlap, largest_segment };

// Table 6.1 for one pair of frames: for every segment n of frame i (labels_i, CV_32S, 1..S_i) with
// at least `min_pixels` pixels, the consistent segment m of frame j (consistent_j[m - 1]) chosen by
// `pairing`, and the Jaccard index |n ∩ m| / |n ∪ m| (0 when no consistent segment of j touches
// n). Returns one value per segment considered, in label order.
std::vector<double> segmentJaccard(const cv::Mat& labels_i, const cv::Mat& labels_j,
                                   const std::vector<bool>& consistent_j, int min_pixels = 1,
                                   JaccardPairing pairing = JaccardPairing::most_overlap);

// The segment of `labels` standing for each ground-truth object of `objects` (CV_32S or CV_16U,
// 0 = none, instances 1..K): the one with the highest IoU with the object. best_label[k - 1] = 0
// when the best IoU is below `min_iou` (no segment stands for it) or the object is absent.
struct ObjectSegments {
  std::vector<int> best_label;
  std::vector<double> iou;
};
ObjectSegments objectSegments(const cv::Mat& labels, const cv::Mat& objects, double min_iou);

// Table 6.1 restricted to chosen segments of frame i (e.g. objectSegments' picks).
double segmentJaccardOf(int label_i, const cv::Mat& labels_i, const cv::Mat& labels_j,
                        const std::vector<bool>& consistent_j,
                        JaccardPairing pairing = JaccardPairing::most_overlap);

// What the tracker said about one frame, for the warping measure.
struct TrackedView {
  cv::Mat labels;                 // CV_32S segment labels 1..S, 0 = none
  std::vector<std::int64_t> ids;  // ids[l - 1]: track ID of label l
  std::vector<bool> consistent;   // consistent[l - 1]
  std::vector<float> length;      // SFV length of label l - 1, m
  cv::Mat depth;                  // CV_32F, m
  Intrinsics intrinsics;
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
};

// Pixels of `from` (with a label and depth) warped into `to`: a pixel is compared when it lands
// inside `to` on a labelled pixel whose depth agrees (|Δz| ≤ max(abs_tol, rel_tol · z): not
// occluded); it survives when both carry the same track ID.
struct WarpSurvival {
  std::int64_t compared = 0, same = 0;                        // all segments
  std::int64_t compared_consistent = 0, same_consistent = 0;  // pixels of consistent segments
  std::int64_t compared_long = 0, same_long = 0;              // of segments longer than long_m
  // Segments of `from` with ≥ min_pixels compared pixels whose majority ID in `to` differs.
  int segments = 0, changed = 0, segments_long = 0, changed_long = 0;
  WarpSurvival& operator+=(const WarpSurvival& o) {
    compared += o.compared;
    same += o.same;
    compared_consistent += o.compared_consistent;
    same_consistent += o.same_consistent;
    compared_long += o.compared_long;
    same_long += o.same_long;
    segments += o.segments;
    changed += o.changed;
    segments_long += o.segments_long;
    changed_long += o.changed_long;
    return *this;
  }
  double share() const { return compared ? static_cast<double>(same) / compared : 0.0; }
  double shareConsistent() const {
    return compared_consistent ? static_cast<double>(same_consistent) / compared_consistent : 0.0;
  }
  double shareLong() const {
    return compared_long ? static_cast<double>(same_long) / compared_long : 0.0;
  }
  // Share of the segments (≥ min_pixels compared) whose majority ID changed; same, longer ones.
  double changeRate() const { return segments ? static_cast<double>(changed) / segments : 0.0; }
  double changeRateLong() const {
    return segments_long ? static_cast<double>(changed_long) / segments_long : 0.0;
  }
};
// The warp under warpSurvival: every pixel of `from` with a label 1..from.ids.size() and depth,
// moved by the two views' poses into `to`, that lands inside `to` on a label 1..to.ids.size() whose
// depth agrees (|Δz| ≤ max(abs_tol, rel_tol · z)); fn(label in from, label in to) per such pixel,
// in raster order of `from`. Error when labels and depth differ in size or type.
void forEachWarpedPixel(const TrackedView& from, const TrackedView& to, double abs_tol,
                        double rel_tol, const std::function<void(int a, int b)>& fn);
WarpSurvival warpSurvival(const TrackedView& from, const TrackedView& to, double long_m = 0.3,
                          int min_pixels = 100, double abs_tol = 0.05, double rel_tol = 0.03);

}  // namespace segcat
