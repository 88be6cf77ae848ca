// `segcat eval segmentation`: mean best IoU on the mOSD test clouds for our segmenter and the peers
// (OpenCV GraphSegmentation RGB / RGB-D, PCL organized segmentation), peers tuned on learn*.
#include "commands.hpp"
#include "segcat/config.hpp"
#include "segcat/eval_segmentation.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>

namespace segcat::cli {
namespace {

struct EvalSegmentationOptions {
  std::string data;       // folder with learn/ and test/
  bool tune = false;      // also grid-search our parameters on learn*
  std::string tune_rule;  // "" tunes both rules
  bool peers = true;      // run the peers
};

nlohmann::json toJson(const eval::MethodQuality& q) {
  auto score = [](const eval::QualityScore& s) {
    return nlohmann::json{{"objects", s.objects},
                          {"mean_best_iou", s.mean_best_iou},
                          {"share_iou_50", s.share_50},
                          {"share_iou_80", s.share_80}};
  };
  return {{"method", q.method},
          {"params", nlohmann::json::parse(q.params)},
          {"objects", score(q.objects)},
          {"with_table", score(q.with_table)},
          {"median_ms", q.median_ms}};
}

void printRow(const eval::MethodQuality& q) {
  std::printf("| %-44s | %3d | %.3f | %.2f | %.2f | %.3f | %8.1f |\n", q.method.c_str(),
              q.objects.objects, q.objects.mean_best_iou, q.objects.share_50, q.objects.share_80,
              q.with_table.mean_best_iou, q.median_ms);
  std::fflush(stdout);
}

void run(const EvalSegmentationOptions& options, const GlobalOptions& global) {
  const Config config = loadConfig(global.config_file);
  namespace fs = std::filesystem;
  const auto learn = eval::loadMosdFolder((fs::path(options.data) / "learn").string(), "learn");
  const auto test = eval::loadMosdFolder((fs::path(options.data) / "test").string(), "test");
  std::vector<eval::MethodQuality> rows;
  if (!global.json) {
    std::printf("mOSD: %zu learn clouds (tuning), %zu test clouds (reported)\n\n", learn.size(),
                test.size());
    std::printf("| %-44s | obj | mean best IoU | >=0.5 | >=0.8 | incl. table | median ms |\n",
                "method (test*)");
    std::printf("|---|---|---|---|---|---|---|\n");
  }
  auto add = [&](eval::MethodQuality q) {
    if (!global.json) printRow(q);
    rows.push_back(std::move(q));
  };
  add(eval::segmenterQuality(test, config.segmenter,
                             "segcat (config: rule " + config.segmenter.rule + ")"));
  if (options.tune) {
    for (const std::string rule : {"thesis", "felzenszwalb"}) {
      if (!options.tune_rule.empty() && options.tune_rule != rule) continue;
      const auto tuned = eval::tuneSegmenter(learn, rule, config.segmenter);
      add(eval::segmenterQuality(test, tuned.best.get<SegmenterParams>(),
                                 "segcat tuned on learn, rule " + rule + " (learn " +
                                     std::to_string(tuned.best_score).substr(0, 5) + ")"));
    }
  }
  if (options.peers) {
    auto opencv = [&](const eval::OpencvGraphParams& p, const std::string& name) {
      auto q = eval::measureQuality(test, [&p](const RgbdFrame& f, cv::Mat& labels) {
        eval::opencvGraphSegment(f, p, labels);
      });
      q.method = name;
      q.params = nlohmann::json(p).dump();
      add(q);
    };
    opencv({}, "OpenCV GraphSegmentation RGB, defaults");
    opencv(eval::tuneOpencvGraph(learn, false).best.get<eval::OpencvGraphParams>(),
           "OpenCV GraphSegmentation RGB, tuned on learn");
    opencv(eval::tuneOpencvGraph(learn, true).best.get<eval::OpencvGraphParams>(),
           "OpenCV GraphSegmentation RGB+depth, tuned");
    for (const std::string comparator : {"euclidean", "rgb-plane"}) {
      const auto p = eval::tunePclOrganized(learn, comparator).best.get<eval::PclOrganizedParams>();
      eval::PclOrganizedSegmenter pcl(p);
      auto q = eval::measureQuality(
          test, [&pcl](const RgbdFrame& f, cv::Mat& labels) { pcl.segment(f, labels); });
      q.method = "PCL OrganizedCC " + comparator + ", tuned";
      q.params = nlohmann::json(p).dump();
      add(q);
    }
  }
  if (global.json) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& q : rows) out.push_back(toJson(q));
    std::cout << out.dump(2) << '\n';
  } else {
    std::printf("\nparameters:\n");
    for (const auto& q : rows) std::printf("  %s: %s\n", q.method.c_str(), q.params.c_str());
  }
}

}  // namespace

void addEvalSegmentationCommand(CLI::App& eval, GlobalOptions& global) {
  auto options = std::make_shared<EvalSegmentationOptions>();
  const char* env = std::getenv("SEGCAT_SHARED_DATA");
  options->data =
      (std::filesystem::path(env ? env : "../shared/data") / "pcl-mosd-labeled").string();
  auto* cmd = eval.add_subcommand(
      "segmentation", "mean best IoU per object on mOSD test*, ours vs OpenCV and PCL peers");
  cmd->add_option("--data", options->data, "mOSD folder with learn/ and test/")
      ->capture_default_str();
  cmd->add_flag("--tune", options->tune, "grid-search our T, k, A, rule on learn* as well");
  cmd->add_option("--tune-rule", options->tune_rule, "tune only this rule (thesis|felzenszwalb)");
  cmd->add_flag("!--no-peers", options->peers, "skip the OpenCV and PCL peers");
  cmd->add_option("--config", global.config_file, "load parameters from this JSON file first");
  cmd->add_flag("--json", global.json, "print the results as JSON");
  cmd->callback([options, &global] { run(*options, global); });
}

}  // namespace segcat::cli
