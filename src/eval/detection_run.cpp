// Recording a sequence once, learning templates from its ground truth and scoring a Matcher on it
// (thesis 6.2). docs/detection.md.
#include "segcat/eval_detection.hpp"

#include <algorithm>
#include <map>
#include <set>

namespace segcat {

namespace json_detail {
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(TruthLearnParams, min_segment_pixels, max_segments,
                                                require_consistent, min_samples, max_frames,
                                                learner)
}  // namespace json_detail

void to_json(nlohmann::json& j, const TruthLearnParams& p) {
  json_detail::to_json(j, p);
}
void from_json(const nlohmann::json& j, TruthLearnParams& p) {
  json_detail::from_json(j, p);
}

std::vector<RecordedFrame> recordSequence(FrameSource& source, Pipeline& pipeline,
                                          const TruthFunction& truth,
                                          const std::function<void()>& tick) {
  pipeline.reset();
  std::vector<RecordedFrame> out;
  RgbdFrame frame;
  cv::Mat gt;
  while (source.next(frame)) {
    const PipelineResult& r = pipeline.process(frame);
    RecordedFrame rec;
    matchCandidates(r, rec.candidates);
    rec.world_from_camera = frame.world_from_camera;
    FrameGroundTruth t = truth(frame);
    rec.truth = std::move(t.objects);
    const cv::Mat& labels = r.segmentation.labels;
    if (t.instances.size() != labels.size())
      throw Error(source.name(), "ground truth of frame " + std::to_string(frame.index) +
                                     " differs in size from the frame");
    t.instances.convertTo(gt, CV_32S);
    std::vector<std::map<int, std::int64_t>> overlap(rec.candidates.size());
    for (int y = 0; y < labels.rows; ++y) {
      const int* l = labels.ptr<int>(y);
      const int* g = gt.ptr<int>(y);
      for (int x = 0; x < labels.cols; ++x) {
        if (l[x] > 0 && g[x] > 0) ++overlap[static_cast<std::size_t>(l[x] - 1)][g[x]];
      }
    }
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

// The selection of one GT object in one frame: selectInMask's rule on the object's pixels, then
// the learning choices (size, consistency, the largest few).
std::vector<int> selectObject(const RecordedFrame& f, int instance, const TruthLearnParams& p) {
  std::vector<std::pair<int, int>> picked;  // (pixels, label)
  for (std::size_t i = 0; i < f.candidates.size(); ++i) {
    const MatchCandidate& c = f.candidates[i];
    if (c.pixels < std::max(p.min_segment_pixels, 1)) continue;
    if (static_cast<double>(overlapOf(f, i, instance)) <= p.learner.select_min_fraction * c.pixels)
      continue;
    if (p.require_consistent && (!c.consistent || c.touches_border)) continue;
    if (c.track_id < 0) continue;
    picked.emplace_back(c.pixels, c.label);
  }
  std::sort(picked.begin(), picked.end(), std::greater<>());
  if (p.max_segments > 0 && static_cast<int>(picked.size()) > p.max_segments)
    picked.resize(static_cast<std::size_t>(p.max_segments));
  std::vector<int> labels;
  for (const auto& [pixels, label] : picked) labels.push_back(label);
  std::sort(labels.begin(), labels.end());
  return labels;
}

}  // namespace

std::vector<LearnedRun> learnFromTruth(const std::vector<RecordedFrame>& frames,
                                       const std::vector<std::string>& categories,
                                       const TruthLearnParams& params,
                                       const std::string& source_name, int first, int last) {
  struct Active {
    LearnedRun run;
    TemplateLearner learner;
  };
  std::map<int, Active> active;  // by GT instance
  std::vector<LearnedRun> out;
  auto finish = [&](Active& a, int frame) {
    a.run.last_frame = frame;
    if (a.learner.samples() >= params.min_samples) {
      a.run.object = a.learner.objectTemplate();
      a.run.object.source = source_name + " frames " + std::to_string(a.run.first_frame) + "-" +
                            std::to_string(frame) + " (ground truth instance " +
                            std::to_string(a.run.instance) + ")";
      out.push_back(std::move(a.run));
    }
  };
  const int end = last < 0 ? static_cast<int>(frames.size()) - 1
                           : std::min(last, static_cast<int>(frames.size()) - 1);
  for (int fi = std::max(first, 0); fi <= end; ++fi) {
    const RecordedFrame& f = frames[static_cast<std::size_t>(fi)];
    for (auto it = active.begin(); it != active.end();) {
      Active& a = it->second;
      const bool over = params.max_frames > 0 && fi - a.run.first_frame >= params.max_frames;
      if (over || a.learner.addFrame(f.candidates, f.world_from_camera) ==
                      TemplateLearner::Status::kStopped) {
        finish(a, over ? fi - 1 : fi);
        it = active.erase(it);
      } else {
        ++it;
      }
    }
    for (const TruthObject& t : f.truth) {
      if (!t.in_view || active.count(t.instance)) continue;
      if (std::find(categories.begin(), categories.end(), t.category) == categories.end()) continue;
      const std::vector<int> labels = selectObject(f, t.instance, params);
      if (labels.empty()) continue;
      LearnedRun run;
      run.category = t.category;
      run.sequence = source_name;
      run.instance = t.instance;
      run.first_frame = fi;
      TemplateLearner learner(f.candidates, labels, f.world_from_camera, params.learner);
      if (learner.status() == TemplateLearner::Status::kStopped) continue;
      active.emplace(t.instance, Active{std::move(run), std::move(learner)});
    }
  }
  for (auto& [instance, a] : active) finish(a, end);
  return out;
}

TemplateStore storeFromRuns(const std::vector<LearnedRun>& runs, int per_category) {
  // Best run per (category, sequence, instance), then the best instances per category.
  std::map<std::string, std::map<std::pair<std::string, int>, const LearnedRun*>> best;
  for (const LearnedRun& r : runs) {
    const LearnedRun*& b = best[r.category][{r.sequence, r.instance}];
    if (!b || r.object.samples() > b->object.samples()) b = &r;
  }
  TemplateStore store;
  for (auto& [name, by_instance] : best) {
    std::vector<const LearnedRun*> ranked;
    for (const auto& [instance, r] : by_instance) ranked.push_back(r);
    std::stable_sort(ranked.begin(), ranked.end(), [](const LearnedRun* a, const LearnedRun* b) {
      return a->object.samples() > b->object.samples();
    });
    Category& c = store.category(name);
    for (const LearnedRun* r : ranked) {
      if (per_category > 0 && static_cast<int>(c.templates.size()) >= per_category) break;
      c.templates.push_back(r->object);
    }
  }
  return store;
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
    for (const Detection& d : matcher.match(f.candidates, f.world_from_camera)) {
      ScoredDetection s;
      s.category = d.category;
      overlap.clear();
      for (int label : d.labels) {
        const auto index = static_cast<std::size_t>(label - 1);
        s.pixels += f.candidates[index].pixels;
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
