// `segcat eval consistency` (thesis Table 6.1) and `segcat eval tracking` (Table 6.2 and the
// pose-warped track ID survival of SPEC §8), registered under the `eval` parent command.
#include "commands.hpp"
#include "progress.hpp"
#include "segcat/config.hpp"
#include "segcat/io.hpp"
#include "segcat/output.hpp"
#include "segcat/pipeline.hpp"
#include "segcat/tracking_eval.hpp"

#include <cstdio>
#include <deque>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

namespace segcat::cli {
namespace {

namespace fs = std::filesystem;

struct EvalOptions {
  std::string input;
  SourceOptions source;
  std::string gt_pattern;  // frame-number pattern (%06d) of ground-truth instance PNGs
  std::vector<int> offsets;
  int starts = 25;
  int warmup = 10;
  int min_pixels = 1;
  double min_object_iou = 0.5;
  bool all_segments = false;  // Table 6.1 against every segment of j, not only consistent ones
  std::string pairing = "overlap";  // "overlap" or "size": JaccardPairing
  double long_m = 0.3;
  int min_part_pixels = 500;
};

// The ground-truth instance image of frame `index`, or an empty Mat without a pattern.
cv::Mat groundTruth(const EvalOptions& o, const FrameNumberPattern& pattern, int index) {
  if (pattern.empty()) return {};
  fs::path path(pattern.format(index));
  if (path.is_relative()) {
    const fs::path base =
        fs::is_directory(o.input) ? fs::path(o.input) : fs::path(o.input).parent_path();
    path = base / path;
  }
  return readLabelImage(path);
}

// A (weighted) mean; n counts the values.
struct Mean {
  double sum = 0, weight = 0;
  std::int64_t n = 0;
  void add(double v, double w = 1.0) {
    sum += w * v;
    weight += w;
    ++n;
  }
  double value() const { return weight > 0 ? sum / weight : 0.0; }
  nlohmann::json json() const {
    return n ? nlohmann::json(std::round(value() * 1e4) / 1e4) : nlohmann::json(nullptr);
  }
};

std::string cell(const Mean& m) {
  if (m.n == 0) return "   -  ";
  std::ostringstream s;
  s << std::fixed << std::setprecision(3) << m.value();
  return s.str();
}

void runConsistency(const EvalOptions& o, const GlobalOptions& global) {
  const FrameNumberPattern gt_pattern = o.gt_pattern.empty()
                                            ? FrameNumberPattern()
                                            : FrameNumberPattern(o.gt_pattern, "--gt-pattern");
  const Config config = loadCommandConfig(global);
  auto source = openSource(o.input, o.source);
  Pipeline pipeline(config);
  int max_offset = 0;
  for (int k : o.offsets) max_offset = std::max(max_offset, k);
  // Start frames: evenly over the frames that have the largest offset still inside the sequence
  // (if the length is known), after a warm-up that lets the tracker declare consistency.
  const std::optional<std::size_t> size = source->size();
  std::vector<int> starts;
  if (size) {
    const int n = static_cast<int>(*size);
    int warm = std::min(o.warmup, std::max(n - 2, 0));
    int last = n - 1 - max_offset;
    if (last < warm) last = n - 2;  // short sequence: the offsets that fit
    for (int s = 0; s < o.starts && last >= warm; ++s) {
      const int i = o.starts == 1 ? warm : warm + (last - warm) * s / std::max(o.starts - 1, 1);
      if (starts.empty() || starts.back() != i) starts.push_back(i);
    }
  } else {
    for (int s = 0; s < o.starts; ++s) starts.push_back(o.warmup + s * std::max(max_offset, 1));
  }
  const JaccardPairing pairing =
      o.pairing == "size" ? JaccardPairing::largest_segment : JaccardPairing::most_overlap;
  struct Start {
    int frame;
    cv::Mat labels;
    std::vector<int> pixels;         // per segment of frame i
    std::vector<bool> consistent;    // per segment of frame i, as the tracker said in frame i
    std::vector<int> object_labels;  // our segment standing for each GT object
  };
  std::deque<Start> kept;
  // Per offset: mean over segments of i, the same weighted by their pixels, the mean over the
  // segments of i that were consistent, the GT objects.
  std::map<int, Mean> all, weighted, consistent_i, objects;
  Mean object_iou, segments_per_start, consistent_share;
  ProgressBar bar("eval consistency", size, global.quiet);
  RgbdFrame frame;
  int index = 0;
  std::size_t next_start = 0;
  while (source->next(frame)) {
    const PipelineResult& r = pipeline.process(frame);
    std::vector<bool> consistent(r.tracked.segments.size());
    for (std::size_t s = 0; s < consistent.size(); ++s) {
      consistent[s] = o.all_segments || r.tracked.segments[s].consistent;
    }
    for (const Start& st : kept) {
      const int k = index - st.frame;
      if (std::find(o.offsets.begin(), o.offsets.end(), k) == o.offsets.end()) continue;
      // One value per segment of i (every label of a segmentation has pixels).
      const std::vector<double> js =
          segmentJaccard(st.labels, r.segmentation.labels, consistent, 1, pairing);
      if (js.size() != st.pixels.size()) throw Error(o.input, "segment labels are not 1..S");
      for (std::size_t s = 0; s < js.size(); ++s) {
        if (st.pixels[s] < o.min_pixels) continue;
        all[k].add(js[s]);
        weighted[k].add(js[s], st.pixels[s]);
        if (st.consistent[s]) consistent_i[k].add(js[s]);
      }
      for (int label : st.object_labels) {
        if (label > 0)
          objects[k].add(
              segmentJaccardOf(label, st.labels, r.segmentation.labels, consistent, pairing));
      }
    }
    while (!kept.empty() && index - kept.front().frame >= max_offset) kept.pop_front();
    if (next_start < starts.size() && starts[next_start] == index) {
      Start st{index, r.segmentation.labels.clone(), {}, {}, {}};
      for (std::size_t s = 0; s < r.tracked.segments.size(); ++s) {
        st.pixels.push_back(r.segmentation.segments[s].pixels);
        st.consistent.push_back(r.tracked.segments[s].consistent);
        consistent_share.add(r.tracked.segments[s].consistent ? 1.0 : 0.0);
      }
      segments_per_start.add(static_cast<double>(r.tracked.segments.size()));
      const cv::Mat gt = groundTruth(o, gt_pattern, frame.index);
      if (!gt.empty()) {
        const ObjectSegments picks = objectSegments(r.segmentation.labels, gt, o.min_object_iou);
        st.object_labels = picks.best_label;
        for (std::size_t k = 0; k < picks.best_label.size(); ++k) {
          if (picks.best_label[k] > 0) object_iou.add(picks.iou[k]);
        }
      }
      kept.push_back(std::move(st));
      ++next_start;
    }
    ++index;
    bar.tick();
  }
  bar.finish();
  if (index == 0) throw Error(o.input, "no frames");
  nlohmann::json report = {{"input", source->name()},
                           {"frames", index},
                           {"starts", starts.size()},
                           {"against", o.all_segments ? "all segments" : "consistent segments"},
                           {"pairing", o.pairing},
                           {"segments_per_start_frame", segments_per_start.json()},
                           {"consistent_share_at_start", consistent_share.json()}};
  for (int k : o.offsets) {
    report["all_segments"]["+" + std::to_string(k)] = all[k].json();
    report["segments_compared"]["+" + std::to_string(k)] = all[k].n;
    report["pixel_weighted"]["+" + std::to_string(k)] = weighted[k].json();
    report["consistent_in_i"]["+" + std::to_string(k)] = consistent_i[k].json();
    report["consistent_in_i_compared"]["+" + std::to_string(k)] = consistent_i[k].n;
    if (!o.gt_pattern.empty()) {
      report["objects"]["+" + std::to_string(k)] = objects[k].json();
      report["objects_compared"]["+" + std::to_string(k)] = objects[k].n;
    }
  }
  if (!o.gt_pattern.empty()) report["object_pick_iou"] = object_iou.json();
  if (global.json) {
    std::cout << toJsonText(report, 2) << '\n';
    return;
  }
  std::cout << "Table 6.1 (Jaccard of segments, frame i vs i+k) on " << source->name() << ": "
            << index << " frames, " << starts.size() << " start frames, against "
            << report["against"].get<std::string>() << ", " << cell(segments_per_start)
            << " segments per start frame (" << cell(consistent_share) << " consistent)\n"
            << "  k     all segments (n)   pixel-weighted   consistent in i (n)";
  if (!o.gt_pattern.empty()) std::cout << "   objects (n)";
  std::cout << '\n';
  for (int k : o.offsets) {
    std::cout << "  +" << std::left << std::setw(4) << k << "  " << cell(all[k]) << " (" << all[k].n
              << ")   " << cell(weighted[k]) << "   " << cell(consistent_i[k]) << " ("
              << consistent_i[k].n << ")";
    if (!o.gt_pattern.empty())
      std::cout << "   " << cell(objects[k]) << " (" << objects[k].n << ")";
    std::cout << '\n';
  }
}

void runTracking(const EvalOptions& o, const GlobalOptions& global) {
  const FrameNumberPattern gt_pattern = o.gt_pattern.empty()
                                            ? FrameNumberPattern()
                                            : FrameNumberPattern(o.gt_pattern, "--gt-pattern");
  const Config config = loadCommandConfig(global);
  auto source = openSource(o.input, o.source);
  Pipeline pipeline(config);
  FeatureExtractor gt_features(config.features);
  int max_offset = 0;
  for (int k : o.offsets) max_offset = std::max(max_offset, k);
  std::deque<TrackedView> views;     // the last max_offset frames
  std::map<int, WarpSurvival> warp;  // summed per offset
  // Per ground-truth part: last dominant ID, changes, frames seen, longest extent.
  struct Part {
    std::int64_t last_id = 0;
    int changes = 0, frames = 0;
    float length = 0;
  };
  std::map<int, Part> parts;
  ProgressBar bar("eval tracking", source->size(), global.quiet);
  RgbdFrame frame;
  int index = 0, posed = 0;
  double first_time = 0, last_time = 0;
  std::vector<SegmentFeatureVector> part_sfvs;
  MotionTally motion;
  while (source->next(frame)) {
    const PipelineResult& r = pipeline.process(frame);
    motion.add(r.motion);
    if (index == 0) first_time = frame.timestamp;
    last_time = frame.timestamp;
    TrackedView view;
    view.labels = r.segmentation.labels.clone();
    view.depth = frame.depth.clone();
    view.intrinsics = frame.intrinsics;
    for (std::size_t s = 0; s < r.tracked.segments.size(); ++s) {
      view.ids.push_back(r.tracked.segments[s].id);
      view.consistent.push_back(r.tracked.segments[s].consistent);
      view.length.push_back(r.sfvs[s].length);
    }
    if (frame.world_from_camera) {
      ++posed;
      view.world_from_camera = *frame.world_from_camera;
      for (int k : o.offsets) {
        if (static_cast<int>(views.size()) < k) continue;
        const TrackedView& from = views[views.size() - static_cast<std::size_t>(k)];
        if (from.depth.empty()) continue;  // that frame had no pose
        warp[k] += warpSurvival(from, view, o.long_m);
      }
    } else {
      view.depth = cv::Mat();  // cannot be warped
    }
    views.push_back(std::move(view));
    if (static_cast<int>(views.size()) > max_offset) views.pop_front();

    const cv::Mat gt = groundTruth(o, gt_pattern, frame.index);
    if (!gt.empty()) {
      // The dominant track ID of every visible part; its extent from the GT mask's own SFV.
      Segmentation gt_seg;
      gt.convertTo(gt_seg.labels, CV_32S);
      double hi = 0;
      cv::minMaxLoc(gt_seg.labels, nullptr, &hi);
      gt_seg.segments.assign(static_cast<std::size_t>(hi), SegmentInfo{});
      std::vector<std::map<std::int64_t, int>> votes(static_cast<std::size_t>(hi) + 1);
      for (int y = 0; y < gt.rows; ++y) {
        const int* g = gt_seg.labels.ptr<int>(y);
        const int* l = r.segmentation.labels.ptr<int>(y);
        for (int x = 0; x < gt.cols; ++x) {
          if (g[x] <= 0) continue;
          ++gt_seg.segments[static_cast<std::size_t>(g[x]) - 1].pixels;
          if (l[x] > 0) ++votes[static_cast<std::size_t>(g[x])][r.tracked.segments[l[x] - 1].id];
        }
      }
      gt_features.extract(frame, gt_seg, part_sfvs);
      for (int k = 1; k <= static_cast<int>(hi); ++k) {
        if (gt_seg.segments[static_cast<std::size_t>(k) - 1].pixels < o.min_part_pixels) continue;
        std::int64_t best_id = 0;
        int best = 0;
        for (const auto& [id, n] : votes[static_cast<std::size_t>(k)]) {
          if (n > best) {
            best = n;
            best_id = id;
          }
        }
        if (best_id == 0) continue;
        Part& p = parts[k];
        if (p.last_id != 0 && p.last_id != best_id) ++p.changes;
        p.last_id = best_id;
        ++p.frames;
        p.length = std::max(p.length, part_sfvs[static_cast<std::size_t>(k) - 1].length);
      }
    }
    ++index;
    bar.tick();
  }
  bar.finish();
  if (index == 0) throw Error(o.input, "no frames");
  const double seconds = last_time - first_time;
  nlohmann::json report = {{"input", source->name()},
                           {"frames", index},
                           {"frames_with_pose", posed},
                           {"seconds", seconds},
                           {"motion", motion.json(config.motion)}};
  for (int k : o.offsets) {
    if (!warp.count(k)) continue;
    const WarpSurvival& w = warp[k];
    const std::string key = "+" + std::to_string(k);
    report["warp"][key] = {{"pixels_compared", w.compared},
                           {"id_unchanged_share", w.share()},
                           {"id_unchanged_share_consistent", w.shareConsistent()},
                           {"id_unchanged_share_longer_than_0.3m", w.shareLong()},
                           {"segment_id_change_rate", w.changeRate()},
                           {"segment_id_change_rate_longer_than_0.3m", w.changeRateLong()}};
    if (k == 1 && seconds > 0) {
      // Expected ID changes of one segment over the whole sequence, as Table 6.2 counts them.
      report["warp"][key]["changes_per_segment_over_sequence"] = w.changeRate() * (index - 1);
      report["warp"][key]["changes_per_segment_over_sequence_longer_than_0.3m"] =
          w.changeRateLong() * (index - 1);
    }
  }
  if (!parts.empty()) {
    Mean all, longer;
    for (const auto& [k, p] : parts) {
      all.add(p.changes);
      if (p.length > o.long_m) longer.add(p.changes);
    }
    report["parts"] = {{"count", all.n},
                       {"changes_per_part", all.json()},
                       {"count_longer_than_0.3m", longer.n},
                       {"changes_per_part_longer_than_0.3m", longer.json()}};
  }
  if (global.json) {
    std::cout << toJsonText(report, 2) << '\n';
    return;
  }
  std::cout << "Tracking on " << source->name() << ": " << index << " frames (" << posed
            << " with pose), " << std::fixed << std::setprecision(1) << seconds << " s; motion "
            << config.motion.source << ": " << motion.pose << " frames by pose, " << motion.odometry
            << " by odometry (" << motion.failed << " failed), " << motion.none << " none\n";
  const nlohmann::json warps = report.value("warp", nlohmann::json::object());
  for (const auto& [key, w] : warps.items()) {
    std::cout << std::setprecision(3) << "  warp t -> t" << key << ": ID unchanged on "
              << w["id_unchanged_share"].get<double>() << " of pixels (consistent segments "
              << w["id_unchanged_share_consistent"].get<double>() << ", longer than 0.3 m "
              << w["id_unchanged_share_longer_than_0.3m"].get<double>()
              << "); segments changing ID " << w["segment_id_change_rate"].get<double>() << '\n';
  }
  if (report.contains("parts")) {
    std::cout << "  Table 6.2: " << report["parts"]["changes_per_part"] << " ID changes per part ("
              << report["parts"]["count"] << " parts), "
              << report["parts"]["changes_per_part_longer_than_0.3m"]
              << " for parts longer than 0.3 m (" << report["parts"]["count_longer_than_0.3m"]
              << ")\n";
  }
}

void addCommonOptions(CLI::App& cmd, EvalOptions& o, GlobalOptions& global) {
  cmd.add_option("INPUT", o.input, "recording (any reader format)")->required();
  cmd.add_option("--gt-pattern", o.gt_pattern,
                 "16-bit ground-truth instance PNGs by frame index: a name with one %d or %0Nd, "
                 "relative to INPUT (e.g. 'gt/instances/%06d.png')");
  cmd.add_option("--config", global.config_file, "load parameters from this JSON file");
  addMotionOption(cmd, global);
  cmd.add_flag("--quiet", global.quiet, "no progress bar");
  cmd.add_flag("--json", global.json, "print the report as JSON");
  addSourceOptions(cmd, o.source);
}

}  // namespace

void addEvalTrackingCommands(CLI::App& eval_command, GlobalOptions& global) {
  CLI::App* eval = &eval_command;
  auto c = std::make_shared<EvalOptions>();
  c->offsets = {1, 5, 15, 30, 90};
  auto* consistency = eval->add_subcommand(
      "consistency",
      "thesis Table 6.1: Jaccard of segments between frame i and i+k (static scenes)");
  addCommonOptions(*consistency, *c, global);
  consistency->add_option("--offsets", c->offsets, "frame offsets k")
      ->delimiter(',')
      ->check(inRange(1, 1 << 20));
  consistency->add_option("--starts", c->starts, "number of start frames i")
      ->check(inRange(1, 1 << 20));
  consistency->add_option("--warmup", c->warmup, "first start frame (the tracker warms up)")
      ->check(inRange(0, 1 << 30));
  consistency->add_option("--min-pixels", c->min_pixels, "smallest segment of frame i compared")
      ->check(inRange(1, 1 << 30));
  consistency
      ->add_option("--min-object-iou", c->min_object_iou,
                   "a segment stands for a GT object when their IoU is at least this")
      ->check(inRange(0, 1));
  consistency->add_flag("--all-segments", c->all_segments,
                        "compare with every segment of frame j, not only consistent ones");
  consistency
      ->add_option("--pairing", c->pairing,
                   "segment of j compared with a segment of i: the consistent one sharing most "
                   "pixels (overlap) or the largest consistent one touching it (size)")
      ->check(CLI::IsMember({"overlap", "size"}));
  consistency->callback([c, &global] { runConsistency(*c, global); });

  auto t = std::make_shared<EvalOptions>();
  t->offsets = {1, 5};
  auto* tracking = eval->add_subcommand(
      "tracking",
      "thesis Table 6.2: track ID changes per GT part, and ID survival under pose warping");
  addCommonOptions(*tracking, *t, global);
  tracking->add_option("--offsets", t->offsets, "warp frame t into t+k")
      ->delimiter(',')
      ->check(inRange(1, 1 << 20));
  tracking
      ->add_option("--min-part-pixels", t->min_part_pixels,
                   "a GT part counts in a frame when it has this many pixels")
      ->check(inRange(1, 1 << 30));
  tracking->callback([t, &global] { runTracking(*t, global); });
}

}  // namespace segcat::cli
