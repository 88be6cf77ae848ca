// Learning object templates from ground-truth labels over whole sequences (thesis 5.3.1 with the
// synthetic generator's instance masks standing in for the user's clicks; docs/objects.md,
// "Learning"). One pass of the Pipeline over the sequence; every ground-truth instance of the
// requested categories gets a TemplateLearner run whenever it is well in view, and a new run after
// each stop, so one long sequence gives several templates per category.
#pragma once

#include "segcat/io.hpp"
#include "segcat/objects.hpp"
#include "segcat/synth.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace segcat {

struct Config;  // config.hpp (which includes this header for LabelLearningParams)

// The one learner from ground truth (`learn --from-labels`, `eval detection`, `make demo`): when
// an instance counts as "well in view" for a selection, which of its segments are selected, when
// a run stops, and which runs become templates.
struct LabelLearningParams {
  int border_margin = 2;  // px: the instance's pixels keep this far from every image edge
  double min_area_fraction = 0.005;  // instance pixels / image pixels (0.5 %: A4 paper at ~3 m)
  double min_depth_fraction = 0.5;   // share of the instance's pixels with a depth reading
  double min_segment_share = 0.05;   // a selected segment holds ≥ this share of the instance's
                                     // segmented pixels (drops slivers that the tracker soon
                                     // loses; also for `learn --select-box/--select-mask`)
  // m: a segment narrower than this is not selected, nor kept as an ST: a strip (a handle, a door
  // frame, a chair's back seen edge-on) is on many objects (docs/objects.md, Learning)
  double min_segment_width = 0.1;
  int max_segments = 4;             // STs per template: the largest selectable segments
  double max_area_spread = 0.5;     // a finished run's ST whose area varied by more than this
                                    // (std / mean) over the samples stood for different surfaces
                                    // (splits, merges, re-associations) and is left out of the
                                    // template, while a steadier ST remains (0 = keep every ST;
                                    // unstableSegments)
  double min_selected_share = 0.0;  // the selected segments cover ≥ this share of the instance's
                                    // segmented pixels, else wait for a later frame (0 = off: on
                                    // the demo tours 0.5 gave two-part chair templates that
                                    // matched nothing; docs/detection.md)
  bool require_consistent = true;   // select only segments already consistent and off the
                                    // border (no warm-up; the others are left out)
  bool stop_when_leaving = true;    // stop a run when a followed segment no longer lies mostly
                                    // inside its instance (re-association went astray)
  int restart_gap = 1;              // frames after a stop before the instance may be selected again
  int max_frames = 0;               // a run stops after this many frames; 0 = no limit
  std::int64_t min_samples = 5;     // a run with fewer samples gives no template
  int max_templates = 0;            // templates kept per category, one per object (its run with
                                    // most samples), most samples first; 0 = every object
};
void to_json(nlohmann::json& j, const LabelLearningParams& p);
void from_json(const nlohmann::json& j, LabelLearningParams& p);

// One TemplateLearner run on one ground-truth instance.
struct LearningRun {
  std::string category;
  std::string sequence;       // where it was learned (instance ids are per sequence)
  int instance = 0;           // ground-truth instance id
  std::string instance_name;  // scene.json's object name
  int selection_frame = 0;    // position in the stream (0-based) of the selection
  int last_frame = 0;         // last frame the run processed
  int in_view_last = 0;       // last frame of the unbroken stretch from the selection in which
                         // the instance stayed well in view (followed fully: last_frame ≥ it)
  std::vector<int> labels;   // selected segment labels in the selection frame
  std::int64_t samples = 0;  // samples gathered
  int reassociations = 0;    // lost track IDs re-found by the learner
  int dropped_segments = 0;  // unsteady STs (max_area_spread) and strips (min_segment_width) left
                             // out of `learned`
  bool strips_only = false;  // every ST narrower than min_segment_width: gives no template
  std::string stop_reason;   // why it ended ("end of the sequence" when it did not stop)
  bool kept = false;         // became one of the category's templates
  ObjectTemplate learned;    // the statistics of this run (`source` filled in)
};

