// The segcat Python module's pipeline half: FeatureExtractor and ParticleTracker on their own,
// Pipeline and its per-frame results, template stores, learning (selections, TemplateLearner, from
// ground-truth labels).
#include "bindings.hpp"

#include "segcat/json_text.hpp"
#include "segcat/learning.hpp"
#include "segcat/pipeline.hpp"

#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <cstring>
#include <memory>

namespace segcat::python {
namespace {

py::object jsonToPython(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(toJsonText(j));
}

// ---- FeatureExtractor and ParticleTracker on their own ----

// numpy's dtype of the 47-byte SFV wire record (features.hpp serialize()), packed: a structured
// array whose rows are the exact float32 features, and which converts back without loss.
py::dtype sfvDtype() {
  py::list fields;
  for (const char* name : {"length", "width", "area", "flatness", "elongation"}) {
    fields.append(py::make_tuple(name, "<f4"));
  }
  for (const char* name : {"hue", "sat", "val"}) fields.append(py::make_tuple(name, "u1"));
  fields.append(py::make_tuple("normal", "<f4", py::make_tuple(3)));
  fields.append(py::make_tuple("centroid", "<f4", py::make_tuple(3)));
  return py::dtype::from_args(fields);
}

py::array sfvsToArray(const std::vector<SegmentFeatureVector>& sfvs) {
  py::array out(sfvDtype(), std::vector<py::ssize_t>{static_cast<py::ssize_t>(sfvs.size())});
  auto* p = static_cast<std::uint8_t*>(out.mutable_data());
  for (const SegmentFeatureVector& f : sfvs) {
    const SfvRecord r = serialize(f);
    std::memcpy(p, r.data(), r.size());
    p += r.size();
  }
  return out;
}

std::vector<SegmentFeatureVector> sfvsFromArray(const py::array& in) {
  if (!in.dtype().equal(sfvDtype()) || in.ndim() != 1) {
    throw Error("sfvs", "expected the structured array of FeatureExtractor.extract()");
  }
  py::array a = py::array::ensure(in, py::array::c_style);
  std::vector<SegmentFeatureVector> out(static_cast<std::size_t>(a.shape(0)));
  const auto* p = static_cast<const std::uint8_t*>(a.data());
  for (auto& f : out) {
    SfvRecord r;
    std::memcpy(r.data(), p, r.size());
    f = deserialize(r);
    p += r.size();
  }
  return out;
}

// A Segmentation over a label image (int32 HxW, labels 0..S): its segments' pixels, boxes and
// border flags, as the segmenter fills them.
Segmentation segmentationFromLabels(const py::array& labels, py::object& owner) {
  Segmentation seg;
  seg.labels = arrayToMat(labels, CV_32S, "labels", owner);
  const cv::Mat& l = seg.labels;
  std::vector<int> box;  // x0, y0, x1, y1 per label
  for (int y = 0; y < l.rows; ++y) {
    const std::int32_t* row = l.ptr<std::int32_t>(y);
    for (int x = 0; x < l.cols; ++x) {
      const int v = row[x];
      if (v < 0) throw Error("labels", "negative label " + std::to_string(v));
      if (v == 0) continue;
      if (v > seg.count()) {
        seg.segments.resize(static_cast<std::size_t>(v));
        box.resize(4 * static_cast<std::size_t>(v), -1);
      }
      SegmentInfo& s = seg.segments[static_cast<std::size_t>(v - 1)];
      int* b = &box[4 * static_cast<std::size_t>(v - 1)];
      if (s.pixels++ == 0) {
        b[0] = b[2] = x;
        b[1] = b[3] = y;
      }
      b[0] = std::min(b[0], x), b[1] = std::min(b[1], y);
      b[2] = std::max(b[2], x), b[3] = std::max(b[3], y);
      if (x == 0 || y == 0 || x == l.cols - 1 || y == l.rows - 1) s.touches_border = true;
    }
  }
  for (std::size_t i = 0; i < seg.segments.size(); ++i) {
    const int* b = &box[4 * i];
    if (seg.segments[i].pixels > 0) {
      seg.segments[i].bbox = cv::Rect(b[0], b[1], b[2] - b[0] + 1, b[3] - b[1] + 1);
    }
  }
  return seg;
}

class PyFeatureExtractor {
 public:
  explicit PyFeatureExtractor(const std::string& params_json)
      : extractor_(
            configFromText("{\"features\": " + params_json + "}", "FeatureParams").features) {}
  py::array extract(const PyFrame& frame, const py::array& labels) {
    py::object owner;
    const Segmentation seg = segmentationFromLabels(labels, owner);
    std::vector<SegmentFeatureVector> sfvs;
    {
      py::gil_scoped_release release;
      extractor_.extract(frame.frame, seg, sfvs);
    }
    return sfvsToArray(sfvs);
  }

