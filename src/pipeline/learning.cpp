// Learning templates from ground-truth instance masks over whole sequences (docs/objects.md,
// "Learning from ground truth").
#include "segcat/learning.hpp"

#include "segcat/config.hpp"
#include "segcat/core.hpp"
#include "segcat/pipeline.hpp"

#include <algorithm>
#include <optional>

namespace segcat {

namespace json_detail {
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(LabelLearningParams, border_margin,
                                                min_area_fraction, min_depth_fraction,
                                                min_segment_share, max_segments, require_consistent,
                                                stop_when_leaving, restart_gap, min_samples,
                                                max_templates)
}  // namespace json_detail

void to_json(nlohmann::json& j, const LabelLearningParams& p) {
  json_detail::to_json(j, p);
}
void from_json(const nlohmann::json& j, LabelLearningParams& p) {
  json_detail::from_json(j, p);
}

namespace {

constexpr int kMaxInstanceId = 65535;

// What one frame's instance mask says about one instance of interest.
struct InstanceView {
  int pixels = 0;        // pixels of the instance (with or without depth)
  int depth_pixels = 0;  // of those, with a depth reading
  int segmented = 0;     // of those, inside a segment
  bool near_border = false;
};

// One ground-truth instance being learned.
struct InstanceState {
  int id = 0;
  int category = 0;  // index into the requested categories
  std::string name;
  std::optional<TemplateLearner> learner;
  int run = -1;             // index of the active run in the result
  int next_selection = 0;   // first frame at which a new run may start
  ObjectTemplate previous;  // the learner's statistics before the current frame
};

std::string knownCategories() {
  std::string out;
  for (int c = 1; c < synth::kCategoryCount; ++c) {
    out += (out.empty() ? "" : ", ") + std::string(synth::categoryName(c));
  }
  return out;
}

void finishRun(LearningRun& run, const ObjectTemplate& learned, int reassociations,
               std::string reason) {
  run.learned = learned;
  run.samples = learned.samples();
  run.reassociations = reassociations;
  run.stop_reason = std::move(reason);
}

}  // namespace

LabelLearningResult learnFromLabels(FrameSource& source, const InstanceMaskProvider& masks,
                                    const std::vector<synth::SceneObject>& objects,
                                    const std::vector<std::string>& categories,
                                    const Config& config, const std::string& source_name,
                                    const LearningProgress& progress) {
  const LabelLearningParams& p = config.label_learning;
  LabelLearningResult result;

  // The requested categories, as synth ids.
  std::vector<int> category_ids;
  if (categories.empty()) {
    for (const auto& o : objects) {
      if (o.category != synth::kBackground && o.category != synth::kDistractor) {
        category_ids.push_back(o.category);
      }
    }
    std::sort(category_ids.begin(), category_ids.end());
    category_ids.erase(std::unique(category_ids.begin(), category_ids.end()), category_ids.end());
  } else {
    for (const std::string& name : categories) {
      const int id = synth::categoryFromName(name);
      if (id <= synth::kBackground) {
        throw Error(source_name, "unknown category '" + name +
                                     "' (ground-truth categories: " + knownCategories() + ")");
      }
      if (std::find(category_ids.begin(), category_ids.end(), id) == category_ids.end()) {
        category_ids.push_back(id);
      }
    }
  }
  for (int id : category_ids) result.categories.push_back({synth::categoryName(id), {}, {}});

  // The instances of those categories, in instance-id order (deterministic).
  std::vector<InstanceState> instances;
  for (const auto& o : objects) {
    const auto it = std::find(category_ids.begin(), category_ids.end(), o.category);
    if (it == category_ids.end() || o.instance_id <= 0 || o.instance_id > kMaxInstanceId) continue;
    InstanceState s;
    s.id = o.instance_id;
    s.category = static_cast<int>(it - category_ids.begin());
    s.name = o.name;
    instances.push_back(std::move(s));
  }
  std::sort(instances.begin(), instances.end(),
            [](const InstanceState& a, const InstanceState& b) { return a.id < b.id; });
  std::vector<int> slot_of(kMaxInstanceId + 1, -1);
  for (int i = 0; i < static_cast<int>(instances.size()); ++i) slot_of[instances[i].id] = i;
  const int slots = static_cast<int>(instances.size());

  Pipeline pipeline(config);
  std::vector<MatchCandidate> candidates;
  std::vector<InstanceView> views(instances.size());
  std::vector<int> overlap;  // overlap[label * slots + slot]: pixels of the label in the instance
  cv::Mat instance_mask;
  RgbdFrame frame;
  int f = 0;
  for (; source.next(frame); ++f) {
    const PipelineResult& r = pipeline.process(frame);
    matchCandidates(r, candidates);
    const cv::Mat mask = masks(frame);
    if (mask.type() != CV_16U || mask.size() != frame.depth.size()) {
      throw Error(source_name, "the instance mask of frame " + std::to_string(f) +
                                   " is not a 16-bit image of the frame's size");
    }

    // One pass: each instance's extent and depth coverage, and each segment's pixels inside it.
    const cv::Mat& labels = r.segmentation.labels;
    const int label_count = r.segmentation.count();
    std::fill(views.begin(), views.end(), InstanceView{});
    overlap.assign(static_cast<std::size_t>(label_count + 1) * slots, 0);
    const int w = mask.cols, h = mask.rows, m = p.border_margin;
    for (int y = 0; y < h; ++y) {
      const std::uint16_t* inst = mask.ptr<std::uint16_t>(y);
      const float* depth = frame.depth.ptr<float>(y);
      const int* label = labels.ptr<int>(y);
      const bool edge_row = y < m || y >= h - m;
      for (int x = 0; x < w; ++x) {
        const int s = slot_of[inst[x]];
        if (s < 0) continue;
        InstanceView& v = views[s];
        ++v.pixels;
        v.depth_pixels += depth[x] > 0.0f;
        v.near_border = v.near_border || edge_row || x < m || x >= w - m;
        if (label[x] > 0 && label[x] <= label_count) {
          ++overlap[label[x] * slots + s];
          ++v.segmented;
        }
      }
    }

    for (int s = 0; s < slots; ++s) {
      InstanceState& st = instances[s];
      if (st.learner) {
        st.previous = st.learner->objectTemplate();
        const auto status = st.learner->addFrame(candidates, frame.world_from_camera);
        LearningRun& run = result.runs[st.run];
        run.last_frame = f;
        std::string leaving;
        if (status != TemplateLearner::Status::kStopped && p.stop_when_leaving) {
          const auto& current = st.learner->currentLabels();
          for (int i = 0; i < static_cast<int>(current.size()) && leaving.empty(); ++i) {
            const int l = current[i];
            if (l <= 0 || l > label_count) continue;
            const int pixels = r.segmentation.segments[l - 1].pixels;
            if (overlap[l * slots + s] <= config.learner.select_min_fraction * pixels) {
              leaving = "selected segment " + std::to_string(i) + " (track ID " +
                        std::to_string(st.learner->trackIds()[i]) +
                        ") left the ground-truth instance at frame " + std::to_string(f);
            }
          }
        }
        if (status == TemplateLearner::Status::kStopped || !leaving.empty()) {
          if (leaving.empty()) {
            finishRun(run, st.learner->objectTemplate(), st.learner->reassociations(),
                      st.learner->stopReason());
          } else {  // this frame's sample (if any) belongs to another surface: drop it
            finishRun(run, st.previous, st.learner->reassociations(), leaving);
          }
          st.learner.reset();
          st.next_selection = f + std::max(1, p.restart_gap);
        }
        continue;
      }

      // Idle: select when the instance is well in view.
      const InstanceView& v = views[s];
      if (f < st.next_selection || v.near_border || v.pixels == 0 ||
          v.pixels < p.min_area_fraction * static_cast<double>(w) * h ||
          v.depth_pixels < p.min_depth_fraction * v.pixels) {
        continue;
      }
      cv::compare(mask, cv::Scalar(st.id), instance_mask, cv::CMP_EQ);
      std::vector<int> selected;
      try {
        selected = selectInMask(r.segmentation, instance_mask, config.learner.select_min_fraction,
                                source_name);
      } catch (const Error&) {
        continue;  // no segment mostly inside the instance in this frame
      }
      bool usable = true;
      std::erase_if(selected, [&](int l) {
        return overlap[l * slots + s] < p.min_segment_share * v.segmented;
      });
      for (int l : selected) {
        const MatchCandidate& c = candidates[l - 1];
        usable = usable && c.track_id >= 0 &&
                 (!p.require_consistent || (c.consistent && !c.touches_border));
      }
      if (!usable || selected.empty() || static_cast<int>(selected.size()) > p.max_segments) {
        continue;
      }
      LearningRun run;
      run.category = result.categories[st.category].name;
      run.instance = st.id;
      run.instance_name = st.name;
      run.selection_frame = f;
      run.last_frame = f;
      run.labels = selected;
      st.run = static_cast<int>(result.runs.size());
      result.categories[st.category].runs.push_back(st.run);
      result.runs.push_back(std::move(run));
      st.learner.emplace(candidates, selected, frame.world_from_camera, config.learner,
                         config.matcher.sigma);
      if (st.learner->status() == TemplateLearner::Status::kStopped) {
        finishRun(result.runs[st.run], st.learner->objectTemplate(), st.learner->reassociations(),
                  st.learner->stopReason());
        st.learner.reset();
        st.next_selection = f + std::max(1, p.restart_gap);
      }
    }
    if (progress) progress(f);
  }
  result.frames = f;
  for (InstanceState& st : instances) {
    if (!st.learner) continue;
    finishRun(result.runs[st.run], st.learner->objectTemplate(), st.learner->reassociations(),
              "end of the sequence");
    st.learner.reset();
  }

  // Per category: the runs with enough samples, most samples first (ties: earlier selection,
  // smaller instance id), at most max_templates of them.
  for (CategoryLearning& cat : result.categories) {
    std::vector<int> order;
    for (int i : cat.runs) {
      if (result.runs[i].samples >= std::max<std::int64_t>(1, p.min_samples)) order.push_back(i);
    }
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      const LearningRun& x = result.runs[a];
      const LearningRun& y = result.runs[b];
      if (x.samples != y.samples) return x.samples > y.samples;
      if (x.selection_frame != y.selection_frame) return x.selection_frame < y.selection_frame;
      return x.instance < y.instance;
    });
    if (p.max_templates >= 0 && static_cast<int>(order.size()) > p.max_templates) {
      order.resize(static_cast<std::size_t>(p.max_templates));
    }
    for (int i : order) {
      LearningRun& run = result.runs[i];
      run.kept = true;
      ObjectTemplate t = run.learned;
      t.source = source_name + " frames " + std::to_string(run.selection_frame) + "-" +
                 std::to_string(run.last_frame) + ", ground-truth instance " +
                 std::to_string(run.instance) + (run.instance_name.empty() ? "" : " (") +
                 run.instance_name + (run.instance_name.empty() ? "" : ")");
      cat.templates.push_back(std::move(t));
    }
  }
  return result;
}

