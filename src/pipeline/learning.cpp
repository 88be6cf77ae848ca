// Learning templates from ground-truth instance masks over whole sequences (docs/objects.md,
// "Learning from ground truth").
#include "segcat/learning.hpp"

#include "segcat/config.hpp"
#include "segcat/core.hpp"
#include "segcat/pipeline.hpp"

#include <algorithm>
#include <iterator>
#include <map>
#include <optional>

namespace segcat {

namespace json_detail {
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(LabelLearningParams, border_margin,
                                                min_area_fraction, min_depth_fraction,
                                                min_segment_share, min_segment_width, max_segments,
                                                max_area_spread, min_selected_share,
                                                require_consistent, stop_when_leaving, restart_gap,
                                                max_frames, min_samples, max_templates)
}  // namespace json_detail

void to_json(nlohmann::json& j, const LabelLearningParams& p) {
  json_detail::to_json(j, p);
}
void from_json(const nlohmann::json& j, LabelLearningParams& p) {
  json_detail::from_json(j, p);
}

namespace {

constexpr int kMaxInstanceId = 65535;

std::string knownCategories() {
  std::string out;
  for (int c = 1; c < synth::kCategoryCount; ++c) {
    out += (out.empty() ? "" : ", ") + std::string(synth::categoryName(c));
  }
  return out;
}

std::int64_t overlapOf(const LabelFrame& f, int label, int instance) {
  if (label <= 0 || label > static_cast<int>(f.overlap.size())) return 0;
  for (const auto& [k, n] : f.overlap[static_cast<std::size_t>(label - 1)]) {
    if (k == instance) return n;
  }
  return 0;
}

const InstanceView* viewOf(const LabelFrame& f, int instance) {
  for (const InstanceView& v : f.views) {
    if (v.instance == instance) return &v;
  }
  return nullptr;
}

// The STs of `learned` whose mean width is below `min_width` (ascending): strips.
std::vector<int> narrowSegments(const ObjectTemplate& learned, double min_width) {
  std::vector<int> out;
  if (learned.samples() < 1) return out;
  for (int i = 0; i < learned.segmentCount(); ++i) {
    if (learned.segments[static_cast<std::size_t>(i)].mean(kWidth) < min_width) out.push_back(i);
  }
  return out;
}

void finishRun(LearningRun& run, const ObjectTemplate& learned, int reassociations,
               std::string reason, const LabelLearningParams& params) {
  // Strips (segments that narrowed after their selection: a back turning edge-on) go like unsteady
  // STs; a run of strips only gives no template.
  const std::vector<int> narrow = narrowSegments(learned, params.min_segment_width);
  const std::vector<int> unstable = unstableSegments(learned, params.max_area_spread);
  const int n = learned.segmentCount();
  run.strips_only = n > 0 && static_cast<int>(narrow.size()) == n;
  std::vector<int> drop;
  if (!run.strips_only) {
    std::set_union(narrow.begin(), narrow.end(), unstable.begin(), unstable.end(),
                   std::back_inserter(drop));
    if (static_cast<int>(drop.size()) == n) drop = narrow;  // the unsteady wide ones stay
  }
  run.learned = drop.empty() ? learned : withoutSegments(learned, drop);
  run.dropped_segments = static_cast<int>(drop.size());
  run.samples = learned.samples();
  run.reassociations = reassociations;
  run.stop_reason = std::move(reason);
  run.learned.source = run.sequence + " frames " + std::to_string(run.selection_frame) + "-" +
                       std::to_string(run.last_frame) + ", ground-truth instance " +
                       std::to_string(run.instance) + (run.instance_name.empty() ? "" : " (") +
                       run.instance_name + (run.instance_name.empty() ? "" : ")");
}

}  // namespace

std::vector<int> unstableSegments(const ObjectTemplate& learned, double max_area_spread) {
  std::vector<int> out;
  if (max_area_spread <= 0.0 || learned.samples() < 2) return out;
  for (int i = 0; i < learned.segmentCount(); ++i) {
    const SegmentTemplate& st = learned.segments[static_cast<std::size_t>(i)];
    const double mean = std::abs(st.mean(kArea));
    if (st.stddev(kArea) > max_area_spread * mean) out.push_back(i);
  }
  if (static_cast<int>(out.size()) == learned.segmentCount()) out.clear();
  return out;
}

ObjectTemplate withoutSegments(const ObjectTemplate& learned, const std::vector<int>& drop) {
  const int n = learned.segmentCount();
  std::vector<int> keep;
  for (int i = 0; i < n; ++i) {
    if (!std::binary_search(drop.begin(), drop.end(), i)) keep.push_back(i);
  }
  ObjectTemplate out;
  out.source = learned.source;
  for (int i : keep) out.segments.push_back(learned.segments[static_cast<std::size_t>(i)]);
  for (std::size_t a = 0; a < keep.size(); ++a) {
    for (std::size_t b = a + 1; b < keep.size(); ++b) {
      out.edges.push_back(learned.edge(keep[a], keep[b]));
    }
  }
  return out;
}

GroundTruthLearner::GroundTruthLearner(std::vector<LearningTarget> targets,
                                       const std::string& sequence, LabelLearningParams params,
                                       LearnerParams learner, TemplateParams sigma, int first_frame)
    : targets_(std::move(targets)),
      sequence_(sequence),
      params_(params),
      learner_params_(learner),
      sigma_(sigma),
      learners_(targets_.size()),
      run_of_(targets_.size(), -1),
      next_selection_(targets_.size(), 0),
      previous_(targets_.size()),
      well_in_view_(targets_.size(), 0),
      first_frame_(first_frame),
      frame_(first_frame) {}

void GroundTruthLearner::addFrame(const LabelFrame& frame) {
  const int f = frame_++;
  const LearnerParams& lp = learner_params_;
  std::erase_if(in_view_open_, [&](int r) {
    LearningRun& run = runs_[static_cast<std::size_t>(r)];
    const InstanceView* view = viewOf(frame, run.instance);
    if (view == nullptr || !wellInView(*view, frame.image)) return true;
    run.in_view_last = f;
    return false;
  });
  for (std::size_t t = 0; t < targets_.size(); ++t) {
    const int id = targets_[t].instance;
    if (learners_[t]) {
      TemplateLearner& learner = *learners_[t];
      previous_[t] = learner.objectTemplate();
      const auto status =
          learner.addFrame(frame.candidates, frame.world_from_camera, frame.timestamp);
      LearningRun& run = runs_[static_cast<std::size_t>(run_of_[t])];
      run.last_frame = f;
      std::string leaving;
      if (status != TemplateLearner::Status::kStopped && params_.stop_when_leaving) {
        const auto& current = learner.currentLabels();
        for (int i = 0; i < static_cast<int>(current.size()) && leaving.empty(); ++i) {
          const int l = current[i];
          if (l <= 0 || l > static_cast<int>(frame.candidates.size())) continue;
          const int pixels = frame.candidates[static_cast<std::size_t>(l - 1)].pixels;
          if (static_cast<double>(overlapOf(frame, l, id)) <= lp.select_min_fraction * pixels) {
            leaving = "selected segment " + std::to_string(i) + " (track ID " +
                      std::to_string(learner.trackIds()[i]) +
                      ") left the ground-truth instance at frame " + std::to_string(f);
          }
        }
      }
      const bool over = params_.max_frames > 0 && f - run.selection_frame + 1 >= params_.max_frames;
      if (status == TemplateLearner::Status::kStopped || !leaving.empty() || over) {
        if (!leaving.empty()) {  // this frame's sample (if any) belongs to another surface
          finishRun(run, previous_[t], learner.reassociations(), leaving, params_);
        } else {
          finishRun(run, learner.objectTemplate(), learner.reassociations(),
                    status == TemplateLearner::Status::kStopped
                        ? learner.stopReason()
                        : "reached " + std::to_string(params_.max_frames) + " frames",
                    params_);
        }
        learners_[t].reset();
        next_selection_[t] = f + std::max(1, params_.restart_gap);
      }
      continue;
    }
    if (f < next_selection_[t]) continue;
    if (const InstanceView* view = viewOf(frame, id)) select(t, *view, frame);
  }
}

bool GroundTruthLearner::wellInView(const InstanceView& v, cv::Size image) const {
  return !v.near_border && v.pixels > 0 &&
         v.depth_pixels >= params_.min_depth_fraction * v.pixels &&
         v.pixels >= params_.min_area_fraction * static_cast<double>(image.area());
}

void GroundTruthLearner::select(std::size_t t, const InstanceView& v, const LabelFrame& frame) {
  const int id = targets_[t].instance;
  if (!wellInView(v, frame.image)) return;
  ++well_in_view_[t];
  std::vector<std::pair<int, int>> picked;  // (pixels, label)
  for (const MatchCandidate& c : frame.candidates) {
    if (c.pixels <= 0) continue;
    const std::int64_t inside = overlapOf(frame, c.label, id);
    if (static_cast<double>(inside) <= learner_params_.select_min_fraction * c.pixels) continue;
    if (inside < params_.min_segment_share * v.segmented) continue;
    if (c.sfv.width < params_.min_segment_width) continue;
    if (c.track_id < 0) continue;
    if (params_.require_consistent && (!c.consistent || c.touches_border)) continue;
    picked.emplace_back(c.pixels, c.label);
  }
  if (picked.empty()) return;
  std::sort(picked.begin(), picked.end(), std::greater<>());
  if (params_.max_segments > 0 && static_cast<int>(picked.size()) > params_.max_segments) {
    picked.resize(static_cast<std::size_t>(params_.max_segments));
  }
  std::vector<int> labels;
  std::int64_t covered = 0;
  for (const auto& [pixels, label] : picked) {
    labels.push_back(label);
    covered += overlapOf(frame, label, id);
  }
  if (static_cast<double>(covered) < params_.min_selected_share * v.segmented) return;
  std::sort(labels.begin(), labels.end());

  const int f = frame_ - 1;
  LearningRun run;
  run.category = targets_[t].category;
  run.sequence = sequence_;
  run.instance = id;
  run.instance_name = targets_[t].name;
  run.selection_frame = f;
  run.last_frame = f;
  run.in_view_last = f;
  run.labels = labels;
  run_of_[t] = static_cast<int>(runs_.size());
  in_view_open_.push_back(run_of_[t]);
  runs_.push_back(std::move(run));
  learners_[t].emplace(frame.candidates, labels, frame.world_from_camera, learner_params_, sigma_,
                       frame.timestamp);
  TemplateLearner& learner = *learners_[t];
  if (learner.status() == TemplateLearner::Status::kStopped) {
    finishRun(runs_.back(), learner.objectTemplate(), learner.reassociations(),
              learner.stopReason(), params_);
    learners_[t].reset();
    next_selection_[t] = f + std::max(1, params_.restart_gap);
  }
}

std::vector<LearningRun> GroundTruthLearner::finish() {
  for (std::size_t t = 0; t < targets_.size(); ++t) {
    if (!learners_[t]) continue;
    LearningRun& run = runs_[static_cast<std::size_t>(run_of_[t])];
    finishRun(run, learners_[t]->objectTemplate(), learners_[t]->reassociations(),
              "end of the sequence", params_);
    learners_[t].reset();
  }
  in_view_open_.clear();
  return std::move(runs_);
}

FollowSummary followSummary(const std::vector<LearningRun>& runs, std::span<const int> indices) {
  FollowSummary s;
  for (int i : indices) {
    const LearningRun& run = runs[static_cast<std::size_t>(i)];
    ++s.runs;
    s.frames_in_view += run.in_view_last - run.selection_frame + 1;
    s.frames_followed += std::min(run.last_frame, run.in_view_last) - run.selection_frame + 1;
    if (run.last_frame >= run.in_view_last) ++s.runs_followed;
  }
  return s;
}

std::vector<int> chooseRuns(const std::vector<LearningRun>& runs, const std::string& category,
                            std::int64_t min_samples, int max_templates) {
  auto better = [&](int a, int b) {  // a ranks before b
    const LearningRun& x = runs[static_cast<std::size_t>(a)];
    const LearningRun& y = runs[static_cast<std::size_t>(b)];
    if (x.samples != y.samples) return x.samples > y.samples;
    if (x.sequence != y.sequence) return x.sequence < y.sequence;
    if (x.selection_frame != y.selection_frame) return x.selection_frame < y.selection_frame;
    return x.instance < y.instance;
  };
  std::map<std::pair<std::string, int>, int> best;  // per object: its best run
  for (int i = 0; i < static_cast<int>(runs.size()); ++i) {
    const LearningRun& r = runs[static_cast<std::size_t>(i)];
    if (r.category != category || r.samples < std::max<std::int64_t>(1, min_samples)) continue;
    if (r.strips_only) continue;
    const auto [it, inserted] = best.try_emplace({r.sequence, r.instance}, i);
    if (!inserted && better(i, it->second)) it->second = i;
  }
  std::vector<int> order;
  for (const auto& [object, i] : best) order.push_back(i);
  std::sort(order.begin(), order.end(), better);
  if (max_templates > 0 && static_cast<int>(order.size()) > max_templates) {
    order.resize(static_cast<std::size_t>(max_templates));
  }
  return order;
}

TemplateStore storeFromRuns(const std::vector<LearningRun>& runs, std::int64_t min_samples,
                            int max_templates) {
  std::vector<std::string> names;
  for (const LearningRun& r : runs) names.push_back(r.category);
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  TemplateStore store;
  for (const std::string& name : names) {
    const std::vector<int> kept = chooseRuns(runs, name, min_samples, max_templates);
    if (kept.empty()) continue;
    Category& c = store.category(name);
    for (int i : kept) c.templates.push_back(runs[static_cast<std::size_t>(i)].learned);
  }
  return store;
}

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
  std::vector<LearningTarget> targets;
  for (const auto& o : objects) {
    const auto it = std::find(category_ids.begin(), category_ids.end(), o.category);
    if (it == category_ids.end() || o.instance_id <= 0 || o.instance_id > kMaxInstanceId) continue;
    targets.push_back({o.instance_id, synth::categoryName(o.category), o.name});
  }
  std::sort(targets.begin(), targets.end(), [](const LearningTarget& a, const LearningTarget& b) {
    return a.instance < b.instance;
  });
  std::vector<int> slot_of(kMaxInstanceId + 1, -1);
  for (int i = 0; i < static_cast<int>(targets.size()); ++i) slot_of[targets[i].instance] = i;
  const int slots = static_cast<int>(targets.size());
  std::vector<int> ids;
  std::vector<CategoryLearning*> category_of;  // per slot
  for (const LearningTarget& t : targets) {
    ids.push_back(t.instance);
    category_of.push_back(
        &*std::find_if(result.categories.begin(), result.categories.end(),
                       [&t](const CategoryLearning& c) { return c.name == t.category; }));
  }
  std::vector<int> in_view(static_cast<std::size_t>(slots), 0);  // framesWellInView so far
  std::vector<CategoryLearning*> counted;                        // this frame
  GroundTruthLearner learner(std::move(targets), source_name, p, config.learner,
                             config.matcher.sigma);