 private:
  FeatureExtractor extractor_;
};

class PyTracker {
 public:
  explicit PyTracker(const std::string& params_json)
      : tracker_(configFromText("{\"tracker\": " + params_json + "}", "TrackerParams").tracker) {}
  py::tuple track(const py::array& labels, const py::array& sfvs_in, const PyFrame* frame,
                  const py::object& motion) {
    py::object owner;
    const Segmentation seg = segmentationFromLabels(labels, owner);
    const std::vector<SegmentFeatureVector> sfvs = sfvsFromArray(sfvs_in);
    if (sfvs.size() != seg.segments.size()) {
      throw Error("sfvs", std::to_string(sfvs.size()) + " SFVs for " +
                              std::to_string(seg.segments.size()) + " labels");
    }
    const std::optional<Eigen::Isometry3d> current_from_previous = poseFromObject(motion, "motion");
    if (current_from_previous && frame == nullptr) {
      throw Error("motion", "a motion needs the frame (its depth and intrinsics)");
    }
    TrackedFrame out;
    {
      py::gil_scoped_release release;
      if (frame != nullptr) {
        tracker_.track(seg, sfvs, frame->frame.depth, frame->frame.intrinsics,
                       current_from_previous, out);
      } else {
        tracker_.track(seg, sfvs, out);
      }
    }
    py::array_t<std::int64_t> ids(static_cast<py::ssize_t>(out.segments.size()));
    py::array_t<bool> consistent(static_cast<py::ssize_t>(out.segments.size()));
    for (std::size_t i = 0; i < out.segments.size(); ++i) {
      ids.mutable_at(i) = out.segments[i].id;
      consistent.mutable_at(i) = out.segments[i].consistent;
    }
    return py::make_tuple(ids, consistent);
  }
  void reset() { tracker_.reset(); }

 private:
  ParticleTracker tracker_;
};

// One frame's pipeline output, copied out of the Pipeline (which reuses its buffers).
struct PyResult {
  Segmentation segmentation;
  std::vector<SegmentFeatureVector> sfvs;
  std::vector<MatchCandidate> candidates;  // candidates[l - 1] = label l: the learner's view
  std::optional<Eigen::Isometry3d> pose;
  double timestamp = 0.0;  // s: the frame's time (the learner's max_missing_seconds)
  cv::Mat objects;
  nlohmann::json segments, detections, motion, timing;
  std::vector<std::int64_t> track_ids;
  std::vector<std::uint8_t> consistent;
};

class PyPipeline {
 public:
  explicit PyPipeline(const std::string& config_json)
      : config_(configFromText(config_json, "Config")), pipeline_(config_) {}

  void setTemplates(const TemplateStore& store) { pipeline_.setTemplates(store); }
  void clearTemplates() { pipeline_.clearTemplates(); }
  bool hasTemplates() const { return pipeline_.matcher() != nullptr; }
  void reset() { pipeline_.reset(); }

  std::shared_ptr<PyResult> process(const PyFrame& f) {
    auto out = std::make_shared<PyResult>();
    py::gil_scoped_release release;
    const PipelineResult& r = pipeline_.process(f.frame);
    out->segmentation.labels = r.segmentation.labels.clone();
    out->segmentation.segments = r.segmentation.segments;
    out->sfvs = r.sfvs;
    matchCandidates(r, out->candidates);
    out->pose = f.frame.world_from_camera;
    out->timestamp = f.frame.timestamp;
    out->objects = r.objects.empty() ? cv::Mat::zeros(r.segmentation.labels.size(), CV_16U)
                                     : r.objects.clone();
    out->segments = segmentsToJson(r);
    out->detections = detectionsToJson(r);
    out->motion = motionToJson(r.motion);
    out->timing = timingToJson(r.timing_ms, hasTemplates());
    for (const TrackedSegment& s : r.tracked.segments) {
      out->track_ids.push_back(s.id);
      out->consistent.push_back(s.consistent ? 1 : 0);
    }
    return out;
  }

