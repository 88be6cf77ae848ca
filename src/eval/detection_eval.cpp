// Table 6.3 scoring (thesis 6.2): FP and FN rates per category. docs/detection.md.
#include "segcat/eval_detection.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

namespace segcat {

namespace json_detail {
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(DetectionEvalParams, true_min_fraction, min_pixels,
                                                min_depth_share, max_range)
}  // namespace json_detail

void to_json(nlohmann::json& j, const DetectionEvalParams& p) {
  json_detail::to_json(j, p);
}
void from_json(const nlohmann::json& j, DetectionEvalParams& p) {
  json_detail::from_json(j, p);
}

double CategoryCounts::fpRate() const {
  return frames_with_detection > 0
             ? static_cast<double>(frames_with_false_detection) / frames_with_detection
             : std::numeric_limits<double>::quiet_NaN();
}

double CategoryCounts::fnRate() const {
  return objects_in_view > 0 ? static_cast<double>(objects_missed) / objects_in_view
                             : std::numeric_limits<double>::quiet_NaN();
}

double CategoryCounts::meanMaskIou() const {
  return iou_detections > 0 ? mask_iou_sum / static_cast<double>(iou_detections)
                            : std::numeric_limits<double>::quiet_NaN();
}

double CategoryCounts::meanBoxIou() const {
  return box_iou_detections > 0 ? box_iou_sum / static_cast<double>(box_iou_detections)
                                : std::numeric_limits<double>::quiet_NaN();
}

CategoryCounts& CategoryCounts::operator+=(const CategoryCounts& o) {
  frames_with_detection += o.frames_with_detection;
  frames_with_false_detection += o.frames_with_false_detection;
  objects_in_view += o.objects_in_view;
  objects_missed += o.objects_missed;
  true_detections += o.true_detections;
  false_detections += o.false_detections;
  objects_trackable += o.objects_trackable;
  missed_trackable += o.missed_trackable;
  missed_no_segment_match += o.missed_no_segment_match;
  for (int f = 0; f < kSegmentFeatureCount; ++f) missed_limited_by[f] += o.missed_limited_by[f];
  missed_segment_matched += o.missed_segment_matched;
  iou_detections += o.iou_detections;
  mask_iou_sum += o.mask_iou_sum;
  box_iou_detections += o.box_iou_detections;
  box_iou_sum += o.box_iou_sum;
  return *this;
}

std::set<int> DetectionScorer::addFrame(const std::vector<TruthObject>& truth,
                                        const std::vector<ScoredDetection>& found) {
  ++frames_;
  std::set<std::string> with_detection, with_false;
  std::set<int> detected;  // GT instances hit by a true detection of their own category
  for (const ScoredDetection& d : found) {
    CategoryCounts& c = counts_[d.category];
    with_detection.insert(d.category);
    // The GT instance of the detection's category holding most of its pixels.
    int best_instance = 0;
    std::int64_t best = 0;
    const TruthObject* hit = nullptr;
    for (const auto& [instance, pixels] : d.overlap) {
      const auto object = std::find_if(
          truth.begin(), truth.end(), [&](const TruthObject& t) { return t.instance == instance; });
      if (object == truth.end() || object->category != d.category) continue;
      if (pixels > best) {
        best = pixels;
        best_instance = instance;
        hit = &*object;
      }
    }
    const bool is_true =
        d.pixels > 0 && static_cast<double>(best) > params_.true_min_fraction * d.pixels;
    if (is_true) {
      ++c.true_detections;
      detected.insert(best_instance);
      if (hit->pixels > 0) {
        ++c.iou_detections;
        c.mask_iou_sum +=
            static_cast<double>(best) / static_cast<double>(d.pixels + hit->pixels - best);
        if (!d.box.empty() && !hit->box.empty()) {
          const double inter = (d.box & hit->box).area();
          ++c.box_iou_detections;
          c.box_iou_sum += inter / (d.box.area() + hit->box.area() - inter);
        }
      }
    } else {
      ++c.false_detections;
      with_false.insert(d.category);
    }
  }
  for (const std::string& name : with_detection) ++counts_[name].frames_with_detection;
  for (const std::string& name : with_false) ++counts_[name].frames_with_false_detection;
  for (const TruthObject& t : truth) {
    CategoryCounts& c = counts_[t.category];  // every category of the truth gets a row
    if (!t.in_view) continue;
    ++c.objects_in_view;
    if (!detected.count(t.instance)) ++c.objects_missed;
  }
  return detected;
}

std::vector<ScoredDetection> overlapDetections(const cv::Mat& instances, const cv::Mat& objects,
                                               const std::vector<std::string>& categories) {
  if (instances.size() != objects.size())
    throw Error("detections", "object mask and ground truth differ in size");
  cv::Mat gt, obj;
  instances.convertTo(gt, CV_32S);
  objects.convertTo(obj, CV_32S);
  std::vector<std::map<int, std::int64_t>> overlap(categories.size());
  std::vector<std::int64_t> pixels(categories.size(), 0);
  std::vector<cv::Rect> boxes(categories.size());
  for (int y = 0; y < obj.rows; ++y) {
    const int* o = obj.ptr<int>(y);
    const int* g = gt.ptr<int>(y);
    for (int x = 0; x < obj.cols; ++x) {
      if (o[x] <= 0) continue;
      if (o[x] > static_cast<int>(categories.size()))
        throw Error("detections", "object mask value " + std::to_string(o[x]) +
                                      " has no detection (" + std::to_string(categories.size()) +
                                      " listed)");
      const auto m = static_cast<std::size_t>(o[x] - 1);
      ++pixels[m];
      boxes[m] = boxes[m].empty() ? cv::Rect(x, y, 1, 1) : (boxes[m] | cv::Rect(x, y, 1, 1));
      if (g[x] > 0) ++overlap[m][g[x]];
    }
  }
  std::vector<ScoredDetection> out(categories.size());
  for (std::size_t m = 0; m < categories.size(); ++m) {
    out[m].category = categories[m];
    out[m].pixels = pixels[m];
    out[m].box = boxes[m];
    out[m].overlap.assign(overlap[m].begin(), overlap[m].end());
  }
  return out;
}

void DetectionScorer::addFrame(const std::vector<TruthObject>& truth, const cv::Mat& instances,
                               const cv::Mat& objects, const std::vector<std::string>& categories) {
  addFrame(truth, overlapDetections(instances, objects, categories));
}

std::vector<TruthObject> synthTruthObjects(const cv::Mat& instances, const cv::Mat& depth,
                                           const std::vector<synth::SceneObject>& objects,
                                           const Eigen::Isometry3d& world_from_camera,
                                           const Intrinsics& intrinsics,
                                           const DetectionEvalParams& params) {
  cv::Mat gt;
  instances.convertTo(gt, CV_32S);
  struct Seen {
    std::int64_t pixels = 0, in_range = 0;
    bool border = false;
    cv::Rect box;
  };
  std::map<int, Seen> seen;
  const bool has_depth = depth.size() == gt.size() && depth.type() == CV_32F;
  for (int y = 0; y < gt.rows; ++y) {
    const int* g = gt.ptr<int>(y);
    const float* z = has_depth ? depth.ptr<float>(y) : nullptr;
    const bool edge_row = y == 0 || y == gt.rows - 1;
    for (int x = 0; x < gt.cols; ++x) {
      if (g[x] <= 0) continue;
      Seen& s = seen[g[x]];
      ++s.pixels;
      s.box = s.box.empty() ? cv::Rect(x, y, 1, 1) : (s.box | cv::Rect(x, y, 1, 1));
      if (z && z[x] > 0.0f && z[x] <= params.max_range) ++s.in_range;
      if (edge_row || x == 0 || x == gt.cols - 1) s.border = true;
    }
  }
  const Eigen::Isometry3d camera_from_world = world_from_camera.inverse();
  std::vector<TruthObject> out;
  for (const synth::SceneObject& o : objects) {
    if (o.category == synth::kBackground) continue;
    TruthObject t{o.instance_id, synth::categoryName(o.category), false};
    const auto it = seen.find(o.instance_id);
    if (it != seen.end()) {
      const Seen& s = it->second;
      bool in_fov = true;
      for (int corner = 0; corner < 8 && in_fov; ++corner) {
        const Eigen::Vector3d local((corner & 1) ? o.bbox_max.x() : o.bbox_min.x(),
                                    (corner & 2) ? o.bbox_max.y() : o.bbox_min.y(),
                                    (corner & 4) ? o.bbox_max.z() : o.bbox_min.z());
        const Eigen::Vector3d c = camera_from_world * (o.world_from_object * local);
        if (c.z() <= 0.05) {
          in_fov = false;
          break;
        }
        const double u = intrinsics.fx * c.x() / c.z() + intrinsics.cx;
        const double v = intrinsics.fy * c.y() / c.z() + intrinsics.cy;
        in_fov = u >= 0 && v >= 0 && u <= intrinsics.width - 1 && v <= intrinsics.height - 1;
      }
      t.pixels = s.pixels;
      t.box = s.box;
      t.in_view = in_fov && !s.border && s.pixels >= params.min_pixels &&
                  static_cast<double>(s.in_range) >= params.min_depth_share * s.pixels;
    }
    out.push_back(std::move(t));
  }
  return out;
}

FrameGroundTruth boxTruth(const cv::Rect& box, cv::Size image, const std::string& category) {
  FrameGroundTruth t;
  t.instances = cv::Mat::zeros(image, CV_16U);
  const cv::Rect inside = box & cv::Rect(0, 0, image.width, image.height);
  if (inside.area() > 0) t.instances(inside).setTo(1);
  const bool in_view = inside.area() > 0 && inside == box && box.x > 0 && box.y > 0 &&
                       box.x + box.width < image.width && box.y + box.height < image.height;
  t.objects.push_back({1, category, in_view, inside.area(), inside});
  return t;
}

std::vector<cv::Rect> readCubeSlamBoxes(const std::string& pattern, int frames) {
  std::vector<cv::Rect> boxes(static_cast<std::size_t>(std::max(frames, 0)));
  const FrameNumberPattern names(pattern, "cube SLAM boxes");
  for (int i = 0; i < frames; ++i) {
    const std::string name = names.format(i);
    std::ifstream in(name);
    if (!in) continue;
    std::string line;
    while (std::getline(in, line)) {
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      std::istringstream fields(line);
      double x1 = 0, y1 = 0, w = 0, h = 0;
      if (!(fields >> x1 >> y1 >> w >> h) || w <= 0 || h <= 0)
        throw Error(name, "expected 'x1 y1 width height [prob]', got '" + line + "'");
      // MATLAB 1-based corner → 0-based pixel.
      boxes[static_cast<std::size_t>(i)] =
          cv::Rect(static_cast<int>(std::lround(x1)) - 1, static_cast<int>(std::lround(y1)) - 1,
                   static_cast<int>(std::lround(w)), static_cast<int>(std::lround(h)));
      break;  // one cabinet per frame: the first box
    }
  }
  return boxes;
}

nlohmann::json countsToJson(const std::map<std::string, CategoryCounts>& counts) {
  auto rate = [](double r) {
    return std::isnan(r) ? nlohmann::json(nullptr) : nlohmann::json(std::round(r * 1e4) / 1e4);
  };
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [name, c] : counts) {
    j[name] = {{"fp", rate(c.fpRate())},
               {"fn", rate(c.fnRate())},
               {"frames_with_detection", c.frames_with_detection},
               {"frames_with_false_detection", c.frames_with_false_detection},
               {"objects_in_view", c.objects_in_view},
               {"objects_missed", c.objects_missed},
               {"true_detections", c.true_detections},
               {"false_detections", c.false_detections},
               {"objects_trackable", c.objects_trackable},
               {"mean_mask_iou", rate(c.meanMaskIou())},
               {"mean_box_iou", rate(c.meanBoxIou())},
               {"iou_detections", c.iou_detections}};
    nlohmann::json limited = nlohmann::json::object();
    for (int f = 0; f < kSegmentFeatureCount; ++f) {
      if (c.missed_limited_by[f] > 0) limited[segmentFeatureName(f)] = c.missed_limited_by[f];
    }
    j[name]["missed_trackable"] = {{"objects", c.missed_trackable},
                                   {"no_segment_match", c.missed_no_segment_match},
                                   {"limited_by", limited},
                                   {"segment_matched", c.missed_segment_matched}};
  }
  return j;
}

}  // namespace segcat