LabelLearningResult learnFromLabelFolder(FrameSource& source, const synth::GroundTruthReader& truth,
                                         const std::vector<std::string>& categories,
                                         const Config& config, const std::string& source_name,
                                         const LearningProgress& progress) {
  const auto masks = [&truth](const RgbdFrame& frame) {
    return truth.read(static_cast<std::size_t>(frame.index)).instances;
  };
  return learnFromLabels(source, masks, truth.scene().objects, categories, config, source_name,
                         progress);
}

std::vector<int> dropSmallSegments(const Segmentation& seg, const std::vector<int>& labels,
                                   const cv::Mat& inside, double min_share) {
  std::vector<int> counts(static_cast<std::size_t>(seg.count()) + 1, 0);
  int total = 0;
  for (int y = 0; y < seg.labels.rows; ++y) {
    const int* l = seg.labels.ptr<int>(y);
    const std::uint8_t* m = inside.ptr<std::uint8_t>(y);
    for (int x = 0; x < seg.labels.cols; ++x) {
      if (m[x] == 0 || l[x] <= 0 || l[x] > seg.count()) continue;
      ++counts[l[x]];
      ++total;
    }
  }
  std::vector<int> out;
  for (int l : labels) {
    if (l > 0 && l <= seg.count() && counts[l] >= min_share * total) out.push_back(l);
  }
  return out;
}

void addToStore(const LabelLearningResult& result, TemplateStore& store) {
  for (const CategoryLearning& cat : result.categories) {
    if (cat.templates.empty()) continue;
    Category& target = store.category(cat.name);
    target.templates.insert(target.templates.end(), cat.templates.begin(), cat.templates.end());
  }
}

}  // namespace segcat
