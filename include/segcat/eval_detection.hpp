// Detection quality (thesis 6.2, Table 6.3; SPEC §8): false-positive and false-negative rates per
// category with the thesis's definitions, against per-pixel ground truth (synthetic instance masks)
// or per-frame 2-D boxes (the real cabinet). docs/detection.md.
#pragma once

#include "segcat/core.hpp"
#include "segcat/io.hpp"
#include "segcat/learning.hpp"
#include "segcat/objects.hpp"
#include "segcat/pipeline.hpp"
#include "segcat/synth.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace segcat {

struct DetectionEvalParams {
  double true_min_fraction = 0.5;  // a detection is true when more than this share of its mask
                                   // lies inside one GT instance of its category ("most of")
  // "In view and range" (thesis: "in the camera's FOV and range"; our precise reading):
  int min_pixels = 400;          // px at 640×480: fewer visible GT pixels is not "in view"
  double min_depth_share = 0.5;  // share of its GT pixels with a depth reading ≤ max_range
  double max_range = 4.0;        // m: the Kinect's useful range (thesis 6.2; synth max 4.5)
};
void to_json(nlohmann::json& j, const DetectionEvalParams& p);
void from_json(const nlohmann::json& j, DetectionEvalParams& p);

// One ground-truth object of a frame.
struct TruthObject {
  int instance = 0;         // its value in the frame's instance image
  std::string category;     // category name ("door", "file_cabinet", ...)
  bool in_view = false;     // counts for the FN rate (see DetectionEvalParams)
  std::int64_t pixels = 0;  // its ground-truth pixels (mask or box; 0 = unknown: no IoU)
  cv::Rect box{};           // their bounding box (empty = unknown: no box IoU)
};

// One detection of a frame, reduced to what scoring needs: its category, mask size and how many
// of its mask pixels fall on each GT instance.
struct ScoredDetection {
  std::string category;
  std::int64_t pixels = 0;
  std::vector<std::pair<int, std::int64_t>> overlap;  // (GT instance, pixels), instance > 0
  cv::Rect box{};  // the mask's bounding box (empty = unknown: no box IoU)
};

// Counts of one category over a sequence (Table 6.3).
struct CategoryCounts {
  std::int64_t frames_with_detection = 0;        // FP denominator
  std::int64_t frames_with_false_detection = 0;  // FP numerator
  std::int64_t objects_in_view = 0;              // FN denominator: (frame, in-view object) pairs
  std::int64_t objects_missed = 0;               // FN numerator: of those, not detected
  std::int64_t true_detections = 0;
  std::int64_t false_detections = 0;
  // Of objects_in_view, those with at least one consistent, border-free segment lying mostly on
  // them (the most the Matcher could find; counted by scoreRecorded only).
  std::int64_t objects_trackable = 0;
  // Why trackable objects were missed (scoreRecorded only). Of the missed object-frames with a
  // trackable segment: those where no trackable segment passes SegmentMatch of any ST of the
  // category, with the feature whose factor 1 − A_i is lowest in the best such score counted
  // per feature; and those where a segment passed but no detection followed (edges, |O| − 1 or
  // a segment claimed by a better detection of another category).
  std::int64_t missed_trackable = 0;
  std::int64_t missed_no_segment_match = 0;
  std::array<std::int64_t, kSegmentFeatureCount> missed_limited_by{};
  std::int64_t missed_segment_matched = 0;
  // Overlap of the true detections with the GT instance they hit (when its pixels are known):
  // mask IoU |D ∩ G| / |D ∪ G| over pixels, and IoU of the mask's bounding box with G's.
  std::int64_t iou_detections = 0;  // true detections with a mask IoU
  double mask_iou_sum = 0.0;
  std::int64_t box_iou_detections = 0;  // of those, with both bounding boxes known
  double box_iou_sum = 0.0;
  double fpRate() const;       // NaN when there was no detection
  double fnRate() const;       // NaN when the category was never in view
  double meanMaskIou() const;  // NaN without iou_detections
  double meanBoxIou() const;   // NaN without box_iou_detections
  CategoryCounts& operator+=(const CategoryCounts& other);
};

// One line of a `segcat detect` frames.jsonl as `eval detection --score` reads it: the frame and
// the category of each instance of its objects/ mask (`categories[m-1]` for instance m, "" for an
// instance without a detection record).
struct DetectedFrame {
  int frame = 0;
  std::vector<std::string> categories;
};

// The instances of an objects/ mask are 16-bit values.
inline constexpr int kMaxDetectedInstance = 65535;

// Every non-blank line of `frames_jsonl`, in file order. A line that is not a JSON object with a
// "frame" >= 0 and "detections" whose "instance" is in 1..kMaxDetectedInstance and "category" a
// string is an Error(file, "line N: ..."); lines are read with LineReader's limits.
std::vector<DetectedFrame> readDetectedFrames(const std::filesystem::path& frames_jsonl);

