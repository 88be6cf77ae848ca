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
    : segmenter_(segmenter),
      features_(features),
      tracker_(tracker),
      motion_(motion),
      matcher_params_(matcher) {}

void Pipeline::setTemplates(const TemplateStore& store) {
  matcher_.emplace(store, matcher_params_);
}

const PipelineResult& Pipeline::process(const RgbdFrame& frame) {
  const auto start = Clock::now();
  segmenter_.segment(frame, result_.segmentation);
  const auto segmented = Clock::now();
  features_.extract(frame, result_.segmentation, result_.sfvs);
  const auto extracted = Clock::now();
  result_.motion = FrameMotion{};
  auto moved = extracted;
  if (result_.segmentation.labels.empty()) {
    result_.tracked.segments.clear();  // an empty frame: nothing to track
    motion_.reset();
  } else if (!motion_.enabled()) {
    tracker_.track(result_.segmentation, result_.sfvs, result_.tracked);
  } else {
    result_.motion = motion_.estimate(frame);
    moved = Clock::now();
    tracker_.track(result_.segmentation, result_.sfvs, frame.depth, frame.intrinsics,
                   result_.motion.current_from_previous, result_.tracked);
  }
  const auto tracked = Clock::now();
  if (matcher_) {
    matchCandidates(result_, result_.candidates);
    result_.detections = matcher_->match(result_.candidates, frame.world_from_camera);
    matcher_->drawObjectMask(result_.segmentation.labels, result_.objects);
  } else {
    result_.candidates.clear();
    result_.detections = {};
    result_.objects.create(result_.segmentation.labels.size(), CV_16U);
    result_.objects.setTo(0);
  }
  const auto matched = Clock::now();
  using Ms = std::chrono::duration<double, std::milli>;
  result_.timing_ms.segment = Ms(segmented - start).count();
  result_.timing_ms.features = Ms(extracted - segmented).count();
  result_.timing_ms.motion = Ms(moved - extracted).count();
  result_.timing_ms.track = Ms(tracked - moved).count();
  result_.timing_ms.match = matcher_ ? Ms(matched - tracked).count() : 0.0;
  result_.timing_ms.total = msSince(start);
  return result_;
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
  return {{"length", round(f.length, 4)},
          {"width", round(f.width, 4)},
          {"area", round(f.area, 5)},
          {"flatness", round(f.flatness, 6)},
          {"elongation", round(f.elongation, 5)},
          {"hsv", {f.hue, f.sat, f.val}},
          {"normal", vec(f.normal, 5)},
          {"centroid", vec(f.centroid, 4)}};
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
