// `segcat eval detection`: thesis Table 6.3 (FP and FN rates per category, SPEC §8).
//   synthetic (default): learn every category from the ground truth of training office-tour seeds,
//     detect on test seeds, one template per category and several; --tune picks the σ floors on
//     the training seeds only;
//   --cabinet DIR: tum-fr3-cabinet-cubeslam, learn the cabinet as `learn --select-box` does (the
//     first frame's 2-D box, followed over the first --learn-frames frames), detect on the later
//     frames only, score against their boxes;
//   --detections OUT --truth SYNTH_DIR: score an existing `segcat detect` output folder.
// docs/detection.md.
#include "commands.hpp"
#include "progress.hpp"
#include "segcat/config.hpp"
#include "segcat/eval_detection.hpp"
#include "segcat/output.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>

namespace segcat::cli {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kCategories = {"door", "file_cabinet", "chair", "refrigerator",
                                              "paper"};

struct EvalDetectionOptions {
  // Ten training tours: the per-category σ defaults were chosen on these (docs/detection.md).
  std::vector<unsigned> train_seeds = {1, 2, 5, 6, 7, 8, 9, 10, 11, 12};
  std::vector<unsigned> test_seeds = {3, 4};
  std::vector<std::string> train_dirs, test_dirs;  // written synthetic folders instead of seeds
  int frames = 300;
  std::string scene = "office-tour";
  bool tune = false;
  std::string store_out;               // write the several-templates store here
  std::string cabinet;                 // tum-fr3-cabinet-cubeslam folder
  SelectionEvalParams selection;       // cabinet: selection frame, learning frames
  std::optional<cv::Rect> select_box;  // cabinet: the selection (default: the frame's 2-D box)
  bool no_poses = false;               // cabinet: read no camera poses (motion from odometry)
  std::string detections, truth;
  double sigma_scale = 0;          // > 0: overrides the config's matcher sigma_scale
  double floor_factor = 0;         // > 0: multiplies the config's σ floors
  bool waive_consistency = false;  // treat every segment as consistent (tracker ablation)
  DetectionEvalParams eval;
  int max_segments = 0;          // > 0: overrides the config's label_learning.max_segments
  std::int64_t min_samples = 0;  // > 0: overrides the config's label_learning.min_samples
};

// The ablation of --waive-consistency: every segment counts as consistent for learning and
// matching, so the table measures templates and Matcher apart from the tracker's consistency.
void waiveConsistency(std::vector<RecordedFrame>& frames) {
  for (RecordedFrame& f : frames)
    for (MatchCandidate& c : f.candidates) c.consistent = true;
}

std::string rate(double r) {
  if (std::isnan(r)) return "  -  ";
  char s[16];
  std::snprintf(s, sizeof s, "%3.0f %%", r * 100.0);
  return s;
}

// `with_trackable` = false when the counts come from masks alone (a `detect` output folder): the
// trackable column, which needs the tracker's consistency, then prints "–".
void printTable(const std::string& title, const std::map<std::string, CategoryCounts>& counts,
                const std::vector<std::string>& categories, bool with_trackable = true) {
  std::printf("\n%s\n", title.c_str());
  std::printf(
      "| category | FP | FN | frames with detection | false | object-frames in view | "
      "missed | trackable |\n|---|---|---|---|---|---|---|---|\n");
  for (const std::string& name : categories) {
    const auto it = counts.find(name);
    const CategoryCounts c = it == counts.end() ? CategoryCounts{} : it->second;
    const std::string trackable = with_trackable ? std::to_string(c.objects_trackable) : "–";
    std::printf("| %s | %s | %s | %lld | %lld | %lld | %lld | %s |\n", name.c_str(),
                rate(c.fpRate()).c_str(), rate(c.fnRate()).c_str(),
                static_cast<long long>(c.frames_with_detection),
                static_cast<long long>(c.frames_with_false_detection),
                static_cast<long long>(c.objects_in_view), static_cast<long long>(c.objects_missed),
                trackable.c_str());
  }
  bool any_missed = false;
  for (const auto& [name, c] : counts) any_missed = any_missed || c.missed_trackable > 0;
  if (any_missed) {
    std::printf(
        "\nMissed although trackable | no segment passes SegmentMatch (lowest factor) | a "
        "segment passed (edges, |O| - 1, conflicts)\n|---|---|---|\n");
    for (const std::string& name : categories) {
      const auto it = counts.find(name);
      if (it == counts.end() || it->second.missed_trackable == 0) continue;
      const CategoryCounts& c = it->second;
      std::string limited;
      for (int f = 0; f < kSegmentFeatureCount; ++f) {
        if (c.missed_limited_by[f] == 0) continue;
        limited += (limited.empty() ? "" : ", ") + std::string(segmentFeatureName(f)) + " " +
                   std::to_string(c.missed_limited_by[f]);
      }
      std::printf("| %s: %lld | %lld (%s) | %lld |\n", name.c_str(),
                  static_cast<long long>(c.missed_trackable),
                  static_cast<long long>(c.missed_no_segment_match), limited.c_str(),
                  static_cast<long long>(c.missed_segment_matched));
    }
  }
  std::fflush(stdout);
}

std::map<std::string, CategoryCounts> sum(
    const std::vector<std::map<std::string, CategoryCounts>>& parts) {
  std::map<std::string, CategoryCounts> total;
  for (const auto& p : parts)
    for (const auto& [name, c] : p) total[name] += c;
  return total;
}

// The tuning objective (lower is better): how far each category is above the targets
// (FN 15 %, FP 10 %), then the plain sum of rates. A category never detected has FP 0.
double objective(const std::map<std::string, CategoryCounts>& counts) {
  double gap = 0, plain = 0;
  for (const std::string& name : kCategories) {
    const auto it = counts.find(name);
    const CategoryCounts c = it == counts.end() ? CategoryCounts{} : it->second;
    const double fn = std::isnan(c.fnRate()) ? 0.0 : c.fnRate();
    const double fp = std::isnan(c.fpRate()) ? 0.0 : c.fpRate();
    gap += std::max(fn - 0.15, 0.0) + std::max(fp - 0.10, 0.0);
    plain += fn + fp;
  }
  return gap * 100.0 + plain;
}

struct Recorded {
  std::string name;
  std::vector<RecordedFrame> frames;
};

Recorded recordSeed(const Config& config, const EvalDetectionOptions& o, unsigned seed,
                    const GlobalOptions& global) {
  synth::Scene scene = synth::makeScene(o.scene, seed);
  auto poses = synth::makeCameraPath(scene, synth::pathKindFromName(scene.rig.default_path),
                                     o.frames, seed, config.synth.path);
  synth::SynthSource source(std::move(scene), std::move(poses), config.synth, seed);
  Pipeline pipeline(config);
  Recorded r{o.scene + " seed " + std::to_string(seed), {}};
  ProgressBar bar("record " + r.name, source.size(), global.quiet);
  r.frames = recordSequence(
      source, pipeline, synthSourceTruth(source, o.eval), [&bar] { bar.tick(); },
      config.label_learning.border_margin);
  bar.finish();
  if (o.waive_consistency) waiveConsistency(r.frames);
  return r;
}

Recorded recordFolder(const Config& config, const EvalDetectionOptions& o, const std::string& dir,
                      const GlobalOptions& global) {
  synth::GroundTruthReader reader(dir);
  auto source = openSource(dir, SourceOptions{});
  Pipeline pipeline(config);
  Recorded r{dir, {}};
  ProgressBar bar("record " + dir, source->size(), global.quiet);
  r.frames = recordSequence(
      *source, pipeline, synthFolderTruth(reader, o.eval), [&bar] { bar.tick(); },
      config.label_learning.border_margin);
  bar.finish();
  if (o.waive_consistency) waiveConsistency(r.frames);
  return r;
}

std::vector<Recorded> recordAll(const Config& config, const EvalDetectionOptions& o,
                                const std::vector<unsigned>& seeds,
                                const std::vector<std::string>& dirs, const GlobalOptions& g) {
  std::vector<Recorded> out;
  if (!dirs.empty()) {
    for (const std::string& d : dirs) out.push_back(recordFolder(config, o, d, g));
  } else {
    for (unsigned s : seeds) out.push_back(recordSeed(config, o, s, g));
  }
  return out;
}

// The one learner from ground truth (as `learn --from-labels`) on each recorded sequence.
std::vector<LearningRun> learnRecorded(const Recorded& s, const Config& config) {
  return learnFromTruth(s.frames, kCategories, config.label_learning, config.learner,
                        config.matcher.sigma, s.name);
}

std::vector<LearningRun> learnAll(const std::vector<Recorded>& seqs, const Config& config) {
  std::vector<LearningRun> runs;
  for (const Recorded& s : seqs) {
    auto r = learnRecorded(s, config);
    runs.insert(runs.end(), std::make_move_iterator(r.begin()), std::make_move_iterator(r.end()));
  }
  return runs;
}

std::map<std::string, CategoryCounts> scoreAll(const std::vector<Recorded>& seqs,
                                               const TemplateStore& store,
                                               const MatcherParams& matcher,
                                               const DetectionEvalParams& eval) {
  std::vector<std::map<std::string, CategoryCounts>> parts;
  for (const Recorded& s : seqs) parts.push_back(scoreRecorded(s.frames, store, matcher, eval));
  return sum(parts);
}

// Grid search on the training sequences only, leave one out: the templates learned on all
// training sequences but one are scored on that one, summed over the sequences (so each store
// has nearly as many templates as the final one learned on all); with one training sequence,
// its templates are scored on itself.
MatcherParams tune(const std::vector<Recorded>& train, const EvalDetectionOptions& o,
                   const Config& config, int per_category, bool global_quiet, nlohmann::json& log,
                   nlohmann::json& chosen) {
  const MatcherParams& base = config.matcher;
  std::vector<std::vector<LearningRun>> runs_of;
  for (const Recorded& s : train) runs_of.push_back(learnRecorded(s, config));
  std::vector<TemplateStore> store_without;  // [h]: learned on every training sequence but h
  for (std::size_t held_out = 0; held_out < train.size(); ++held_out) {
    std::vector<LearningRun> runs;
    for (std::size_t s = 0; s < train.size(); ++s) {
      if (s != held_out || train.size() == 1)
        runs.insert(runs.end(), runs_of[s].begin(), runs_of[s].end());
    }
    store_without.push_back(storeFromRuns(runs, config.label_learning.min_samples, per_category));
  }
  MatcherParams best = base;
  best.category_sigma.clear();
  double best_score = 1e300;
  std::map<std::string, double> best_of;  // per category: the best term of the objective
  for (double scale : {1.0, 2.0, 3.0, 5.0, 8.0}) {
    for (double floors : {1.0, 2.0, 3.0, 5.0, 8.0}) {
      for (int use = 0b00; use <= 0b11; ++use) {
        const bool use_val = (use & 1) == 0, use_hue = (use & 2) == 0;
        MatcherParams m = base;
        m.category_sigma.clear();  // one grid point for every category
        m.sigma = scaledFloors(base.sigma, floors);
        m.sigma.sigma_scale = scale;
        m.sigma.use_val = use_val;
        m.sigma.use_hue = use_hue;
        std::vector<std::map<std::string, CategoryCounts>> parts;
        for (std::size_t held_out = 0; held_out < train.size(); ++held_out) {
          parts.push_back(
              scoreRecorded(train[held_out].frames, store_without[held_out], m, o.eval));
        }
        const auto counts = sum(parts);
        const double score = objective(counts);
        log.push_back({{"sigma_scale", scale},
                       {"floor_factor", floors},
                       {"use_val", use_val},
                       {"use_hue", use_hue},
                       {"objective", score},
                       {"table", countsToJson(counts)}});
        if (!global_quiet) {  // the grid, for docs/detection.md
          std::fprintf(stderr,
                       "tune sigma_scale %.1f floors x%.1f use_val %d use_hue %d: objective %.2f |",
                       scale, floors, use_val, use_hue, score);
          for (const std::string& name : kCategories) {
            const auto it = counts.find(name);
            if (it != counts.end())
              std::fprintf(stderr, " %s %s/%s", name.c_str(), rate(it->second.fpRate()).c_str(),
                           rate(it->second.fnRate()).c_str());
          }
          std::fprintf(stderr, "\n");
        }
        if (score < best_score) {
          best_score = score;
          best.sigma = m.sigma;
        }
        for (const std::string& name : kCategories) {  // the same grid, chosen per category
          const auto it = counts.find(name);
          const double term =
              objective({{name, it == counts.end() ? CategoryCounts{} : it->second}});
          const auto old = best_of.find(name);
          if (old == best_of.end() || term < old->second) {
            best_of[name] = term;
            best.category_sigma[name] = m.sigma;
            chosen[name] = {{"sigma_scale", scale},
                            {"floor_factor", floors},
                            {"use_val", use_val},
                            {"use_hue", use_hue},
                            {"objective", term}};
          }
        }
      }
    }
  }
  return best;
}

// The config with --sigma-scale / --floor-factor applied.
Config evalConfig(const EvalDetectionOptions& o, const GlobalOptions& global) {
  Config config = loadCommandConfig(global);
  std::vector<TemplateParams*> all = {&config.matcher.sigma};
  for (auto& [name, sigma] : config.matcher.category_sigma) all.push_back(&sigma);
  for (TemplateParams* sigma : all) {
    if (o.floor_factor > 0) *sigma = scaledFloors(*sigma, o.floor_factor);
    if (o.sigma_scale > 0) sigma->sigma_scale = o.sigma_scale;
  }
  if (o.max_segments > 0) config.label_learning.max_segments = o.max_segments;
  if (o.min_samples > 0) config.label_learning.min_samples = o.min_samples;
  return config;
}

void runSynthetic(const EvalDetectionOptions& o, const GlobalOptions& global) {
  const Config config = evalConfig(o, global);
  const auto train = recordAll(config, o, o.train_seeds, o.train_dirs, global);
  const auto test = recordAll(config, o, o.test_seeds, o.test_dirs, global);
  nlohmann::json report = {{"scene", o.scene},
                           {"frames_per_sequence", o.frames},
                           {"consistency_waived", o.waive_consistency}};
  for (const Recorded& r : train) report["train"].push_back(r.name);
  for (const Recorded& r : test) report["test"].push_back(r.name);
  const std::vector<LearningRun> runs = learnAll(train, config);
  std::map<std::string, int> runs_per_category;
  for (const LearningRun& r : runs) ++runs_per_category[r.category];
  report["learning_runs"] = runs_per_category;
  for (const auto& [label, per_category] : std::vector<std::pair<std::string, int>>{
           {"one", 1}, {"several", config.label_learning.max_templates}}) {
    MatcherParams matcher = config.matcher;
    if (o.tune) {
      nlohmann::json log = nlohmann::json::array(), chosen = nlohmann::json::object();
      matcher = tune(train, o, config, per_category, global.json, log, chosen);
      report["tuning"][label] = {{"chosen", matcher.sigma},
                                 {"chosen_per_category", chosen},
                                 {"category_sigma", matcher.category_sigma},
                                 {"grid", log}};
      if (!global.json) {
        std::printf("\nσ chosen per category on the training sequences (%s per category):\n",
                    label.c_str());
        for (const auto& [name, point] : chosen.items())
          std::printf("  %s: %s\n", name.c_str(), point.dump().c_str());
      }
    }
    const TemplateStore store =
        storeFromRuns(runs, config.label_learning.min_samples, per_category);
    if (per_category == 0 && !o.store_out.empty()) saveTemplateStore(store, o.store_out);
    const auto counts = scoreAll(test, store, matcher, o.eval);
    report["templates"][label] = {{"templates", store.templateCount()},
                                  {"table", countsToJson(counts)}};
    if (!global.json) {
      std::string title = "Table 6.3, synthetic: " + std::to_string(store.templateCount()) +
                          " templates (" + label + " per category), learned on";
      for (const Recorded& r : train) title += " " + r.name + ";";
      title += " tested on";
      for (const Recorded& r : test) title += " " + r.name + ";";
      if (o.tune) title += " σ tuned on the training sequences";
      if (o.waive_consistency) title += " [consistency waived]";
      printTable(title, counts, kCategories);
    }
  }
  if (global.json) std::cout << toJsonText(report, 2) << '\n';
}

void runCabinet(const EvalDetectionOptions& o, const GlobalOptions& global) {
  const Config config = evalConfig(o, global);
  const fs::path dir(o.cabinet);
  SourceOptions so;
  so.format = "pattern";
  so.color_pattern = "raw_imgs/%04d_rgb_raw.jpg";  // relative to the folder
  so.depth_pattern = "depth_imgs/%04d_depth_raw.png";
  so.depth_scale = 5000;
  if (!o.no_poses) so.poses_file = "truth_cam_poses.txt";
  so.intrinsics = std::array<double, 4>{535.4, 539.2, 320.1, 247.6};
  auto source = openSource(dir.string(), so);
  const int n = static_cast<int>(source->size().value_or(0));
  if (n < 2) throw Error(dir.string(), "fewer than 2 frames");
  const std::vector<cv::Rect> boxes = readCubeSlamBoxes(
      FrameNumberPattern::escaped((dir / "filter_2d_obj_txts").string()) + "/%04d_yolo2_0.15.txt",
      n);
  const SelectionEvalParams& sp = o.selection;
  checkSelectionSplit(sp, n, dir.string());
  // The selection: --select-box, else the selection frame's dataset box (as `learn --select-box`).
  const cv::Rect select_box =
      o.select_box ? *o.select_box : boxes[static_cast<std::size_t>(sp.selection_frame)];
  if (select_box.empty())
    throw Error(dir.string(), "frame " + std::to_string(sp.selection_frame) +
                                  " has no 2-D box to select (give --select-box)");
  Pipeline pipeline(config);
  std::vector<int> labels;
  ProgressBar bar("record cabinet", source->size(), global.quiet);
  auto frames = recordSequence(
      *source, pipeline,
      [&boxes](const RgbdFrame& f) {
        const std::size_t i = static_cast<std::size_t>(f.index);
        return boxTruth(i < boxes.size() ? boxes[i] : cv::Rect(), f.color.size(), "file_cabinet");
      },
      [&bar] { bar.tick(); }, config.label_learning.border_margin,
      [&](const RgbdFrame& f, const PipelineResult& r) {
        if (f.index == sp.selection_frame)
          labels = selectBoxToLearn(r.segmentation, select_box, config, dir.string());
      });
  bar.finish();
  if (o.waive_consistency) waiveConsistency(frames);
  const SelectionEval e =
      evaluateSelection(frames, labels, "file_cabinet", config, sp, o.eval, "tum-fr3-cabinet");
  const LearningRun& run = e.run;
  const std::string box_text = std::to_string(select_box.x) + "," + std::to_string(select_box.y) +
                               "," + std::to_string(select_box.width) + "," +
                               std::to_string(select_box.height);
  nlohmann::json report = {{"input", dir.string()},
                           {"frames", n},
                           {"consistency_waived", o.waive_consistency},
                           {"poses", !o.no_poses},
                           {"selection", {{"frame", run.selection_frame}, {"box", box_text}}},
                           {"learned",
                            {{"frames", {run.selection_frame, run.last_frame}},
                             {"selected", run.labels.size()},
                             {"dropped", run.dropped_segments},
                             {"segments", run.learned.segmentCount()},
                             {"samples", run.learned.samples()},
                             {"reassociations", run.reassociations},
                             {"stop_reason", run.stop_reason}}},
                           {"test_frames", {e.first_test, e.last_test}},
                           {"unlabelled_frames_left_out", e.unlabelled}};
  const std::string learned_text = "learned on frames " + std::to_string(run.selection_frame) +
                                   "-" + std::to_string(run.last_frame) + " (box " + box_text +
                                   " on frame " + std::to_string(run.selection_frame) + ": " +
                                   std::to_string(run.learned.segmentCount()) + " segment(s), " +
                                   std::to_string(run.learned.samples()) +
                                   " samples; stopped: " + run.stop_reason + ")";
  if (!e.learned) {
    report["error"] = "learning gave no template (no sample)";
    if (global.json)
      std::cout << toJsonText(report, 2) << '\n';
    else
      std::printf("cabinet: %s: no template\n", learned_text.c_str());
    return;
  }
  if (!o.store_out.empty()) {
    TemplateStore store;
    store.category("file_cabinet").templates.push_back(run.learned);
    saveTemplateStore(store, o.store_out);
  }
  report["table"] = countsToJson(e.counts);
  if (global.json) {
    std::cout << toJsonText(report, 2) << '\n';
    return;
  }
  std::string left_out;
  for (int f : e.unlabelled) left_out += (left_out.empty() ? "" : ", ") + std::to_string(f);
  printTable("Table 6.3, real: tum-fr3-cabinet-cubeslam, " + learned_text + ", tested on frames " +
                 std::to_string(e.first_test) + "-" + std::to_string(e.last_test) +
                 (left_out.empty() ? "" : " without the frames with no box (" + left_out + ")") +
                 (o.waive_consistency ? " [consistency waived]" : "") +
                 (o.no_poses ? " [no poses]" : ""),
             e.counts, {"file_cabinet"});
  const auto it = e.counts.find("file_cabinet");
  const CategoryCounts c = it == e.counts.end() ? CategoryCounts{} : it->second;
  std::printf(
      "true detections vs the 2-D box: mean mask IoU %.2f, mean bounding-box IoU %.2f (%lld)\n",
      c.meanMaskIou(), c.meanBoxIou(), static_cast<long long>(c.iou_detections));
}

// Scores a `segcat detect` output folder (frames.jsonl + objects/) against a synthetic folder.
void runScore(const EvalDetectionOptions& o, const GlobalOptions& global) {
  const fs::path out(o.detections);
  synth::GroundTruthReader reader(o.truth);
  const std::vector<DetectedFrame> records = readDetectedFrames(out / "frames.jsonl");
  auto source = openSource(o.truth, SourceOptions{});
  DetectionScorer scorer(o.eval);
  RgbdFrame frame;
  bool have_frame = false;
  for (const DetectedFrame& rec : records) {
    const int index = rec.frame;
    // The depth of the same frame decides "in range".
    while (!have_frame || frame.index < index) {
      if (!source->next(frame)) throw Error(o.truth, "has no frame " + std::to_string(index));
      have_frame = true;
    }
    if (frame.index != index) throw Error(o.truth, "has no frame " + std::to_string(index));
    const synth::SynthGroundTruth g = reader.read(static_cast<std::size_t>(index));
    const fs::path mask_path = out / "objects" / frameFileName(index);
    const cv::Mat objects = fs::exists(mask_path) ? readLabelImage(mask_path)
                                                  : cv::Mat(g.instances.size(), CV_32S, 0.0);
    const auto truth = synthTruthObjects(g.instances, frame.depth, g.objects, g.world_from_camera,
                                         frame.intrinsics, o.eval);
    scorer.addFrame(truth, g.instances, objects, rec.categories);
  }
  if (global.json) {
    nlohmann::json table = countsToJson(scorer.counts());
    for (auto& [name, row] : table.items()) {  // masks alone do not show consistency
      row["objects_trackable"] = nullptr;
      row.erase("missed_trackable");
    }
    std::cout << nlohmann::json{{"detections", out.string()},
                                {"truth", o.truth},
                                {"frames", scorer.frames()},
                                {"table", table}}
                     .dump(2)
              << '\n';
    return;
  }
  printTable("Table 6.3: " + out.string() + " against " + o.truth + " (" +
                 std::to_string(scorer.frames()) + " frames)",
             scorer.counts(), kCategories, false);
}

}  // namespace

