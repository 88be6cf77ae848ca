// `segcat learn INPUT --category NAME -t STORE`: supervised learning of object templates from video
// (thesis 5.3.1, SPEC §6; docs/objects.md "Learning"). Selection from ground-truth labels
// (--from-labels), scripted (--frame N with --select/--select-box/--select-mask) or interactive
// (a window, when no selection flag is given).
#include "commands.hpp"
#include "learn_window.hpp"
#include "progress.hpp"
#include "segcat/config.hpp"
#include "segcat/io.hpp"
#include "segcat/learning.hpp"
#include "segcat/objects.hpp"
#include "segcat/output.hpp"
#include "segcat/pipeline.hpp"

#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

namespace segcat::cli {
namespace {

namespace fs = std::filesystem;

struct LearnOptions {
  std::string input;
  std::vector<std::string> categories;
  std::string store;
  std::optional<std::string> from_labels;  // set: ground-truth mode ("" = INPUT)
  int frame = 0;
  std::vector<cv::Point> points;
  std::optional<cv::Rect> box;
  std::string mask;
  bool interactive = false;  // --interactive: force the window
  SourceOptions source;
};

std::vector<int> parseInts(const std::string& text, std::size_t count, const std::string& flag) {
  std::vector<int> v;
  std::stringstream ss(text);
  std::string part;
  while (std::getline(ss, part, ',')) {
    const std::optional<int> value = parseWholeInt(part);
    if (!value) {
      throw CLI::ValidationError(flag, "'" + part + "' is not an integer in '" + text + "'");
    }
    v.push_back(*value);
  }
  if (v.size() != count) {
    throw CLI::ValidationError(flag, "expected " + std::to_string(count) +
                                         " comma-separated integers, got '" + text + "'");
  }
  return v;
}

bool hasGroundTruth(const fs::path& dir) {
  return fs::is_directory(dir / "instances") && fs::is_regular_file(dir / "scene.json");
}

std::string joined(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

// ---------------------------------------------------------------------------------------------
// From ground-truth labels

void printLabelLearning(const LabelLearningResult& r, bool json) {
  if (json) {
    nlohmann::json out = {{"frames", r.frames}, {"categories", nlohmann::json::array()}};
    for (const CategoryLearning& c : r.categories) {
      nlohmann::json runs = nlohmann::json::array();
      for (int i : c.runs) {
        const LearningRun& run = r.runs[i];
        runs.push_back({{"instance", run.instance},
                        {"name", run.instance_name},
                        {"selection_frame", run.selection_frame},
                        {"last_frame", run.last_frame},
                        {"in_view_last", run.in_view_last},
                        {"segments", run.labels.size()},
                        {"samples", run.samples},
                        {"reassociations", run.reassociations},
                        {"dropped_segments", run.dropped_segments},
                        {"kept", run.kept},
                        {"stop_reason", run.stop_reason}});
      }
      nlohmann::json templates = nlohmann::json::array();
      for (const ObjectTemplate& t : c.templates) {
        templates.push_back(
            {{"segments", t.segmentCount()}, {"samples", t.samples()}, {"source", t.source}});
      }
      const FollowSummary follow = followSummary(r.runs, c.runs);
      out["categories"].push_back({{"category", c.name},
                                   {"templates", templates},
                                   {"runs", runs},
                                   {"frames_well_in_view", c.frames_well_in_view},
                                   {"runs_followed_while_in_view", follow.runs_followed},
                                   {"frames_in_view", follow.frames_in_view},
                                   {"frames_followed", follow.frames_followed}});
    }
    std::cout << toJsonText(out, 2) << '\n';
    return;
  }
  std::printf("%d frames\n", r.frames);
  for (const CategoryLearning& c : r.categories) {
    std::string kept;
    for (const ObjectTemplate& t : c.templates) {
      kept += (kept.empty() ? "" : ", ") + std::to_string(t.segmentCount()) + " seg/" +
              std::to_string(t.samples());
    }
    std::printf("%s: %zu template(s)%s%s from %zu run(s)\n", c.name.c_str(), c.templates.size(),
                kept.empty() ? "" : " (segments/samples ", kept.empty() ? "" : (kept + ")").c_str(),
                c.runs.size());
    if (c.runs.empty() && c.frames_well_in_view == 0) {
      std::printf("  no selection: no instance was well in view\n");
    } else if (c.runs.empty()) {
      std::printf(
          "  no selection: an instance was well in view in %lld frame(s), but its segments were "
          "never selectable (tracked, consistent, off the border, covering enough of it)\n",
          static_cast<long long>(c.frames_well_in_view));
    }
    for (int i : c.runs) {
      const LearningRun& run = r.runs[i];
      const std::string dropped =
          run.strips_only ? " (strips only: no template)"
          : run.dropped_segments > 0
              ? " (" + std::to_string(run.dropped_segments) + " unsteady or narrow left out)"
              : std::string();
      std::printf(
          "  %s instance %d%s%s frames %d-%d (well in view until %d): %zu segment(s)%s, %lld "
          "samples: %s\n",
          run.kept ? "kept" : "    ", run.instance, run.instance_name.empty() ? "" : " ",
          run.instance_name.c_str(), run.selection_frame, run.last_frame, run.in_view_last,
          run.labels.size(), dropped.c_str(), static_cast<long long>(run.samples),
          run.stop_reason.c_str());
    }
    if (!c.runs.empty()) {
      const FollowSummary follow = followSummary(r.runs, c.runs);
      std::printf("  followed while in view: %d of %d run(s), %lld of %lld in-view frame(s)\n",
                  follow.runs_followed, follow.runs, static_cast<long long>(follow.frames_followed),
                  static_cast<long long>(follow.frames_in_view));
    }
  }
}

void runFromLabels(const LearnOptions& o, const GlobalOptions& global, const Config& config,
                   TemplateStore& store) {
  const std::string dir = o.from_labels->empty() ? o.input : *o.from_labels;
  if (!hasGroundTruth(dir)) {
    throw Error(dir,
                "no ground truth here (needs instances/ and scene.json, as written by "
                "`segcat synth`)");
  }
  std::vector<std::string> categories;
  for (const std::string& c : o.categories) {
    if (c != "all") categories.push_back(c);
  }
  if (std::find(o.categories.begin(), o.categories.end(), "all") != o.categories.end()) {
    categories.clear();
  }
  const synth::GroundTruthReader truth(dir);
  auto source = openSource(o.input, o.source);
  LabelLearningResult result;
  {
    ProgressBar bar("learn", source->size(), global.quiet);
    result = learnFromLabelFolder(*source, truth, categories, config, o.input,
                                  [&bar](int) { bar.tick(); });
    bar.finish();
  }
  if (result.frames == 0) throw Error(o.input, "no frames to learn from");
  printLabelLearning(result, global.json);
  std::fflush(stdout);
  std::size_t learned = 0;
  for (const CategoryLearning& c : result.categories) {
    learned += c.templates.size();
    if (c.templates.empty()) warn(c.name + ": no template learned");
  }
  if (learned == 0) {
    throw Error(o.input, "no template learned (store " + o.store + " left unchanged)");
  }
  // Merged into the store as it is now, under its lock: a concurrent learn keeps its templates.
  store = updateTemplateStore(o.store, [&result](TemplateStore& s) { addToStore(result, s); });
}

// ---------------------------------------------------------------------------------------------
// Scripted selection on frame N

// Reads the stream up to frame N, selects there, then follows the selection until learning stops
// or the stream ends.
void runScripted(const LearnOptions& o, const GlobalOptions& global, const Config& config,
                 TemplateStore& store) {
  if (o.categories.size() != 1 || o.categories.front() == "all") {
    throw Error(o.input, "a scripted or interactive selection learns one category (got '" +
                             joined(o.categories) + "')");
  }
  const int modes = (!o.points.empty()) + (o.box.has_value()) + (!o.mask.empty());
  if (modes != 1) {
    throw Error(o.input, "give one of --select, --select-box or --select-mask");
  }
  cv::Mat mask;
  if (!o.mask.empty()) {
    if (!fs::is_regular_file(o.mask)) {
      throw Error(o.mask, "cannot read the selection mask image (no such file)");
    }
    try {
      mask = readImage(o.mask, cv::IMREAD_UNCHANGED);
    } catch (const Error& e) {
      throw Error(o.mask, "cannot read the selection mask image (" + e.reason() + ")");
    }
    if (mask.depth() != CV_8U && mask.depth() != CV_16U) {
      throw Error(o.mask, "the selection mask must be an 8- or 16-bit image");
    }
    if (mask.channels() > 1) {  // any channel non-zero counts
      std::vector<cv::Mat> planes;
      cv::split(mask, planes);
      mask = planes[0];
      for (std::size_t i = 1; i < planes.size(); ++i) mask = cv::max(mask, planes[i]);
    }
  }
  auto source = openSource(o.input, o.source);
  Pipeline pipeline(config);
  std::vector<MatchCandidate> candidates;
  RgbdFrame frame;
  std::optional<TemplateLearner> learner;
  int selection_frame = 0, last_frame = 0;
  int f = 0;
  ProgressBar bar("learn", source->size(), global.quiet);
  for (; source->next(frame); ++f) {
    const PipelineResult& r = pipeline.process(frame);
    matchCandidates(r, candidates);
    bar.tick();
    if (f < o.frame) continue;
    if (f == o.frame) {
      std::vector<int> labels;
      if (!o.points.empty()) {
        labels = selectAtPoints(r.segmentation, o.points, o.input);
      } else if (o.box) {
        labels = selectBoxToLearn(r.segmentation, *o.box, config, o.input);
      } else {
        labels = selectMaskToLearn(r.segmentation, mask, config, o.mask);
      }
      learner.emplace(candidates, labels, frame.world_from_camera, config.learner,
                      config.matcher.sigma, frame.timestamp);
      selection_frame = f;
    } else {
      learner->addFrame(candidates, frame.world_from_camera, frame.timestamp);
    }
    last_frame = f;
    if (learner->status() == TemplateLearner::Status::kStopped) break;
  }
  bar.finish();
  if (!learner) {
    throw Error(o.input, "frame " + std::to_string(o.frame) + " is beyond the sequence (" +
                             std::to_string(f) + " frame(s))");
  }
  const std::string reason = learner->status() == TemplateLearner::Status::kStopped
                                 ? learner->stopReason()
                                 : std::string("end of the sequence");
  saveLearnedTemplate(
      *learner, o.categories.front(), selection_frame, last_frame, reason,
      o.input + " frames " + std::to_string(selection_frame) + "-" + std::to_string(last_frame),
      o.input, o.store, store);
}

void runLearn(const LearnOptions& o, const GlobalOptions& global) {
  const Config config = loadCommandConfig(global);
  // A broken store is reported before any work and never overwritten.
  TemplateStore store = loadTemplateStoreOrEmpty(o.store);
  const bool scripted = !o.points.empty() || o.box || !o.mask.empty();
  if (o.from_labels && (scripted || o.interactive)) {
    throw Error(o.input,
                "--from-labels cannot be combined with a scripted or interactive "
                "selection");
  }
  if (o.from_labels) {
    runFromLabels(o, global, config, store);
  } else if (scripted) {
    runScripted(o, global, config, store);
  } else {
    if (o.categories.size() != 1 || o.categories.front() == "all") {
      throw Error(o.input,
                  "interactive learning learns one category (got '" + joined(o.categories) + "')");
    }
    InteractiveLearning session;
    session.input = o.input;
    session.category = o.categories.front();
    session.store_path = o.store;
    session.first_frame = o.frame;
    runInteractiveLearning(session, o.source, config, store);
  }
}

}  // namespace

void addLearnCommand(CLI::App& app, GlobalOptions& global) {
  auto* cmd = app.add_subcommand(
      "learn",
      "learn an object template from video (thesis 5.3.1): select the object's segments in one "
      "frame — from ground-truth labels, by pixels, a box or a mask, or by clicking in a window — "
      "and follow them until one is lost; adds the template to the store");
  auto o = std::make_shared<LearnOptions>();
  cmd->add_option("INPUT", o->input, "recording: TUM/7-Scenes folder, PCD, pattern, openni2://")
      ->required();
  cmd->add_option("--category", o->categories,
                  "category name (repeat for several with --from-labels; 'all' = every "
                  "ground-truth category)")
      ->required()
      ->check(CLI::Validator(
          [](std::string& name) -> std::string {
            return name.empty() ? std::string("a category name cannot be empty") : std::string();
          },
          "NAME"));
  cmd->add_option("-t,--templates", o->store,
                  "template store (JSON); created when missing, added to when present")
      ->required();
  cmd->add_option_function<std::string>(
         "--from-labels", [o](const std::string& dir) { o->from_labels = dir; },
         "learn every instance of the categories from the synthetic ground truth in DIR "
         "(instances/, scene.json; default: INPUT)")
      ->expected(0, 1)
      ->default_str("");
  cmd->add_option("--frame", o->frame,
                  "frame of the selection (0-based, counted in the frames read; interactive: "
                  "the first frame shown)")
      ->check(inRange(0, 1 << 30));
  cmd->add_option_function<std::vector<std::string>>(
      "--select",
      [o](const std::vector<std::string>& v) {
        for (const auto& text : v) {
          const auto xy = parseInts(text, 2, "--select");
          o->points.emplace_back(xy[0], xy[1]);
        }
      },
      "x,y: select the segment under this pixel (0-based; repeat for several)");
  cmd->add_option_function<std::string>(
      "--select-box",
      [o](const std::string& text) {
        const auto b = parseInts(text, 4, "--select-box");
        o->box = cv::Rect(b[0], b[1], b[2], b[3]);
      },
      "x,y,w,h: select the segments with most of their pixels inside this box (0-based)");
  cmd->add_option("--select-mask", o->mask,
                  "image of the frame's size: select the segments with most of their pixels on "
                  "its non-zero pixels");
  cmd->add_flag("--interactive", o->interactive,
                "open the selection window (the default when no selection is given)");
  cmd->add_option("--config", global.config_file, "load parameters from this JSON file");
  addMotionOption(*cmd, global);
  cmd->add_flag("--quiet", global.quiet, "no progress bar");
  cmd->add_flag("--json", global.json, "print the --from-labels report as JSON");
  addSourceOptions(*cmd, o->source);
  cmd->footer(learnWindowHelp());
  cmd->callback([o, &global] { runLearn(*o, global); });
}

}  // namespace segcat::cli
