#include "segcat/pipeline.hpp"

#include "segcat/output.hpp"

#include <chrono>
#include <cmath>

namespace segcat {
namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Rounded to `digits` decimals for the JSON file (dividing by an exact power of ten keeps the
// printed number short).
double round(double value, int digits) {
  const double scale = std::pow(10.0, digits);
  return std::round(value * scale) / scale;
}

}  // namespace

Pipeline::Pipeline(const Config& config)
    : Pipeline(config.segmenter, config.features, config.tracker, config.matcher, config.motion) {}

Pipeline::Pipeline(const SegmenterParams& segmenter, const FeatureParams& features,
                   const TrackerParams& tracker, const MatcherParams& matcher,
                   const MotionParams& motion)
    : segmenters_{Segmenter(segmenter), Segmenter(segmenter)},
      features_(features),
      tracker_(tracker),
      motion_(motion),
      matcher_params_(matcher) {}

void Pipeline::setTemplates(const TemplateStore& store) {
  matcher_.emplace(store, matcher_params_);
}

const PipelineResult& Pipeline::process(const RgbdFrame& frame) {
  const auto start = Clock::now();
  // The camera motion comes first: it moves the previous frame's segments into this one, as the
  // segmenter's prior and the tracker's particles. A frame without an image (or whose sizes do
  // not match, which the segmenter reports) has no motion.
  result_.motion = FrameMotion{};
  const bool image =
      !frame.color.empty() && !frame.depth.empty() && frame.color.size() == frame.depth.size();
  if (motion_.enabled() && image) {
    result_.motion = motion_.estimate(frame);
    movePriorPoints(frame);
  } else {
    prior_.clear();
  }
  const auto moved = Clock::now();
  const int k = process_next_;
  if (prepared_frame_[k] == &frame) {
    segmenters_[k].finish(frame, prepared_[k], prior_);
    std::swap(result_.segmentation, prepared_[k]);  // buffers change hands, nothing is copied
    prepared_frame_[k] = nullptr;
    process_next_ = 1 - k;
    last_segmenter_ = k;
  } else {
    segmenters_[0].segment(frame, result_.segmentation, prior_);
    last_segmenter_ = 0;
  }
  const auto segmented = Clock::now();
  features_.extract(frame, result_.segmentation, result_.sfvs);
  const auto extracted = Clock::now();
  if (result_.segmentation.labels.empty()) {
    result_.tracked.segments.clear();  // an empty frame: nothing to track
    motion_.reset();
    previous_points_.clear();
  } else if (!motion_.enabled()) {
    tracker_.track(result_.segmentation, result_.sfvs, result_.tracked);
  } else {
    tracker_.track(result_.segmentation, result_.sfvs, frame.depth, frame.intrinsics,
                   result_.motion.current_from_previous, result_.tracked);
    rememberTrackedPoints(frame);
  }
  const auto tracked = Clock::now();
  if (matcher_) {
    matchCandidates(result_, result_.candidates);
    result_.detections =
        matcher_->match(result_.candidates, frame.world_from_camera, &result_.segmentation.labels);
    matcher_->drawObjectMask(result_.segmentation.labels, result_.objects);
  } else {
    result_.candidates.clear();
    result_.detections = {};
    result_.objects.create(result_.segmentation.labels.size(), CV_16U);
    result_.objects.setTo(0);
  }
  const auto matched = Clock::now();
  using Ms = std::chrono::duration<double, std::milli>;
  result_.timing_ms.motion = Ms(moved - start).count();
  result_.timing_ms.segment = Ms(segmented - moved).count();
  result_.timing_ms.features = Ms(extracted - segmented).count();
  result_.timing_ms.track = Ms(tracked - extracted).count();
  result_.timing_ms.match = matcher_ ? Ms(matched - tracked).count() : 0.0;
  result_.timing_ms.total = msSince(start);
  return result_;
}

void Pipeline::prepare(const RgbdFrame& frame) {
  const int k = prepare_next_;
  prepared_frame_[k] = nullptr;
  segmenters_[k].prepare(frame, prepared_[k]);
  prepared_frame_[k] = &frame;
  prepare_next_ = 1 - k;
}

// One point per prior_step × prior_step block of pixels (4 at 640×480): ~19 000 points, plenty
// for a majority per segment and well under a millisecond to move.
namespace {
int priorStep(int width) {
  return std::max(1, static_cast<int>(std::lround(4.0 * width / 640.0)));
}
}  // namespace

void Pipeline::rememberTrackedPoints(const RgbdFrame& frame) {
  previous_points_.clear();
  if (!segmenters_[0].params().usesPrior()) return;
  const Intrinsics& in = frame.intrinsics;
  if (!(in.fx > 0) || !(in.fy > 0)) return;
  const cv::Mat& labels = result_.segmentation.labels;
  const int step = priorStep(labels.cols);
  for (int v = step / 2; v < labels.rows; v += step) {
    const int* l = labels.ptr<int>(v);
    const float* z = frame.depth.ptr<float>(v);
    for (int u = step / 2; u < labels.cols; u += step) {
      if (l[u] <= 0 || !(z[u] > 0.0f) || !std::isfinite(z[u])) continue;
      const float x = static_cast<float>((u - in.cx) / in.fx) * z[u];
      const float y = static_cast<float>((v - in.cy) / in.fy) * z[u];
      previous_points_.push_back(
          {Eigen::Vector3f(x, y, z[u]), result_.tracked.segments[l[u] - 1].id});
    }
  }
}

void Pipeline::movePriorPoints(const RgbdFrame& frame) {
  prior_.clear();
  if (previous_points_.empty() || !result_.motion.current_from_previous) return;
  const Intrinsics& in = frame.intrinsics;
  if (!(in.fx > 0) || !(in.fy > 0)) return;
  const Eigen::Isometry3f motion = result_.motion.current_from_previous->cast<float>();
  const TrackerParams& tp = tracker_.params();
  const auto tolerance = static_cast<float>(tp.depth_tolerance);
  const auto quadratic = static_cast<float>(tp.depth_tolerance_quadratic);
  for (const TrackedPoint& p : previous_points_) {
    const Eigen::Vector3f q = motion * p.point;
    if (!(q.z() > 0.0f)) continue;
    const double u = in.fx * q.x() / q.z() + in.cx, v = in.fy * q.y() / q.z() + in.cy;
    if (!(u >= 0 && v >= 0 && u < frame.depth.cols && v < frame.depth.rows)) continue;
    const int iu = static_cast<int>(u), iv = static_cast<int>(v);
    const float z = frame.depth.at<float>(iv, iu);
    if (!(z > 0.0f) || std::abs(z - q.z()) > std::max(tolerance, quadratic * q.z() * q.z())) {
      continue;  // occluded, or no depth to confirm it
    }
    prior_.push_back({iu, iv, p.id});
  }
}

void matchCandidates(const PipelineResult& result, std::vector<MatchCandidate>& out) {
  const auto& infos = result.segmentation.segments;
  const auto& tracked = result.tracked.segments;
  out.resize(infos.size());
  for (std::size_t i = 0; i < infos.size(); ++i) {
    MatchCandidate& c = out[i];
    c.label = static_cast<int>(i) + 1;
    c.sfv = result.sfvs[i];
    c.pixels = infos[i].pixels;
    c.touches_border = infos[i].touches_border;
    c.occluded = infos[i].occluded;
    c.box = infos[i].bbox;
    const bool has_track = i < tracked.size();
    c.consistent = has_track && tracked[i].consistent;
    c.track_id = has_track ? tracked[i].id : -1;
  }
}

nlohmann::json sfvToJson(const SegmentFeatureVector& f) {
  auto vec = [](const Eigen::Vector3f& v, int digits) {
    return nlohmann::json::array(
        {round(v.x(), digits), round(v.y(), digits), round(v.z(), digits)});
  };
  nlohmann::json j = {{"length", round(f.length, 4)},
                      {"width", round(f.width, 4)},
                      {"area", round(f.area, 5)},
                      {"flatness", round(f.flatness, 6)},
                      {"elongation", round(f.elongation, 5)},
                      {"hsv", {f.hue, f.sat, f.val}},
                      {"normal", vec(f.normal, 5)},
                      {"centroid", vec(f.centroid, 4)}};
  if (std::isfinite(f.height)) j["height"] = round(f.height, 4);
  if (std::isfinite(f.tilt)) j["tilt"] = round(f.tilt, 2);
  return j;
}

nlohmann::json segmentsToJson(const PipelineResult& result) {
  nlohmann::json segments = nlohmann::json::array();
  const auto& infos = result.segmentation.segments;
  for (std::size_t s = 0; s < infos.size(); ++s) {
    const bool tracked = s < result.tracked.segments.size();
    nlohmann::json j = {{"label", static_cast<int>(s) + 1}};
    j["id"] = tracked ? nlohmann::json(result.tracked.segments[s].id) : nlohmann::json(nullptr);
    j["consistent"] = tracked && result.tracked.segments[s].consistent;
    j["pixels"] = infos[s].pixels;
    j["touches_border"] = infos[s].touches_border;
    j["occluded"] = round(infos[s].occluded, 3);
    if (tracked) {
      j["mean_lifetime"] = round(result.tracked.segments[s].mean_lifetime, 3);
    }
    if (s < result.sfvs.size()) j["sfv"] = sfvToJson(result.sfvs[s]);
    segments.push_back(std::move(j));
  }
  return segments;
}

void drawTrackOverlay(const cv::Mat& color, const PipelineResult& result, cv::Mat& out) {
  const cv::Mat& labels = result.segmentation.labels;
  const auto& tracked = result.tracked.segments;
  std::vector<std::int64_t> ids(tracked.size() + 1, 0);
  for (std::size_t s = 0; s < tracked.size(); ++s) ids[s + 1] = tracked[s].id;
  drawLabelOverlay(color, labels, &ids, 0.5, out);
  // Inconsistent segments: half-way to red, and red diagonal hatching every 8 px.
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < labels.cols; ++x) {
      const int label = l[x];
      if (label <= 0 || static_cast<std::size_t>(label) > tracked.size()) continue;
      if (tracked[static_cast<std::size_t>(label) - 1].consistent) continue;
      if (((x + y) & 7) < 2) {
        o[x] = cv::Vec3b(0, 0, 255);
      } else {
        o[x] = cv::Vec3b(static_cast<std::uint8_t>(o[x][0] / 2),
                         static_cast<std::uint8_t>(o[x][1] / 2),
                         static_cast<std::uint8_t>(o[x][2] / 2 + 128));
      }
    }
  }
}

}  // namespace segcat
