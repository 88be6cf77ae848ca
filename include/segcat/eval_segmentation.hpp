// Segmentation quality (SPEC §8): labelled mOSD clouds, the best-IoU metric, and the peers we
// compare against (OpenCV ximgproc GraphSegmentation, PCL OrganizedConnectedComponentSegmentation).
#pragma once

#include "segcat/core.hpp"
#include "segcat/io.hpp"
#include "segcat/segmentation.hpp"
#include "segcat/tracking_eval.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace segcat::eval {

// One labelled organized cloud as an RGB-D frame plus its ground truth.
struct LabelledFrame {
  RgbdFrame frame;  // colour from rgba, depth = z (NaN -> 0), intrinsics fitted to x/z, y/z
  cv::Mat objects;  // CV_32S ground-truth object per pixel: 0 none, 1 table, 2.. objects
  // category[id]: the synth::Category of object `id` of `objects` (synthetic frames; -1 for 0 and
  // 1); empty for mOSD (no categories).
  std::vector<int> category;
};

// The categories this project recognises as large objects (door, file_cabinet, chair,
// refrigerator; synth::Category ids 1–4).
bool isLargeCategory(int category);

// Reads one mOSD PCD (FIELDS label x y z rgba, organized). Label mapping of its SOURCE.md:
// 0 -> 0 (NaN), 1–9 -> 1 (table parts), else label / 10 (20–29 -> 2 = object 1, ...).
// Throws Error naming the file when it cannot be read, is unorganized or lacks a label field.
LabelledFrame loadMosdCloud(const std::string& path);

// Every `prefix`*.pcd in `dir`, sorted by the number after the prefix (learn0, learn17, ...).
std::vector<LabelledFrame> loadMosdFolder(const std::string& dir, const std::string& prefix);

// Every `step`-th frame of a `segcat synth` folder with its instance masks as ground truth: 0 no
// depth, 1 structure (walls, floor, ceiling) and objects with fewer than `min_pixels` pixels with
// depth, 2.. the other instances. Error naming the folder when it cannot be read.
std::vector<LabelledFrame> loadSynthFolder(const std::string& dir, int step, int min_pixels);

// For every ground-truth object of `truth` (ids >= first_object; 2 skips the table), the best IoU
// of one predicted segment of `predicted` (CV_32S, 0 = unlabelled), appended to `best_iou`. Only
// pixels with a ground-truth label (= valid depth) count, for us and the peers alike.
void appendBestIou(const cv::Mat& predicted, const cv::Mat& truth, int first_object,
                   std::vector<double>& best_iou);

// One ground-truth object of a frame, scored against a predicted labelling.
struct ObjectScore {
  int object = 0;         // id in the ground truth
  int pixels = 0;         // its pixels with a ground-truth label
  double best_iou = 0.0;  // IoU of the best single predicted segment
  // IoU with the object of the union of the predicted segments that have at least half of their
  // pixels (with a ground-truth label) inside it: over-segmentation keeps it at 1, a segment
  // leaking out (still mostly inside) adds false pixels, one mostly outside loses its overlap.
  double coverage = 0.0;
};
// Every ground-truth object of `truth` with id >= first_object, in id order (same pixel rules as
// appendBestIou, which is its best_iou column).
std::vector<ObjectScore> scoreObjects(const cv::Mat& predicted, const cv::Mat& truth,
                                      int first_object);

// Mean best IoU and the shares of objects at IoU >= 0.5 and >= 0.8.
struct QualityScore {
  int objects = 0;
  double mean_best_iou = 0.0;
  double share_50 = 0.0;
  double share_80 = 0.0;
};
QualityScore summarise(const std::vector<double>& best_iou);

// OpenCV cv::ximgproc::segmentation::GraphSegmentation (Felzenszwalb & Huttenlocher on the colour
// image, optionally with depth as a 4th channel).
struct OpencvGraphParams {
  double sigma = 0.5;      // Gaussian pre-smoothing, px (OpenCV default)
  float k = 300.0f;        // F&H scale constant (OpenCV default)
  int min_size = 100;      // minimum component size, px (OpenCV default)
  double depth_scale = 0;  // 0 = RGB only; else 4th channel = depth (m) × this (units per metre)
};
// Labels (CV_32S, 1-based; 0 where the frame has no depth) of the OpenCV segmentation.
void opencvGraphSegment(const RgbdFrame& frame, const OpencvGraphParams& params, cv::Mat& labels);

