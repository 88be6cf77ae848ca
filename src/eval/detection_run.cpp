// Recording a sequence once, learning templates from its ground truth and scoring a Matcher on it
// (thesis 6.2). docs/detection.md.
#include "segcat/eval_detection.hpp"

#include "segcat/config.hpp"

#include <algorithm>
#include <map>
#include <set>

namespace segcat {

std::vector<RecordedFrame> recordSequence(FrameSource& source, Pipeline& pipeline,
                                          const TruthFunction& truth,
                                          const std::function<void()>& tick, int border_margin,
                                          const RecordHook& hook) {
  pipeline.reset();
  std::vector<RecordedFrame> out;
  RgbdFrame frame;
  cv::Mat gt;
  while (source.next(frame)) {
    const PipelineResult& r = pipeline.process(frame);
    if (hook) hook(frame, r);
    RecordedFrame rec;
    matchCandidates(r, rec.candidates);
    rec.world_from_camera = frame.world_from_camera;
    rec.timestamp = frame.timestamp;
    FrameGroundTruth t = truth(frame);
    rec.truth = std::move(t.objects);
    const cv::Mat& labels = r.segmentation.labels;
    adjacentLabelPairs(labels, rec.adjacency);
    if (t.instances.size() != labels.size())
      throw Error(source.name(), "ground truth of frame " + std::to_string(frame.index) +
                                     " differs in size from the frame");
    t.instances.convertTo(gt, CV_32S);
    std::vector<std::map<int, std::int64_t>> overlap(rec.candidates.size());
    std::map<int, InstanceView> views;
    std::map<int, cv::Rect> instance_boxes;
    const int w = labels.cols, h = labels.rows, m = border_margin;
    for (int y = 0; y < h; ++y) {
      const int* l = labels.ptr<int>(y);
      const int* g = gt.ptr<int>(y);
      const float* depth = frame.depth.ptr<float>(y);
      const bool edge_row = y < m || y >= h - m;
      for (int x = 0; x < w; ++x) {
        if (g[x] <= 0) continue;
        cv::Rect& b = instance_boxes[g[x]];
        b = b.empty() ? cv::Rect(x, y, 1, 1) : (b | cv::Rect(x, y, 1, 1));
        InstanceView& v = views[g[x]];
        ++v.pixels;
        v.depth_pixels += depth[x] > 0.0f;
        v.near_border = v.near_border || edge_row || x < m || x >= w - m;
        if (l[x] > 0) {
          ++overlap[static_cast<std::size_t>(l[x] - 1)][g[x]];
          ++v.segmented;
        }
      }
    }
    for (auto& [instance, v] : views) {
      v.instance = instance;
      rec.views.push_back(v);
    }
    for (TruthObject& object : rec.truth) {
      const auto view = views.find(object.instance);
      if (view == views.end()) continue;
      object.pixels = view->second.pixels;
      object.box = instance_boxes[object.instance];
    }
    rec.label_boxes.reserve(r.segmentation.segments.size());
    for (const SegmentInfo& info : r.segmentation.segments) rec.label_boxes.push_back(info.bbox);
    rec.image = labels.size();
    rec.label_overlap.resize(overlap.size());
    for (std::size_t i = 0; i < overlap.size(); ++i)
      rec.label_overlap[i].assign(overlap[i].begin(), overlap[i].end());
    out.push_back(std::move(rec));
    if (tick) tick();
  }
  return out;
}

TruthFunction synthSourceTruth(const synth::SynthSource& source, DetectionEvalParams params) {
  return [&source, params](const RgbdFrame& frame) {
    FrameGroundTruth t;
    t.instances = source.truth().instances;
    t.objects = synthTruthObjects(t.instances, frame.depth, source.scene().objects,
                                  frame.world_from_camera.value_or(Eigen::Isometry3d::Identity()),
                                  frame.intrinsics, params);
    return t;
  };
}

TruthFunction synthFolderTruth(const synth::GroundTruthReader& reader, DetectionEvalParams params) {
  return [&reader, params](const RgbdFrame& frame) {
    const synth::SynthGroundTruth g = reader.read(static_cast<std::size_t>(frame.index));
    FrameGroundTruth t;
    t.instances = g.instances;
    t.objects = synthTruthObjects(g.instances, frame.depth, g.objects, g.world_from_camera,
                                  frame.intrinsics, params);
    return t;
  };
}

namespace {

// Pixels of label l - 1 on GT instance `instance`.
std::int64_t overlapOf(const RecordedFrame& f, std::size_t index, int instance) {
  for (const auto& [k, n] : f.label_overlap[index]) {
    if (k == instance) return n;
  }
  return 0;
}

}  // namespace

std::vector<LearningRun> learnFromTruth(const std::vector<RecordedFrame>& frames,
                                        const std::vector<std::string>& categories,
                                        const LabelLearningParams& params,
                                        const LearnerParams& learner, const TemplateParams& sigma,
                                        const std::string& sequence, int first, int last) {
  const int end = last < 0 ? static_cast<int>(frames.size()) - 1
                           : std::min(last, static_cast<int>(frames.size()) - 1);
  // The targets: every GT object of the categories seen in the frames used, by ascending id.
  std::map<int, std::string> category_of;
  for (int fi = std::max(first, 0); fi <= end; ++fi) {
    for (const TruthObject& t : frames[static_cast<std::size_t>(fi)].truth) {
      if (std::find(categories.begin(), categories.end(), t.category) != categories.end())
        category_of.emplace(t.instance, t.category);
    }
  }
  std::vector<LearningTarget> targets;
  for (const auto& [instance, category] : category_of) targets.push_back({instance, category, {}});
  GroundTruthLearner gt(std::move(targets), sequence, params, learner, sigma, std::max(first, 0));
  for (int fi = std::max(first, 0); fi <= end; ++fi) {
    const RecordedFrame& f = frames[static_cast<std::size_t>(fi)];
    gt.addFrame(
        {f.candidates, f.label_overlap, f.views, f.image, f.world_from_camera, f.timestamp});
  }
  return gt.finish();
}

LearningRun learnFromSelection(const std::vector<RecordedFrame>& frames, int selection_frame,
                               std::span<const int> labels, int last_frame,
                               const std::string& category, const Config& config,
                               const std::string& sequence) {
  const int n = static_cast<int>(frames.size());
  if (selection_frame < 0 || selection_frame >= n)
    throw Error(sequence, "selection frame " + std::to_string(selection_frame) +
                              " is outside the record (" + std::to_string(n) + " frame(s))");
  const int end = last_frame < 0 ? n - 1 : std::min(last_frame, n - 1);
  const RecordedFrame& first = frames[static_cast<std::size_t>(selection_frame)];
  TemplateLearner learner(first.candidates, labels, first.world_from_camera, config.learner,
                          config.matcher.sigma, first.timestamp);
  LearningRun run;
  run.category = category;
  run.sequence = sequence;
  run.selection_frame = selection_frame;
  run.last_frame = selection_frame;
  run.labels.assign(labels.begin(), labels.end());
  for (int fi = selection_frame + 1;
       fi <= end && learner.status() != TemplateLearner::Status::kStopped; ++fi) {
    const RecordedFrame& f = frames[static_cast<std::size_t>(fi)];
    learner.addFrame(f.candidates, f.world_from_camera, f.timestamp);
    run.last_frame = fi;
  }
  run.stop_reason = learner.status() == TemplateLearner::Status::kStopped
                        ? learner.stopReason()
                        : std::string("end of the frames");
  run.in_view_last = run.last_frame;
  run.samples = learner.samples();
  run.reassociations = learner.reassociations();
  run.dropped_segments = learner.dropped();
  run.learned = learner.objectTemplate();
  run.learned.source = sequence + " frames " + std::to_string(selection_frame) + "-" +
                       std::to_string(run.last_frame);
  return run;
}

void checkSelectionSplit(const SelectionEvalParams& params, int frames,
                         const std::string& sequence) {
  if (params.selection_frame < 0 || params.learn_frames <= params.selection_frame ||
      params.learn_frames >= frames)
    throw Error(sequence, "learning on frames " + std::to_string(params.selection_frame) + "-" +
                              std::to_string(params.learn_frames - 1) +
                              " leaves no frame to learn from or none to test on (" +
                              std::to_string(frames) + " frame(s))");
}

SelectionEval evaluateSelection(const std::vector<RecordedFrame>& frames,
                                std::span<const int> labels, const std::string& category,
                                const Config& config, const SelectionEvalParams& params,
                                const DetectionEvalParams& eval, const std::string& sequence) {
  const int n = static_cast<int>(frames.size());
  checkSelectionSplit(params, n, sequence);
  SelectionEval out;
  out.run = learnFromSelection(frames, params.selection_frame, labels, params.learn_frames - 1,
                               category, config, sequence);
  out.learned = out.run.samples > 0;
  out.first_test = params.learn_frames;
  out.last_test = n - 1;
  if (!out.learned) return out;
  TemplateStore store;
  store.category(category).templates.push_back(out.run.learned);
  std::vector<RecordedFrame> test;  // the scored frames (copies; a record is short)
  for (int fi = out.first_test; fi <= out.last_test; ++fi) {
    const RecordedFrame& f = frames[static_cast<std::size_t>(fi)];
    const bool labelled = std::any_of(f.truth.begin(), f.truth.end(),
                                      [](const TruthObject& t) { return t.pixels > 0; });
    if (!labelled && !params.score_unlabelled) {
      out.unlabelled.push_back(fi);
      continue;
    }
    test.push_back(f);
  }
  out.counts = scoreRecorded(test, store, config.matcher, eval);
  return out;
}

std::map<std::string, CategoryCounts> scoreRecorded(const std::vector<RecordedFrame>& frames,
                                                    const TemplateStore& store,
                                                    const MatcherParams& params,
                                                    const DetectionEvalParams& eval, int first,
                                                    int last) {
  Matcher matcher(store, params);
  DetectionScorer scorer(eval);
  std::vector<ScoredDetection> scored;
  std::map<int, std::int64_t> overlap;
  std::map<std::string, CategoryCounts> trackable;  // only the trackable and missed_* fields
  const int end = last < 0 ? static_cast<int>(frames.size()) - 1
                           : std::min(last, static_cast<int>(frames.size()) - 1);
  for (int fi = std::max(first, 0); fi <= end; ++fi) {
    const RecordedFrame& f = frames[static_cast<std::size_t>(fi)];
    scored.clear();
    for (const Detection& d : matcher.match(f.candidates, f.world_from_camera, f.adjacency)) {
      ScoredDetection s;
      s.category = d.category;
      overlap.clear();
      for (int label : d.labels) {
        const auto index = static_cast<std::size_t>(label - 1);
        s.pixels += f.candidates[index].pixels;
        if (index < f.label_boxes.size()) s.box |= f.label_boxes[index];
        for (const auto& [k, n] : f.label_overlap[index]) overlap[k] += n;
      }
      s.overlap.assign(overlap.begin(), overlap.end());
      scored.push_back(std::move(s));
    }
    const std::set<int> detected = scorer.addFrame(f.truth, scored);
    for (const TruthObject& t : f.truth) {
      if (!t.in_view) continue;
      CategoryCounts& why = trackable[t.category];
      const Category* category = store.find(t.category);
      bool any = false, matched = false;
      double best = -1.0;
      std::array<double, kSegmentFeatureCount> best_factors{};
      for (std::size_t i = 0; i < f.candidates.size(); ++i) {
        const MatchCandidate& c = f.candidates[i];
        if (!c.consistent || c.touches_border || 2 * overlapOf(f, i, t.instance) <= c.pixels)
          continue;
        any = true;
        if (detected.count(t.instance) || !category) continue;
        for (const ObjectTemplate& o : category->templates) {
          for (const SegmentTemplate& st : o.segments) {
            const auto factors = segmentMatchFactors(st, c.sfv, params.sigmaFor(t.category));
            double score = 1.0;
            for (double factor : factors) score *= factor;
            matched = matched || score > params.segment_match_threshold;
            if (score > best) {
              best = score;
              best_factors = factors;
            }
          }
        }
      }
      if (!any) continue;
      ++why.objects_trackable;
      if (detected.count(t.instance)) continue;
      ++why.missed_trackable;
      if (matched) {
        ++why.missed_segment_matched;
      } else if (best >= 0.0) {
        ++why.missed_no_segment_match;
        const auto lowest = std::min_element(best_factors.begin(), best_factors.end());
        ++why.missed_limited_by[lowest - best_factors.begin()];
      }
    }
  }
  std::map<std::string, CategoryCounts> counts = scorer.counts();
  for (const auto& [name, c] : trackable) counts[name] += c;  // the scorer leaves these fields 0
  return counts;
}

}  // namespace segcat