  Pipeline pipeline(config);
  std::vector<MatchCandidate> candidates;
  std::vector<InstanceView> views(static_cast<std::size_t>(slots));
  std::vector<int> overlap;  // overlap[label * slots + slot]: pixels of the label in the instance
  std::vector<std::vector<std::pair<int, std::int64_t>>> label_overlap;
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
    for (int s = 0; s < slots; ++s) views[s] = InstanceView{ids[s]};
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
    label_overlap.resize(static_cast<std::size_t>(label_count));
    for (int l = 1; l <= label_count; ++l) {
      auto& list = label_overlap[static_cast<std::size_t>(l - 1)];
      list.clear();
      for (int s = 0; s < slots; ++s) {
        if (overlap[l * slots + s] > 0) list.emplace_back(ids[s], overlap[l * slots + s]);
      }
    }
    learner.addFrame(
        {candidates, label_overlap, views, mask.size(), frame.world_from_camera, frame.timestamp});
    counted.clear();  // a category counts a frame once, however many instances were in view
    for (int s = 0; s < slots; ++s) {
      const int n = learner.framesWellInView(static_cast<std::size_t>(s));
      if (n == in_view[s]) continue;
      in_view[s] = n;
      if (std::find(counted.begin(), counted.end(), category_of[s]) != counted.end()) continue;
      counted.push_back(category_of[s]);
      ++category_of[s]->frames_well_in_view;
    }
    if (progress) progress(f);
  }
  result.frames = f;
  result.runs = learner.finish();
  for (int i = 0; i < static_cast<int>(result.runs.size()); ++i) {
    for (CategoryLearning& cat : result.categories) {
      if (cat.name == result.runs[i].category) cat.runs.push_back(i);
    }
  }
  for (CategoryLearning& cat : result.categories) {
    for (int i : chooseRuns(result.runs, cat.name, p.min_samples, p.max_templates)) {
      result.runs[i].kept = true;
      cat.templates.push_back(result.runs[i].learned);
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

namespace {

std::vector<int> withoutSlivers(const Segmentation& seg, const std::vector<int>& labels,
                                const cv::Mat& inside, const Config& config,
                                const std::string& source) {
  std::vector<int> out =
      dropSmallSegments(seg, labels, inside, config.label_learning.min_segment_share);
  if (out.empty()) {
    throw Error(source, "every selected segment covers less than " +
                            std::to_string(config.label_learning.min_segment_share * 100) +
                            " % of the selection");
  }
  return out;
}

}  // namespace

std::vector<int> selectBoxToLearn(const Segmentation& seg, const cv::Rect& box,
                                  const Config& config, const std::string& source) {
  const std::vector<int> labels = selectInBox(seg, box, config.learner.select_min_fraction, source);
  cv::Mat inside = cv::Mat::zeros(seg.labels.size(), CV_8U);
  inside(box & cv::Rect(0, 0, inside.cols, inside.rows)).setTo(1);
  return withoutSlivers(seg, labels, inside, config, source);
}

std::vector<int> selectMaskToLearn(const Segmentation& seg, const cv::Mat& mask,
                                   const Config& config, const std::string& source) {
  const std::vector<int> labels =
      selectInMask(seg, mask, config.learner.select_min_fraction, source);
  return withoutSlivers(seg, labels, mask != 0, config, source);
}

void addToStore(const LabelLearningResult& result, TemplateStore& store) {
  for (const CategoryLearning& cat : result.categories) {
    if (cat.templates.empty()) continue;
    Category& target = store.category(cat.name);
    target.templates.insert(target.templates.end(), cat.templates.begin(), cat.templates.end());
  }
}

}  // namespace segcat