struct CategoryLearning {
  std::string name;
  std::vector<ObjectTemplate> templates;  // kept runs, most samples first
  std::vector<int> runs;                  // indices into LabelLearningResult::runs
  // Frames in which at least one of its instances was idle and well in view (a selection was
  // tried there): runs empty with this > 0 means no selectable segment, not out of view.
  std::int64_t frames_well_in_view = 0;
};

struct LabelLearningResult {
  int frames = 0;
  std::vector<LearningRun> runs;             // in start order
  std::vector<CategoryLearning> categories;  // in the order requested
};

// What one frame's ground truth says about one instance.
struct InstanceView {
  int instance = 0;          // ground-truth instance id
  int pixels = 0;            // pixels of the instance (with or without depth)
  int depth_pixels = 0;      // of those, with a depth reading
  int segmented = 0;         // of those, inside a segment
  bool near_border = false;  // a pixel lies within LabelLearningParams::border_margin of an edge
};

// One frame as the learner from ground truth sees it.
struct LabelFrame {
  std::span<const MatchCandidate> candidates;  // candidates[l - 1] = label l (matchCandidates)
  // Per label l - 1: (instance, pixels of label l on it), instance > 0; only instances of
  // interest need to be listed.
  std::span<const std::vector<std::pair<int, std::int64_t>>> overlap;
  std::span<const InstanceView> views;  // the instances of interest with pixels in this frame
  cv::Size image;                       // the frame's size (for min_area_fraction)
  std::optional<Eigen::Isometry3d> world_from_camera;
  std::optional<double> timestamp;  // s: the frame's time (LearnerParams::max_missing_seconds)
};

// An instance the learner follows: its id, category and (optional) object name.
struct LearningTarget {
  int instance = 0;
  std::string category;
  std::string name;
};

// Learning from ground truth, frame by frame (the one path behind learnFromLabels and the
// detection evaluation's learnFromTruth). An idle target is selected on a frame where it is well
// in view (no pixel within border_margin of an edge, ≥ min_area_fraction of the image, ≥
// min_depth_fraction with depth): its segments with more than `select_min_fraction` of their
// pixels on it, minus slivers (min_segment_share) and strips (min_segment_width), those with a
// track ID and (require_consistent)
// consistent and off the border, the max_segments largest, when they cover min_selected_share of
// the instance's segmented pixels. A TemplateLearner follows them until it
// stops, a followed segment leaves the instance (stop_when_leaving; that frame's sample is
// dropped) or max_frames have passed; the target may be selected again restart_gap frames later.
class GroundTruthLearner {
 public:
  // `first_frame`: the stream position of the first frame added (runs report positions).
  GroundTruthLearner(std::vector<LearningTarget> targets, const std::string& sequence,
                     LabelLearningParams params, LearnerParams learner, TemplateParams sigma,
                     int first_frame = 0);
  void addFrame(const LabelFrame& frame);
  // Ends the open runs ("end of the sequence") and returns every run (templates not chosen).
  std::vector<LearningRun> finish();
  int frames() const { return frame_ - first_frame_; }
  // Frames in which target `target` (constructor order) was idle and well in view, so that a
  // selection was tried (whether or not it found selectable segments).
  int framesWellInView(std::size_t target) const { return well_in_view_[target]; }

 private:
  void select(std::size_t target, const InstanceView& view, const LabelFrame& frame);
  bool wellInView(const InstanceView& view, cv::Size image) const;

  std::vector<LearningTarget> targets_;
  std::string sequence_;
  LabelLearningParams params_;
  LearnerParams learner_params_;
  TemplateParams sigma_;
  std::vector<std::optional<TemplateLearner>> learners_;  // per target, while a run is open
  std::vector<int> run_of_;                               // per target: its open run
  std::vector<int> next_selection_;                       // per target
  std::vector<ObjectTemplate> previous_;  // per target: the statistics before the current frame
  std::vector<LearningRun> runs_;
  std::vector<int> in_view_open_;  // runs whose instance has stayed well in view since selection
  std::vector<int> well_in_view_;  // per target: frames idle and well in view (selection tried)
  int first_frame_ = 0;
  int frame_ = 0;  // stream position of the next frame
};