// Accumulates Table 6.3 over frames.
//   FP rate = frames with a false detection of c / frames with any detection of c;
//   FN rate = (frame, object of c in view) pairs with no true detection on that object / such
//             pairs (with one object of c in view per frame, exactly the thesis's frame count).
// A detection is true when more than true_min_fraction of its pixels lie inside one GT instance
// of its own category; that instance is then detected, and the detection's mask and box IoU with
// it are summed when TruthObject::pixels / box (and ScoredDetection::box) are known.
class DetectionScorer {
 public:
  explicit DetectionScorer(DetectionEvalParams params = {}) : params_(params) {}
  // Returns the GT instances detected in this frame.
  std::set<int> addFrame(const std::vector<TruthObject>& truth,
                         const std::vector<ScoredDetection>& found);
  // Mask form: `objects` is the detections' instance image (CV_16U/CV_32S, 0 = none, value =
  // index into `categories` + 1 — the SPEC §7 objects/ mask with `categories[m-1]` the category of
  // instance m); `instances` the GT instance image of the same size.
  void addFrame(const std::vector<TruthObject>& truth, const cv::Mat& instances,
                const cv::Mat& objects, const std::vector<std::string>& categories);
  const std::map<std::string, CategoryCounts>& counts() const { return counts_; }
  std::int64_t frames() const { return frames_; }
  const DetectionEvalParams& params() const { return params_; }

 private:
  DetectionEvalParams params_;
  std::map<std::string, CategoryCounts> counts_;
  std::int64_t frames_ = 0;
};

// Per-detection overlap with GT instances from an objects/ mask and a GT instance image.
std::vector<ScoredDetection> overlapDetections(const cv::Mat& instances, const cv::Mat& objects,
                                               const std::vector<std::string>& categories);

// The GT objects of a synthetic frame (every non-structure object: detections on tables and
// distractors are false too) with their in-view flags: its whole 3-D bounding box (scene.json)
// projects in front of the camera and inside the image (in the FOV), its visible pixels do not
// touch the image border, ≥ min_pixels are visible and ≥ min_depth_share of them have a depth
// reading ≤ max_range in `depth` (CV_32F, m). Occlusion by other objects is not tested beyond the
// pixel count (docs/detection.md).
std::vector<TruthObject> synthTruthObjects(const cv::Mat& instances, const cv::Mat& depth,
                                           const std::vector<synth::SceneObject>& objects,
                                           const Eigen::Isometry3d& world_from_camera,
                                           const Intrinsics& intrinsics,
                                           const DetectionEvalParams& params);

// The ground truth of one frame: an instance image (CV_16U/CV_32S, 0 = none) and its objects.
struct FrameGroundTruth {
  cv::Mat instances;
  std::vector<TruthObject> objects;
};

// A 2-D box as ground truth (the real cabinet): instance image with the box as instance 1, and the
// object in view when the box does not touch the image border (and lies inside the image); its
// pixels and box are the box's part inside the image (0 and empty for an empty box).
FrameGroundTruth boxTruth(const cv::Rect& box, cv::Size image, const std::string& category);

// The per-frame 2-D boxes of tum-fr3-cabinet-cubeslam (`x1 y1 width height prob`, MATLAB 1-based
// pixels) read from the frame-number pattern `pattern` (FrameNumberPattern: one %0Nd) for frames
// 0..frames-1; a frame whose file is
// missing or empty gets an empty Rect. Error naming the file when a line is malformed.
std::vector<cv::Rect> readCubeSlamBoxes(const std::string& pattern, int frames);

// Table 6.3 as JSON: {"category": {"fp": r|null, "fn": r|null, "frames_with_detection": n, ...}}.
nlohmann::json countsToJson(const std::map<std::string, CategoryCounts>& counts);

// ---------------------------------------------------------------------------------------------
// Recorded sequences: the pipeline runs once, matching and learning are repeated on the record
// (tuning tries many σ settings on the same frames).

struct RecordedFrame {
  std::vector<MatchCandidate> candidates;  // candidates[l - 1]: label l (matchCandidates)
  // Per label l - 1: (GT instance, pixels of label l on it), instance > 0.
  std::vector<std::vector<std::pair<int, std::int64_t>>> label_overlap;
  std::vector<TruthObject> truth;
  // Per GT instance of the frame (ascending ids): pixels, with depth, in a segment, near the
  // border (within recordSequence's `border_margin`): what the learner's "well in view" needs.
  std::vector<InstanceView> views;
  cv::Size image;  // the frame's size
  std::optional<Eigen::Isometry3d> world_from_camera;
  double timestamp = 0.0;                // s: the frame's time
  std::vector<cv::Rect> label_boxes;     // per label l - 1: its bounding box (detection boxes)
  std::vector<std::uint64_t> adjacency;  // adjacentLabelPairs of the label image (the matcher's)
};