 private:
  Config config_;
  Pipeline pipeline_;
};

std::string statusName(TemplateLearner::Status s) {
  switch (s) {
    case TemplateLearner::Status::kWarmingUp:
      return "warming up";
    case TemplateLearner::Status::kSampling:
      return "sampling";
    case TemplateLearner::Status::kStopped:
      return "stopped";
  }
  return "?";
}

py::list listStore(const TemplateStore& store) {
  py::list out;
  for (const Category& c : store.categories) {
    py::list templates;
    for (const ObjectTemplate& t : c.templates) {
      py::dict d;
      d["segments"] = t.segmentCount();
      d["samples"] = t.samples();
      d["source"] = t.source;
      templates.append(d);
    }
    py::dict d;
    d["category"] = c.name;
    d["templates"] = templates;
    out.append(d);
  }
  return out;
}

}  // namespace

void bindPipeline(py::module_& m) {
  py::class_<PyFeatureExtractor>(m, "FeatureExtractor",
                                 "Segment Feature Vectors (segcat.FeatureExtractor wraps this).")
      .def(py::init<const std::string&>(), py::arg("params_json"),
           "FeatureExtractor from FeatureParams as JSON text.")
      .def("extract", &PyFeatureExtractor::extract, py::arg("frame"), py::arg("labels"),
           "extract(frame, labels) -> structured array of one SFV per label 1..S (sfvs[l - 1] "
           "describes label l): length, width, area, flatness, elongation (float32), hue, sat, "
           "val (uint8), normal, centroid (3 x float32, camera frame, m); the 47-byte wire "
           "record. Runs without holding the GIL.");

  py::class_<PyTracker>(m, "ParticleTracker",
                        "Particle voting and consistency (segcat.ParticleTracker wraps this).")
      .def(py::init<const std::string&>(), py::arg("params_json"),
           "ParticleTracker from TrackerParams as JSON text.")
      .def("track", &PyTracker::track, py::arg("labels"), py::arg("sfvs"),
           py::arg("frame") = nullptr, py::arg("motion") = py::none(),
           "track(labels, sfvs, frame=None, motion=None) -> (track_ids int64, consistent bool), "
           "per label 1..S. Without a frame the particles stay in image space (the thesis); with "
           "the frame (its depth and intrinsics) they are motion-compensated by `motion`, the "
           "4x4 current-from-previous camera motion (None: first frame or unknown). Runs "
           "without holding the GIL.")
      .def("reset", &PyTracker::reset, "Forgets every particle (IDs keep counting up).");

  py::class_<PyResult, std::shared_ptr<PyResult>>(
      m, "PipelineResult", "Everything the Pipeline found in one frame (arrays owned by it).")
      .def_property_readonly(
          "labels", [](const PyResult& r) { return matToArray(r.segmentation.labels); },
          "HxW int32 label image: labels 1..S, 0 = no depth.")
      .def_property_readonly(
          "objects", [](const PyResult& r) { return matToArray(r.objects); },
          "HxW uint16 object mask (objects/): 0 background, else the detection's instance.")
      .def_property_readonly(
          "segments", [](const PyResult& r) { return jsonToPython(r.segments); },
          "One dict per label, as frames.jsonl's 'segments': label, id (track ID), consistent, "
          "pixels, touches_border, sfv (length, width, area, flatness, elongation, hsv, normal, "
          "centroid).")
      .def_property_readonly(
          "sfvs", [](const PyResult& r) { return sfvsToArray(r.sfvs); },
          "The SFVs as FeatureExtractor.extract() gives them: sfvs[l - 1] describes label l.")
      .def_property_readonly(
          "detections", [](const PyResult& r) { return jsonToPython(r.detections); },
          "One dict per detection, as frames.jsonl's 'detections': category, template, "
          "instance, labels, score, pixels, centroid (camera frame, m), partial (cut by the "
          "image border), world (with a pose).")
      .def_property_readonly(
          "motion", [](const PyResult& r) { return jsonToPython(r.motion); },
          "The camera motion from the previous frame, as frames.jsonl's 'motion'.")
      .def_property_readonly(
          "timing_ms", [](const PyResult& r) { return jsonToPython(r.timing); },
          "Wall time of each stage, ms.")
      .def_property_readonly(
          "track_ids",
          [](const PyResult& r) {
            return py::array_t<std::int64_t>(r.track_ids.size(), r.track_ids.data());
          },
          "int64 array: track_ids[l - 1] is label l's stable track ID.")
      .def_property_readonly(
          "consistent",
          [](const PyResult& r) {
            return py::array_t<std::uint8_t>(r.consistent.size(), r.consistent.data())
                .attr("astype")("bool");
          },
          "bool array: consistent[l - 1] says whether label l is a consistent segment.")
      .def_property_readonly(
          "pose", [](const PyResult& r) { return poseToArray(r.pose); },
          "The frame's world-from-camera pose (4x4) or None.")
      .def(
          "__len__", [](const PyResult& r) { return r.segmentation.count(); },
          "The number of segments.");

  py::class_<ObjectTemplate>(m, "ObjectTemplate",
                             "One learned object: segment templates and the edges between them.")
      .def_property_readonly("segment_count", &ObjectTemplate::segmentCount,
                             "Segment templates (STs).")
      .def_property_readonly("samples", &ObjectTemplate::samples, "Frames it was learned from.")
      .def_readwrite("source", &ObjectTemplate::source, "Free text: where it was learned.")
      .def("__repr__", [](const ObjectTemplate& t) {
        return "<segcat.ObjectTemplate " + std::to_string(t.segmentCount()) + " segment(s), " +
               std::to_string(t.samples()) + " sample(s)>";
      });

  py::class_<TemplateStore>(m, "TemplateStore",
                            "Object categories with their learned templates (SPEC §6 JSON).")
      .def(py::init<>(), "An empty store.")
      .def_property_readonly(
          "categories",
          [](const TemplateStore& s) {
            std::vector<std::string> names;
            for (const Category& c : s.categories) names.push_back(c.name);
            return names;
          },
          "The category names, in store order.")
      .def_property_readonly("template_count", &TemplateStore::templateCount,
                             "Templates over all categories.")
      .def(
          "templates",
          [](const TemplateStore& s, const std::string& name) {
            const Category* c = s.find(name);
            if (c == nullptr) throw Error(name, "no such category in the store");
            return c->templates;
          },
          py::arg("category"), "The ObjectTemplates of a category (copies).")
      .def("list", &listStore,
           "Per category: {'category', 'templates': [{'segments', 'samples', 'source'}]}, as "
           "`segcat templates list --json`.")
      .def(
          "add",
          [](TemplateStore& s, const std::string& name, const ObjectTemplate& t) {
            if (name.empty()) throw Error("category", "a category name cannot be empty");
            s.category(name).templates.push_back(t);
          },
          py::arg("category"), py::arg("template"),
          "Adds a template to a category (created when new).")
      .def(
          "remove",
          [](TemplateStore& s, const std::string& name) {
            if (!s.removeCategory(name)) throw Error(name, "no such category in the store");
          },
          py::arg("category"), "Removes a category and its templates.")
      .def(
          "save",
          [](const TemplateStore& s, const std::filesystem::path& path) {
            py::gil_scoped_release release;
            saveTemplateStore(s, path.string());
          },
          py::arg("path"), "Writes the store atomically (the old file stays on any failure).")
      .def(
          "to_json", [](const TemplateStore& s) { return toJsonText(templateStoreToJson(s), 2); },
          "The store's JSON text, as saved.")
      .def_static(
          "from_json",
          [](const std::string& text, const std::string& source) {
            return templateStoreFromJson(parseJson(text, source), source);
          },
          py::arg("text"), py::arg("source") = "<json>",
          "A store from its JSON text; segcat.Error naming `source` when it is not valid.")
      .def("__len__", &TemplateStore::templateCount, "Templates over all categories.")
      .def("__repr__", [](const TemplateStore& s) {
        return "<segcat.TemplateStore " + std::to_string(s.categories.size()) + " categories, " +
               std::to_string(s.templateCount()) + " templates>";
      });

  m.def(
      "load_templates",
      [](const std::filesystem::path& path) {
        py::gil_scoped_release release;
        return loadTemplateStore(path.string());
      },
      py::arg("path"),
      "load_templates(path) -> TemplateStore; segcat.Error naming the file when it is missing "
      "or broken.");

  py::class_<PyPipeline>(m, "Pipeline",
                         "Segmenter, features, tracker and matcher (segcat.Pipeline wraps this).")
      .def(py::init<const std::string&>(), py::arg("config_json"),
           "Pipeline from a Config as JSON text (missing fields take the defaults).")
      .def("set_templates", &PyPipeline::setTemplates, py::arg("store"),
           "Enables the match stage with this TemplateStore.")
      .def("clear_templates", &PyPipeline::clearTemplates, "Disables the match stage.")
      .def_property_readonly("has_templates", &PyPipeline::hasTemplates,
                             "Whether the match stage is on.")
      .def("reset", &PyPipeline::reset,
           "Starts a new sequence: the tracker forgets its particles, the motion its frame.")
      .def("process", &PyPipeline::process, py::arg("frame"),
           "process(frame) -> PipelineResult: every stage on one Frame of a sequence (frames in "
           "order). Runs without holding the GIL.");

  m.def(
      "_select_box",
      [](const PyResult& r, std::array<int, 4> box, const std::string& config_json) {
        const Config config = configFromText(config_json, "Config");
        return selectBoxToLearn(r.segmentation, cv::Rect(box[0], box[1], box[2], box[3]), config,
                                "box");
      },
      py::arg("result"), py::arg("box"), py::arg("config_json"),
      "Labels of the segments mostly inside box (x, y, w, h), as `segcat learn --select-box`.");
  m.def(
      "_select_points",
      [](const PyResult& r, const std::vector<std::array<int, 2>>& points) {
        std::vector<cv::Point> p;
        for (const auto& xy : points) p.emplace_back(xy[0], xy[1]);
        return selectAtPoints(r.segmentation, p, "points");
      },
      py::arg("result"), py::arg("points"),
      "Labels of the segments under these (x, y) pixels, as `segcat learn --select`.");

  py::class_<TemplateLearner>(
      m, "TemplateLearner",
      "Learns one object template by following selected segments through a sequence (thesis "
      "5.3.1; segcat.TemplateLearner wraps this).")
      .def(py::init([](const PyResult& r, const std::vector<int>& labels,
                       const std::string& config_json) {
             const Config config = configFromText(config_json, "Config");
             return TemplateLearner(r.candidates, labels, r.pose, config.learner,
                                    config.matcher.sigma, r.timestamp);
           }),
           py::arg("result"), py::arg("labels"), py::arg("config_json"),
           "Starts on the selection frame's PipelineResult with the selected labels.")
      .def(
          "add",
          [](TemplateLearner& l, const PyResult& r) {
            return statusName(l.addFrame(r.candidates, r.pose, r.timestamp));
          },
          py::arg("result"),
          "Follows the selection into the next frame's PipelineResult; returns the status: "
          "'warming up', 'sampling' or 'stopped'.")
      .def_property_readonly(
          "status", [](const TemplateLearner& l) { return statusName(l.status()); },
          "'warming up', 'sampling' or 'stopped'.")
      .def_property_readonly("stop_reason", &TemplateLearner::stopReason,
                             "Why learning stopped ('' while it goes on).")
      .def_property_readonly("samples", &TemplateLearner::samples, "Samples gathered so far.")
      .def_property_readonly(
          "template", [](const TemplateLearner& l) { return l.objectTemplate(); },
          "The ObjectTemplate learned so far (a copy).")
      .def_property_readonly("current_labels", &TemplateLearner::currentLabels,
                             "Labels of the selected segments in the last frame (0 = not found).");

  m.def(
      "_learn_from_labels",
      [](const std::string& path, const std::string& truth_dir,
         const std::vector<std::string>& categories, const std::string& config_json) {
        const Config config = configFromText(config_json, "Config");
        LabelLearningResult result;
        {
          py::gil_scoped_release release;
          const synth::GroundTruthReader truth(truth_dir);
          auto source = openSource(path, SourceOptions{});
          result = learnFromLabelFolder(*source, truth, categories, config, path);
        }
        TemplateStore store;
        addToStore(result, store);
        py::list runs;
        for (const LearningRun& run : result.runs) {
          py::dict d;
          d["category"] = run.category;
          d["instance"] = run.instance;
          d["selection_frame"] = run.selection_frame;
          d["last_frame"] = run.last_frame;
          d["samples"] = run.samples;
          d["kept"] = run.kept;
          d["stop_reason"] = run.stop_reason;
          runs.append(d);
        }
        return py::make_tuple(store, runs);
      },
      py::arg("path"), py::arg("truth_dir"), py::arg("categories"), py::arg("config_json"),
      "(TemplateStore, runs) learned from a `segcat synth` folder's ground truth.");
}

}  // namespace segcat::python