// PCL pcl::OrganizedConnectedComponentSegmentation on the back-projected organized cloud.
struct PclOrganizedParams {
  // "euclidean": EuclideanClusterComparator (3-D distance between neighbours);
  // "rgb-plane": RGBPlaneCoefficientComparator on integral-image normals (plane + colour).
  std::string comparator = "euclidean";
  float distance_threshold = 0.01f;  // m (euclidean: per z² when depth_dependent; plane: offset)
  bool depth_dependent = true;       // euclidean: threshold × z²
  float angular_threshold = 0.05f;   // rgb-plane: normal angle, rad
  float color_threshold = 30.0f;     // rgb-plane: RGB Euclidean distance, 0..255 units
  int min_size = 30;                 // components smaller than this stay unlabelled (0), px
};
class PclOrganizedSegmenter {
 public:
  explicit PclOrganizedSegmenter(PclOrganizedParams params = {});
  ~PclOrganizedSegmenter();
  PclOrganizedSegmenter(const PclOrganizedSegmenter&) = delete;
  PclOrganizedSegmenter& operator=(const PclOrganizedSegmenter&) = delete;
  // Labels (CV_32S, 1-based, 0 = no depth or below min_size). Throws Error when built without PCL.
  void segment(const RgbdFrame& frame, cv::Mat& labels);
  // Wall time of the last call spent in building the cloud (and normals), and in PCL's
  // segmentation.
  double lastPrepareMs() const { return prepare_ms_; }
  double lastSegmentMs() const { return segment_ms_; }

 private:
  struct Impl;
  PclOrganizedParams params_;
  std::unique_ptr<Impl> impl_;
  double prepare_ms_ = 0.0;
  double segment_ms_ = 0.0;
};

void to_json(nlohmann::json& j, const OpencvGraphParams& p);
void from_json(const nlohmann::json& j, OpencvGraphParams& p);
void to_json(nlohmann::json& j, const PclOrganizedParams& p);
void from_json(const nlohmann::json& j, PclOrganizedParams& p);

// One method's result on a set of labelled frames.
struct MethodQuality {
  std::string method;          // e.g. "segcat (thesis rule)", "OpenCV GraphSegmentation RGB"
  std::string params;          // the parameters used, as compact JSON
  QualityScore objects;        // ground-truth objects without the table
  QualityScore with_table;     // the table counted as one more object
  double mean_coverage = 0.0;  // mean ObjectScore::coverage over `objects`
  // Objects of a large category (isLargeCategory; synthetic frames only, else 0 objects).
  QualityScore large;
  double large_mean_coverage = 0.0;  // mean coverage over the large objects
  double median_ms = 0.0;            // median wall time per frame of the method
};

// The quality of a labelling function over `frames`: fn(frame, labels) fills CV_32S labels.
template <class Fn>
MethodQuality measureQuality(const std::vector<LabelledFrame>& frames, Fn fn);

// A method to tune: a name, candidate parameter sets (as JSON) and how to label with one of them.
struct TuningResult {
  nlohmann::json best;      // the candidate with the highest mean best IoU (objects) on `frames`
  double best_score = 0.0;  // that mean best IoU
  int candidates = 0;       // how many were tried
};

// Grid search of SegmenterParams on `frames` (objects' mean best IoU): both rules, T, k, A, and
// the depth-adaptive threshold. `rule` = "" tries both, else only that one.
TuningResult tuneSegmenter(const std::vector<LabelledFrame>& frames, const std::string& rule,
                           const SegmenterParams& base = {});
TuningResult tuneOpencvGraph(const std::vector<LabelledFrame>& frames, bool with_depth);
TuningResult tunePclOrganized(const std::vector<LabelledFrame>& frames,
                              const std::string& comparator);

// Our segmenter's quality with `params` on `frames`.
MethodQuality segmenterQuality(const std::vector<LabelledFrame>& frames,
                               const SegmenterParams& params, const std::string& method);

// ---------------------------------------------------------------------------------------------
// Depth-hole stress input and segment repeatability (issue 14, deliverable 4)

// The frame with its depth blanked (0 = no reading) on every row and every column whose index is a
// multiple of `every` (0, N, 2N, ...): one-pixel lines without depth, as depth registered from a
// lower-resolution sensor leaves them. Colour, intrinsics and pose are shared with `frame`, the
// depth is a copy. Error when `every` < 2.
RgbdFrame withDepthHoles(const RgbdFrame& frame, int every);

