// `segcat eval segmentation`: mean best IoU and object coverage on the mOSD
// test clouds (and synthetic tours) for our segmenter and the peers (OpenCV
// GraphSegmentation RGB / RGB-D, PCL organized segmentation), peers tuned on
// learn*. `segcat eval repeatability`: the segmenter's pose-warped ID agreement
// under an ideal tracker on a real moving sequence (docs/segmentation.md).
#include "commands.hpp"
#include "progress.hpp"
#include "segcat/config.hpp"
#include "segcat/eval_segmentation.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iomanip>
#include <iostream>
#include <memory>

namespace segcat::cli {
namespace {

struct EvalSegmentationOptions {
  std::string data;                     // folder with learn/ and test/
  bool tune = false;                    // also grid-search our parameters on learn*
  std::string tune_rule;                // "" tunes both rules
  bool peers = true;                    // run the peers
  std::vector<std::string> synth;       // segcat synth folders to report on as well
  std::vector<std::string> tune_synth;  // segcat synth folders added to the tuning set
  int synth_step = 1;                   // every N-th frame of the synthetic folders
  int synth_min_pixels = 500;  // synthetic objects with fewer pixels with depth are not scored
};

nlohmann::json toJson(const eval::MethodQuality& q) {
  auto score = [](const eval::QualityScore& s) {
    return nlohmann::json{{"objects", s.objects},
                          {"mean_best_iou", s.mean_best_iou},
                          {"share_iou_50", s.share_50},
                          {"share_iou_80", s.share_80}};
  };
  return {
      {"method", q.method},
      {"params", nlohmann::json::parse(q.params)},
      {"objects", score(q.objects)},
      {"with_table", score(q.with_table)},
      {"mean_coverage", q.mean_coverage},
      {"large_objects", q.large.objects ? nlohmann::json{{"objects", q.large.objects},
                                                         {"mean_best_iou", q.large.mean_best_iou},
                                                         {"mean_coverage", q.large_mean_coverage}}
                                        : nlohmann::json(nullptr)},
      {"median_ms", q.median_ms}};
}

void printRow(const eval::MethodQuality& q) {
  char large[64] = "  – |   –   |   –  ";
  if (q.large.objects) {
    std::snprintf(large, sizeof large, "%3d | %.3f | %.3f", q.large.objects, q.large.mean_best_iou,
                  q.large_mean_coverage);
  }
  std::printf("| %-44s | %3d | %.3f | %.2f | %.2f | %.3f | %.3f | %s | %8.1f |\n", q.method.c_str(),
              q.objects.objects, q.objects.mean_best_iou, q.objects.share_50, q.objects.share_80,
              q.mean_coverage, q.with_table.mean_best_iou, large, q.median_ms);
  std::fflush(stdout);
}

// One labelling method with its parameters, applied to every reported set.
struct Method {
  std::string name;
  std::string params;  // compact JSON
  std::function<void(const RgbdFrame&, cv::Mat&)> label;
};

void run(const EvalSegmentationOptions& options, const GlobalOptions& global) {
  const Config config = loadConfig(global.config_file);
  namespace fs = std::filesystem;
  auto learn = eval::loadMosdFolder((fs::path(options.data) / "learn").string(), "learn");
  const std::size_t mosd_learn = learn.size();
  for (const std::string& dir : options.tune_synth) {
    auto frames = eval::loadSynthFolder(dir, options.synth_step, options.synth_min_pixels);
    learn.insert(learn.end(), std::make_move_iterator(frames.begin()),
                 std::make_move_iterator(frames.end()));
  }
  std::vector<std::pair<std::string, std::vector<eval::LabelledFrame>>> sets;
  sets.emplace_back("mOSD test*",
                    eval::loadMosdFolder((fs::path(options.data) / "test").string(), "test"));
  for (const std::string& dir : options.synth) {
    sets.emplace_back("synth " + fs::path(dir).filename().string(),
                      eval::loadSynthFolder(dir, options.synth_step, options.synth_min_pixels));
  }
  if (!global.json) {
    std::printf("tuning set: %zu mOSD learn clouds + %zu synthetic frames\n", mosd_learn,
                learn.size() - mosd_learn);
    std::fflush(stdout);
  }

  // The methods; peers and (with --tune) ours tuned on the tuning set.
  std::vector<Method> methods;
  auto ours = [&](const SegmenterParams& p, const std::string& name) {
    auto segmenter = std::make_shared<Segmenter>(p);
    auto segmentation = std::make_shared<Segmentation>();
    methods.push_back({name, nlohmann::json(p).dump(),
                       [segmenter, segmentation](const RgbdFrame& f, cv::Mat& labels) {
                         segmenter->segment(f, *segmentation);
                         labels = segmentation->labels;
                       }});
  };
  ours(config.segmenter, "segcat (config: rule " + config.segmenter.rule + ")");
  if (options.tune) {
    for (const std::string rule : {"thesis", "felzenszwalb"}) {
      if (!options.tune_rule.empty() && options.tune_rule != rule) continue;
      const auto tuned = eval::tuneSegmenter(learn, rule, config.segmenter);
      ours(tuned.best.get<SegmenterParams>(), "segcat tuned, rule " + rule + " (tuning set " +
                                                  std::to_string(tuned.best_score).substr(0, 5) +
                                                  ")");
    }
  }
  if (options.peers) {
    auto opencv = [&](const eval::OpencvGraphParams& p, const std::string& name) {
      methods.push_back({name, nlohmann::json(p).dump(), [p](const RgbdFrame& f, cv::Mat& labels) {
                           eval::opencvGraphSegment(f, p, labels);
                         }});
    };
    opencv({}, "OpenCV GraphSegmentation RGB, defaults");
    opencv(eval::tuneOpencvGraph(learn, false).best.get<eval::OpencvGraphParams>(),
           "OpenCV GraphSegmentation RGB, tuned");
    opencv(eval::tuneOpencvGraph(learn, true).best.get<eval::OpencvGraphParams>(),
           "OpenCV GraphSegmentation RGB+depth, tuned");
    for (const std::string comparator : {"euclidean", "rgb-plane"}) {
      const auto p = eval::tunePclOrganized(learn, comparator).best.get<eval::PclOrganizedParams>();
      auto pcl = std::make_shared<eval::PclOrganizedSegmenter>(p);
      methods.push_back({"PCL OrganizedCC " + comparator + ", tuned", nlohmann::json(p).dump(),
                         [pcl](const RgbdFrame& f, cv::Mat& labels) { pcl->segment(f, labels); }});
    }
  }

  nlohmann::json out = nlohmann::json::array();
  for (const auto& [set_name, frames] : sets) {
    if (!global.json) {
      std::printf("\n%s: %zu frames\n\n", set_name.c_str(), frames.size());
      std::printf(
          "| %-44s | obj | mean best IoU | >=0.5 | >=0.8 | coverage | "
          "incl. table | large obj | "
          "large best IoU | large coverage | median ms |\n",
          "method");
      std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
    }
    for (const Method& m : methods) {
      eval::MethodQuality q = eval::measureQuality(frames, m.label);
      q.method = m.name;
      q.params = m.params;
      if (global.json) {
        auto row = toJson(q);
        row["set"] = set_name;
        out.push_back(row);
      } else {
        printRow(q);
      }
    }
  }
  if (global.json) {
    std::cout << toJsonText(out, 2) << '\n';
  } else {
    std::printf("\nparameters:\n");
    for (const Method& m : methods) std::printf("  %s: %s\n", m.name.c_str(), m.params.c_str());
  }
}

struct RepeatabilityOptions {
  std::string input;     // a moving recording with poses
  SourceOptions source;  // reader flags, --start/--count/--step
  eval::RepeatabilityParams params;
};

nlohmann::json toJson(const eval::RepeatabilityResult& r) {
  nlohmann::json j = {{"frames", r.frames}, {"segments_per_frame", r.segments_per_frame}};
  j["warp"] = nlohmann::json::object();
  for (const auto& [k, w] : r.warp) {
    j["warp"]["+" + std::to_string(k)] = {{"pixels_compared", w.compared},
                                          {"id_unchanged_share", w.share()},
                                          {"segment_id_change_rate", w.changeRate()}};
  }
  return j;
}

void printRepeatability(const eval::RepeatabilityResult& r) {
  std::cout << std::fixed << std::setprecision(1) << "  " << r.segments_per_frame
            << " segments per frame\n";
  for (const auto& [k, w] : r.warp) {
    std::cout << std::setprecision(3) << "  warp t -> t+" << k << ": ID kept on " << w.share()
              << " of " << w.compared << " pixels compared; segments changing ID " << w.changeRate()
              << '\n';
  }
}

void runRepeatability(const RepeatabilityOptions& o, const GlobalOptions& global) {
  const Config config = loadConfig(global.config_file);
  auto source = openSource(o.input, o.source);
  ProgressBar bar("eval repeatability", source->size(), global.quiet);
  const eval::RepeatabilityReport report =
      eval::measureRepeatability(*source, config.segmenter, o.params, [&bar] { bar.tick(); });
  bar.finish();
  const double ratio = report.original.segments_per_frame > 0
                           ? report.holes.segments_per_frame / report.original.segments_per_frame
                           : 0.0;
  if (global.json) {
    nlohmann::json j = toJson(report.original);
    j["input"] = source->name();
    if (o.params.holes > 0) {
      j["holes"] = toJson(report.holes);
      j["holes"]["every"] = o.params.holes;
      j["holes"]["segments_ratio"] = ratio;
    }
    std::cout << toJsonText(j, 2) << '\n';
    return;
  }
  std::cout << "Segment repeatability (ideal association) on " << source->name() << ": "
            << report.original.frames << " frames\n";
  printRepeatability(report.original);
  if (o.params.holes > 0) {
    std::cout << "With depth holes every " << o.params.holes << " px (rows and columns):\n";
    printRepeatability(report.holes);
    std::cout << std::setprecision(2) << "  segments per frame with / without holes: " << ratio
              << "\n";
  }
}

}  // namespace

void addEvalSegmentationCommand(CLI::App& eval, GlobalOptions& global) {
  auto options = std::make_shared<EvalSegmentationOptions>();
  const char* env = std::getenv("SEGCAT_SHARED_DATA");
  options->data =
      (std::filesystem::path(env ? env : "../shared/data") / "pcl-mosd-labeled").string();
  auto* cmd = eval.add_subcommand("segmentation",
                                  "mean best IoU and coverage per object on "
                                  "mOSD test*, ours vs OpenCV and PCL peers");
  cmd->add_option("--data", options->data, "mOSD folder with learn/ and test/")
      ->capture_default_str();
  cmd->add_flag("--tune", options->tune, "grid-search our T, k, A, rule on learn* as well");
  cmd->add_option("--tune-rule", options->tune_rule, "tune only this rule (thesis|felzenszwalb)");
  cmd->add_option("--synth", options->synth, "also report on these segcat synth folders");
  cmd->add_option("--tune-synth", options->tune_synth,
                  "segcat synth folders added to mOSD learn* for all tuning");
  cmd->add_option("--synth-step", options->synth_step, "every N-th synthetic frame")
      ->capture_default_str();
  cmd->add_option("--synth-min-pixels", options->synth_min_pixels,
                  "synthetic objects with fewer pixels with depth count as background")
      ->capture_default_str();
  cmd->add_flag("!--no-peers", options->peers, "skip the OpenCV and PCL peers");
  cmd->add_option("--config", global.config_file, "load parameters from this JSON file first");
  cmd->add_flag("--json", global.json, "print the results as JSON");
  cmd->callback([options, &global] { run(*options, global); });

  auto r = std::make_shared<RepeatabilityOptions>();
  auto* rep = eval.add_subcommand("repeatability",
                                  "segmenter only: pose-warped ID agreement at "
                                  "t+k under an ideal (oracle) tracker");
  rep->add_option("INPUT", r->input, "moving recording with camera poses (any reader format)")
      ->required();
  rep->add_option("--offsets", r->params.offsets, "warp frame t into t+k")
      ->delimiter(',')
      ->check(inRange(1, 1 << 20))
      ->capture_default_str();
  rep->add_option("--holes", r->params.holes,
                  "also segment every frame with depth blanked on rows and "
                  "columns every N px")
      ->check(inRange(2, 1 << 20));
  rep->add_option("--config", global.config_file, "load parameters from this JSON file first");
  rep->add_flag("--quiet", global.quiet, "no progress bar");
  rep->add_flag("--json", global.json, "print the report as JSON");
  addSourceOptions(*rep, r->source);
  rep->callback([r, &global] { runRepeatability(*r, global); });
}

}  // namespace segcat::cli
