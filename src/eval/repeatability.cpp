// Depth-hole stress frames and the segmenter's repeatability under an ideal (pose-warp) tracker.
#include "segcat/eval_segmentation.hpp"

#include <algorithm>
#include <numeric>
#include <unordered_map>

namespace segcat::eval {
namespace {

int labelCount(const cv::Mat& labels) {
  double hi = 0;
  if (!labels.empty()) cv::minMaxLoc(labels, nullptr, &hi);
  return static_cast<int>(hi);
}

}  // namespace

RgbdFrame withDepthHoles(const RgbdFrame& frame, int every) {
  if (every < 2) throw Error("depth holes", "the spacing must be >= 2 pixels");
  RgbdFrame out = frame;
  out.depth = frame.depth.clone();
  for (int y = 0; y < out.depth.rows; ++y) {
    float* z = out.depth.ptr<float>(y);
    if (y % every == 0) {
      std::fill(z, z + out.depth.cols, 0.0f);
      continue;
    }
    for (int x = 0; x < out.depth.cols; x += every) z[x] = 0.0f;
  }
  return out;
}

OracleTracker::OracleTracker(double abs_tol, double rel_tol)
    : abs_tol_(abs_tol), rel_tol_(rel_tol) {}

void OracleTracker::reset() {
  previous_ = TrackedView{};
  has_previous_ = false;
}

void OracleTracker::track(TrackedView& view) {
  if (view.labels.type() != CV_32S) throw Error("oracle tracker", "labels must be CV_32S");
  const int count = labelCount(view.labels);
  view.ids.assign(static_cast<std::size_t>(count), 0);
  std::vector<std::int64_t> size(static_cast<std::size_t>(count) + 1, 0);
  for (int y = 0; y < view.labels.rows; ++y) {
    const int* l = view.labels.ptr<int>(y);
    for (int x = 0; x < view.labels.cols; ++x) size[static_cast<std::size_t>(std::max(l[x], 0))]++;
  }
  // Votes per segment of `view`: the IDs of the previous frame's pixels warped onto it.
  std::vector<std::unordered_map<std::int64_t, int>> votes(static_cast<std::size_t>(count) + 1);
  if (has_previous_) {
    forEachWarpedPixel(previous_, view, abs_tol_, rel_tol_, [&](int a, int b) {
      ++votes[static_cast<std::size_t>(b)][previous_.ids[static_cast<std::size_t>(a) - 1]];
    });
  }
  std::vector<int> order(static_cast<std::size_t>(count));
  std::iota(order.begin(), order.end(), 1);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return size[a] > size[b]; });
  std::unordered_map<std::int64_t, bool> taken;
  for (int b : order) {
    std::int64_t best_id = 0;
    int best = 0;
    for (const auto& [id, n] : votes[static_cast<std::size_t>(b)]) {
      if (n > best || (n == best && id < best_id)) {
        best = n;
        best_id = id;
      }
    }
    std::int64_t& id = view.ids[static_cast<std::size_t>(b) - 1];
    id = best > 0 && !taken[best_id] ? best_id : next_id_++;
    taken[id] = true;
  }
  previous_ = view;
  has_previous_ = true;
}

RepeatabilityMeter::RepeatabilityMeter(RepeatabilityParams params)
    : params_(std::move(params)), oracle_(params_.abs_tol, params_.rel_tol) {
  for (int k : params_.offsets) {
    if (k < 1) throw Error("repeatability", "offsets must be >= 1");
  }
}

void RepeatabilityMeter::add(const RgbdFrame& frame, const cv::Mat& labels) {
  if (!frame.world_from_camera) {
    throw Error(frame.name, "frame has no camera pose (repeatability warps with the poses)");
  }
  if (labels.type() != CV_32S || labels.size() != frame.depth.size()) {
    throw Error(frame.name, "labels must be CV_32S of the depth's size");
  }
  TrackedView view;
  view.labels = labels.clone();
  view.depth = frame.depth.clone();
  view.intrinsics = frame.intrinsics;
  view.world_from_camera = *frame.world_from_camera;
  oracle_.track(view);
  segment_sum_ += static_cast<double>(view.ids.size());
  ++result_.frames;
  result_.segments_per_frame = segment_sum_ / result_.frames;
  int max_offset = 0;
  for (int k : params_.offsets) {
    max_offset = std::max(max_offset, k);
    if (static_cast<int>(views_.size()) < k) continue;
    const TrackedView& from = views_[views_.size() - static_cast<std::size_t>(k)];
    result_.warp[k] += warpSurvival(from, view, 0.3, 100, params_.abs_tol, params_.rel_tol);
  }
  views_.push_back(std::move(view));
  while (static_cast<int>(views_.size()) > max_offset) views_.pop_front();
}

RepeatabilityReport measureRepeatability(FrameSource& source, const SegmenterParams& segmenter,
                                         const RepeatabilityParams& params,
                                         const std::function<void()>& tick) {
  RepeatabilityReport report;
  Segmenter original(segmenter), holed(segmenter);
  Segmentation segmentation;
  RepeatabilityMeter meter(params), holes_meter(params);
  RgbdFrame frame;
  while (source.next(frame)) {
    if (!frame.world_from_camera) {
      throw Error(source.name(), "frame " + frame.name +
                                     " has no camera pose; repeatability warps with the input's "
                                     "poses (TUM groundtruth.txt, 7-Scenes *.pose.txt, --poses)");
    }
    original.segment(frame, segmentation);
    meter.add(frame, segmentation.labels);
    if (params.holes > 0) {
      const RgbdFrame with_holes = withDepthHoles(frame, params.holes);
      holed.segment(with_holes, segmentation);
      holes_meter.add(with_holes, segmentation.labels);
    }
    if (tick) tick();
  }
  if (meter.result().frames == 0) throw Error(source.name(), "no frames");
  report.original = meter.result();
  if (params.holes > 0) report.holes = holes_meter.result();
  return report;
}

}  // namespace segcat::eval
