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
#include <string>
#include <vector>

namespace segcat {

struct Config;  // config.hpp (which includes this header for LabelLearningParams)

// When an instance counts as "well in view" for a selection, which of its segments are selected,
// and which runs become templates.
struct LabelLearningParams {
  int border_margin = 2;  // px: the instance's pixels keep this far from every image edge
  double min_area_fraction = 0.005;  // instance pixels / image pixels (0.5 %: A4 paper at ~3 m)
  double min_depth_fraction = 0.5;   // share of the instance's pixels with a depth reading
  double min_segment_share = 0.05;   // a selected segment holds ≥ this share of the selection's
                                     // segmented pixels (drops slivers that the tracker soon
                                     // loses; also for `learn --select-box/--select-mask`)
  int max_segments = 8;              // a selection of more segments is not used (fragmented view)
  bool require_consistent = true;    // select only when every chosen segment is already consistent
                                     // and off the border (no warm-up; our choice)
  bool stop_when_leaving = true;     // stop a run when a followed segment no longer lies mostly
                                     // inside its instance (re-association went astray)
  int restart_gap = 1;            // frames after a stop before the instance may be selected again
  std::int64_t min_samples = 10;  // a run with fewer samples gives no template (our choice)
  int max_templates = 3;          // templates kept per category: the ones with most samples
                                  // (several per category as the thesis's four chairs; tuned
                                  // by the detection evaluation, docs/detection.md)
};
void to_json(nlohmann::json& j, const LabelLearningParams& p);
void from_json(const nlohmann::json& j, LabelLearningParams& p);

// One TemplateLearner run on one ground-truth instance.
struct LearningRun {
  std::string category;
  int instance = 0;           // ground-truth instance id
  std::string instance_name;  // scene.json's object name
  int selection_frame = 0;    // position in the stream (0-based) of the selection
  int last_frame = 0;         // last frame the run processed
  std::vector<int> labels;    // selected segment labels in the selection frame
  std::int64_t samples = 0;   // samples gathered
  int reassociations = 0;     // lost track IDs re-found by the learner
  std::string stop_reason;    // why it ended ("end of the sequence" when it did not stop)
  bool kept = false;          // became one of the category's templates
  ObjectTemplate learned;     // the statistics of this run
};

struct CategoryLearning {
  std::string name;
  std::vector<ObjectTemplate> templates;  // kept runs, most samples first
  std::vector<int> runs;                  // indices into LabelLearningResult::runs
};

struct LabelLearningResult {
  int frames = 0;
  std::vector<LearningRun> runs;             // in start order
  std::vector<CategoryLearning> categories;  // in the order requested
};

// Per frame: the CV_16U instance mask of the frame just read (same size as its depth).
using InstanceMaskProvider = std::function<cv::Mat(const RgbdFrame& frame)>;
// Called after every frame (for a progress bar).
using LearningProgress = std::function<void(int frame)>;

// Learns every instance of `categories` (synth category names; empty = every object category of
// `objects` except background and distractor) over the whole stream. `objects` gives the
// category of each instance id. `source_name` goes into the templates' `source`. Deterministic.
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

// Appends each category's learned templates to the store (creating the category when new).
void addToStore(const LabelLearningResult& result, TemplateStore& store);

}  // namespace segcat