// How long runs followed their instance while it stayed well in view (LearningRun::in_view_last).
struct FollowSummary {
  int runs = 0;                      // runs counted
  int runs_followed = 0;             // of those, followed until the instance left view (or later)
  std::int64_t frames_in_view = 0;   // Σ frames from selection to in_view_last
  std::int64_t frames_followed = 0;  // Σ of those frames in which the run was still following
};
FollowSummary followSummary(const std::vector<LearningRun>& runs, std::span<const int> indices);

// The STs of `learned` whose area's relative spread (std / |mean|) exceeds `max_area_spread`
// (ascending indices); none when max_area_spread ≤ 0 or when every ST is that unsteady (the
// template is then kept whole).
std::vector<int> unstableSegments(const ObjectTemplate& learned, double max_area_spread);
// `learned` without the STs listed in `drop` (ascending) and without their ETs; samples and the
// other STs' statistics unchanged.
ObjectTemplate withoutSegments(const ObjectTemplate& learned, const std::vector<int>& drop);

// The runs of `category` that become templates: per object (sequence, instance) its run with
// most samples if it has ≥ min_samples and is not strips_only, ranked by samples (ties: sequence,
// earlier selection, smaller instance id), the first max_templates (0 = all). Indices into `runs`.
std::vector<int> chooseRuns(const std::vector<LearningRun>& runs, const std::string& category,
                            std::int64_t min_samples, int max_templates);
// A store of those templates for every category of `runs` (in name order).
TemplateStore storeFromRuns(const std::vector<LearningRun>& runs, std::int64_t min_samples,
                            int max_templates);

// Per frame: the CV_16U instance mask of the frame just read (same size as its depth).
using InstanceMaskProvider = std::function<cv::Mat(const RgbdFrame& frame)>;
// Called after every frame (for a progress bar).
using LearningProgress = std::function<void(int frame)>;

// Learns every instance of `categories` (synth category names; empty = every object category of
// `objects` except background and distractor) over the whole stream with GroundTruthLearner and
// the config's label_learning, learner and matcher σ. `objects` gives the category of each
// instance id. `source_name` goes into the templates' `source`. Deterministic.
// Throws Error for an unknown category name or a mask of the wrong size or type.
LabelLearningResult learnFromLabels(FrameSource& source, const InstanceMaskProvider& masks,
                                    const std::vector<synth::SceneObject>& objects,
                                    const std::vector<std::string>& categories,
                                    const Config& config, const std::string& source_name,
                                    const LearningProgress& progress = {});

// The same over a folder written by `segcat synth` (instances/, scene.json): `source` reads its
// frames, `truth` its masks (frame i ↔ RgbdFrame::index i).
LabelLearningResult learnFromLabelFolder(FrameSource& source, const synth::GroundTruthReader& truth,
                                         const std::vector<std::string>& categories,
                                         const Config& config, const std::string& source_name,
                                         const LearningProgress& progress = {});

// The labels of `labels` whose pixels inside `inside` (CV_8U, non-zero = inside) are at least
// `min_share` of all segmented pixels inside: the selection without its slivers.
std::vector<int> dropSmallSegments(const Segmentation& seg, const std::vector<int>& labels,
                                   const cv::Mat& inside, double min_share);

// The selection of `segcat learn --select-box` and `eval detection --cabinet`: selectInBox with
// config.learner.select_min_fraction, then dropSmallSegments on the (clipped) box with
// config.label_learning.min_segment_share. Throws Error naming `source` when nothing remains.
std::vector<int> selectBoxToLearn(const Segmentation& seg, const cv::Rect& box,
                                  const Config& config, const std::string& source);
// The same for `learn --select-mask`: selectInMask, then dropSmallSegments on the mask's non-zero
// pixels (a single-channel mask; callers reduce colour masks first).
std::vector<int> selectMaskToLearn(const Segmentation& seg, const cv::Mat& mask,
                                   const Config& config, const std::string& source);

// Appends each category's learned templates to the store (creating the category when new).
void addToStore(const LabelLearningResult& result, TemplateStore& store);

}  // namespace segcat