// Ground truth of a frame of the source being recorded.
using TruthFunction = std::function<FrameGroundTruth(const RgbdFrame&)>;
// Sees each frame's pipeline result while it is recorded (the selection of a learning run).
using RecordHook = std::function<void(const RgbdFrame&, const PipelineResult&)>;
// Runs `pipeline` over every frame of `source` (after reset()) and records it with its ground
// truth (TruthObject::pixels and box filled in from the instance image); `tick` is called after
// every frame, `hook` (when set) before it. `border_margin`: LabelLearningParams' (the views).
std::vector<RecordedFrame> recordSequence(FrameSource& source, Pipeline& pipeline,
                                          const TruthFunction& truth,
                                          const std::function<void()>& tick = {},
                                          int border_margin = LabelLearningParams{}.border_margin,
                                          const RecordHook& hook = {});

// Ground truth of a synthetic source rendered in memory (SynthSource::truth() of the last frame).
TruthFunction synthSourceTruth(const synth::SynthSource& source, DetectionEvalParams params);
// Ground truth of a synthetic folder written by `segcat synth` (GroundTruthReader), by frame index.
TruthFunction synthFolderTruth(const synth::GroundTruthReader& reader, DetectionEvalParams params);

// Learns every instance of `categories` that the record's ground truth names, with the one
// learner from ground truth (GroundTruthLearner, learning.hpp; the same as `learn --from-labels`)
// over frames `first` to `last` (inclusive; last < 0 = to the end). `sequence` names the record
// in the runs and templates. Every run is returned; storeFromRuns / chooseRuns pick the templates.
std::vector<LearningRun> learnFromTruth(const std::vector<RecordedFrame>& frames,
                                        const std::vector<std::string>& categories,
                                        const LabelLearningParams& params,
                                        const LearnerParams& learner, const TemplateParams& sigma,
                                        const std::string& sequence, int first = 0, int last = -1);

// ---------------------------------------------------------------------------------------------
// Learning from a selection, as `segcat learn --frame N --select-box` does, on a record with
// per-frame 2-D boxes (the real cabinet; docs/detection.md, "Real").

// Follows the segments `labels` selected on frame `selection_frame` of the record with one
// TemplateLearner (config.learner, σ config.matcher.sigma: `learn`'s learner) over the frames
// up to `last_frame` (inclusive; < 0 = the end) or until it stops. The run's `learned` is the
// template (source "SEQUENCE frames A-B"), `stop_reason` the learner's or "end of the frames".
// Throws Error when selection_frame is outside the record or `labels` are not its segments.
LearningRun learnFromSelection(const std::vector<RecordedFrame>& frames, int selection_frame,
                               std::span<const int> labels, int last_frame,
                               const std::string& category, const Config& config,
                               const std::string& sequence);

// How the selection is learned and where detection is scored.
struct SelectionEvalParams {
  int selection_frame = 0;  // frame of the selection (the user's box)
  int learn_frames = 20;    // learning may use frames 0..learn_frames-1; only later frames are
                            // scored (never a frame that learning saw)
  bool score_unlabelled = false;  // also score test frames whose ground truth is empty (no 2-D
                                  // box: the detector missed the object there, so every
                                  // detection would count as false); default: left out
};

struct SelectionEval {
  LearningRun run;              // the learning run (its template: run.learned)
  bool learned = false;         // run has ≥ 1 sample (as `learn`, which stores it then)
  int first_test = 0;           // first test frame (= learn_frames)
  int last_test = -1;           // last test frame (the record's last)
  std::vector<int> unlabelled;  // test frames left out (no ground-truth pixels)
  std::map<std::string, CategoryCounts> counts;  // Table 6.3 over the scored frames
};

// Throws Error naming `sequence` unless learning (selection_frame..learn_frames-1) and the test
// (learn_frames..frames-1) both have a frame.
void checkSelectionSplit(const SelectionEvalParams& params, int frames,
                         const std::string& sequence);

// learnFromSelection on frames 0..learn_frames-1 (from `selection_frame`), then the learned
// template alone scored (scoreRecorded with config.matcher) on the later frames.
SelectionEval evaluateSelection(const std::vector<RecordedFrame>& frames,
                                std::span<const int> labels, const std::string& category,
                                const Config& config, const SelectionEvalParams& params,
                                const DetectionEvalParams& eval, const std::string& sequence);

// Runs a Matcher with `params` over frames [first, last] of the record and scores it.
std::map<std::string, CategoryCounts> scoreRecorded(const std::vector<RecordedFrame>& frames,
                                                    const TemplateStore& store,
                                                    const MatcherParams& params,
                                                    const DetectionEvalParams& eval = {},
                                                    int first = 0, int last = -1);

}  // namespace segcat