// The ideal association ("oracle tracker"): each segment of a frame takes the ID that the pixels of
// the previous frame, warped into it with depth and poses (forEachWarpedPixel), mostly carry.
// Segments are visited largest first (ties: lower label); an ID already taken in this frame, or no
// warped pixel at all, gives a new ID. The first frame gets new IDs 1..S.
class OracleTracker {
 public:
  explicit OracleTracker(double abs_tol = 0.05, double rel_tol = 0.03);
  // Sets view.ids (one per label 1..S of view.labels, CV_32S) and keeps the view (not copied:
  // the caller must not write into its labels or depth afterwards).
  void track(TrackedView& view);
  // Forgets the previous frame: the next one gets new IDs.
  void reset();

 private:
  double abs_tol_, rel_tol_;
  TrackedView previous_;
  bool has_previous_ = false;
  std::int64_t next_id_ = 1;
};

struct RepeatabilityParams {
  std::vector<int> offsets = {1, 10, 30};  // warp frame t into t+k (positive)
  double abs_tol = 0.05;                   // depth agreement of a warped pixel, m (eval tracking's)
  double rel_tol = 0.03;                   // the same, relative to the depth
  int holes = 0;  // also segment every frame with withDepthHoles(every = holes); 0 = no
};

// The pose-warped ID agreement of `eval tracking`, with the oracle tracker's IDs.
struct RepeatabilityResult {
  int frames = 0;                    // frames added
  double segments_per_frame = 0.0;   // mean segment count (labels 1..S)
  std::map<int, WarpSurvival> warp;  // per offset, summed over every frame pair (t, t+k)
};

// Feeds one sequence's segmentations, frame by frame, to the oracle tracker and the warp.
class RepeatabilityMeter {
 public:
  explicit RepeatabilityMeter(RepeatabilityParams params = {});
  // The next frame and its labels (CV_32S 1..S, 0 = none; copied). Error naming the frame when it
  // has no pose.
  void add(const RgbdFrame& frame, const cv::Mat& labels);
  const RepeatabilityResult& result() const { return result_; }

 private:
  RepeatabilityParams params_;
  OracleTracker oracle_;
  std::deque<TrackedView> views_;  // the last max(offsets) frames
  RepeatabilityResult result_;
  double segment_sum_ = 0.0;
};

struct RepeatabilityReport {
  RepeatabilityResult original;  // the frames as read
  RepeatabilityResult holes;     // the same frames with depth holes (params.holes > 0), else empty
};
// Segments every frame of `source` with `segmenter` and measures its repeatability (and with
// params.holes the same on the holed frames). `tick` is called after each frame. Error naming the
// source when a frame has no pose or there are no frames.
RepeatabilityReport measureRepeatability(FrameSource& source, const SegmenterParams& segmenter,
                                         const RepeatabilityParams& params,
                                         const std::function<void()>& tick = {});

}  // namespace segcat::eval

// Template definition (header, so any labelling callable works).
template <class Fn>
segcat::eval::MethodQuality segcat::eval::measureQuality(const std::vector<LabelledFrame>& frames,
                                                         Fn fn) {
  MethodQuality result;
  std::vector<double> objects, with_table, large, ms;
  double coverage = 0.0, large_coverage = 0.0;
  cv::Mat labels;
  for (const LabelledFrame& f : frames) {
    const auto start = std::chrono::steady_clock::now();
    fn(f.frame, labels);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                     .count());
    for (const ObjectScore& o : scoreObjects(labels, f.objects, 2)) {
      objects.push_back(o.best_iou);
      coverage += o.coverage;
      const std::size_t id = static_cast<std::size_t>(o.object);
      if (id < f.category.size() && isLargeCategory(f.category[id])) {
        large.push_back(o.best_iou);
        large_coverage += o.coverage;
      }
    }
    appendBestIou(labels, f.objects, 1, with_table);
  }
  result.objects = summarise(objects);
  result.with_table = summarise(with_table);
  result.large = summarise(large);
  if (!objects.empty()) result.mean_coverage = coverage / static_cast<double>(objects.size());
  if (!large.empty())
    result.large_mean_coverage = large_coverage / static_cast<double>(large.size());
  if (!ms.empty()) {
    std::nth_element(ms.begin(), ms.begin() + ms.size() / 2, ms.end());
    result.median_ms = ms[ms.size() / 2];
  }
  return result;
}