void addEvalDetectionCommand(CLI::App& eval, GlobalOptions& global) {
  auto o = std::make_shared<EvalDetectionOptions>();
  auto* cmd = eval.add_subcommand(
      "detection",
      "thesis Table 6.3: FP/FN rates per category (synthetic, real cabinet, or a "
      "detect output folder)");
  cmd->add_option("--train-seeds", o->train_seeds, "synthetic training seeds")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--test-seeds", o->test_seeds, "synthetic test seeds")->delimiter(',');
  cmd->add_option("--train", o->train_dirs,
                  "written synthetic training folders (instead of seeds)");
  cmd->add_option("--test", o->test_dirs, "written synthetic test folders (instead of seeds)");
  cmd->add_option("--frames", o->frames, "frames per rendered sequence")
      ->check(inRange(1, 1 << 30));
  cmd->add_option("--scene", o->scene, "synthetic preset");
  cmd->add_flag("--tune", o->tune, "choose σ scale and floors on the training sequences");
  cmd->add_option("--store-out", o->store_out,
                  "write the learned store (several templates; cabinet: the learned template)");
  cmd->add_option("--cabinet", o->cabinet, "tum-fr3-cabinet-cubeslam folder: real mode");
  cmd->add_option("--learn-frames", o->selection.learn_frames,
                  "cabinet: learning uses frames 0..N-1, detection is scored on the later ones")
      ->check(inRange(1, 1 << 30))
      ->capture_default_str();
  cmd->add_option("--select-frame", o->selection.selection_frame, "cabinet: frame of the selection")
      ->check(inRange(0, 1 << 30))
      ->capture_default_str();
  cmd->add_option_function<std::vector<int>>(
         "--select-box",
         [o](const std::vector<int>& b) {
           if (b.size() != 4) throw CLI::ValidationError("--select-box", "expected x,y,w,h");
           o->select_box = cv::Rect(b[0], b[1], b[2], b[3]);
         },
         "cabinet: x,y,w,h selection box (0-based; default: the selection frame's 2-D box)")
      ->delimiter(',');
  cmd->add_flag("--no-poses", o->no_poses,
                "cabinet: ignore the dataset's camera poses (tracker and learner without them)");
  cmd->add_flag("--score-unlabelled", o->selection.score_unlabelled,
                "cabinet: also score frames without a 2-D box (every detection there is false)");
  cmd->add_option("--detections", o->detections, "score this `segcat detect` output folder");
  cmd->add_option("--truth", o->truth, "synthetic folder with the ground truth of --detections");
  cmd->add_flag("--waive-consistency", o->waive_consistency,
                "ablation: every segment counts as consistent (learning and matching)");
  cmd->add_option("--sigma-scale", o->sigma_scale, "override the matcher's sigma_scale");
  cmd->add_option("--floor-factor", o->floor_factor, "multiply the matcher's σ floors");
  cmd->add_option("--min-pixels", o->eval.min_pixels, "in view: visible GT pixels at least");
  cmd->add_option("--max-range", o->eval.max_range, "in range: depth at most (m)");
  cmd->add_option("--max-segments", o->max_segments,
                  "learning: STs per template (label_learning.max_segments)");
  cmd->add_option("--min-samples", o->min_samples,
                  "learning: fewest samples of a template (label_learning.min_samples)");
  cmd->add_option("--config", global.config_file, "load parameters from this JSON file");
  addMotionOption(*cmd, global);
  cmd->add_flag("--quiet", global.quiet, "no progress bar");
  cmd->add_flag("--json", global.json, "print the report as JSON");
  cmd->callback([o, &global] {
    if (!o->detections.empty() || !o->truth.empty()) {
      if (o->detections.empty() || o->truth.empty())
        throw Error("eval detection", "--detections and --truth go together");
      runScore(*o, global);
    } else if (!o->cabinet.empty()) {
      runCabinet(*o, global);
    } else {
      runSynthetic(*o, global);
    }
  });
}

}  // namespace segcat::cli
