// What `segcat detect` writes per frame: detection JSON, timing JSON, the detection overlay.
#include "segcat/output.hpp"
#include "segcat/pipeline.hpp"
#include "segcat/synth.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace segcat {
namespace {

double round(double value, int digits) {
  const double scale = std::pow(10.0, digits);
  return std::round(value * scale) / scale;
}

nlohmann::json vec3(const Eigen::Vector3d& v) {
  return nlohmann::json::array({round(v.x(), 4), round(v.y(), 4), round(v.z(), 4)});
}

}  // namespace

nlohmann::json timingToJson(const PipelineTiming& t, bool with_match) {
  nlohmann::json j = {
      {"segment", t.segment}, {"features", t.features}, {"motion", t.motion}, {"track", t.track}};
  if (with_match) j["match"] = t.match;
  j["total"] = t.total;
  return j;
}

nlohmann::json detectionsToJson(const PipelineResult& result) {
  nlohmann::json out = nlohmann::json::array();
  // Pixels per instance in the objects mask: its segments and what they enclose.
  std::vector<int> mask_pixels;
  if (!result.detections.empty() && result.objects.type() == CV_16U) {
    int max_instance = 0;
    for (const Detection& d : result.detections) max_instance = std::max(max_instance, d.instance);
    mask_pixels.assign(static_cast<std::size_t>(max_instance) + 1, 0);
    for (int y = 0; y < result.objects.rows; ++y) {
      const std::uint16_t* row = result.objects.ptr<std::uint16_t>(y);
      for (int x = 0; x < result.objects.cols; ++x) {
        if (row[x] != 0 && row[x] <= max_instance) ++mask_pixels[row[x]];
      }
    }
  }
  for (const Detection& d : result.detections) {
    int pixels = 0;
    if (!mask_pixels.empty() && d.instance > 0) {
      pixels = mask_pixels[static_cast<std::size_t>(d.instance)];
    } else {
      for (int label : d.labels) {
        if (label > 0 && static_cast<std::size_t>(label) <= result.candidates.size()) {
          pixels += result.candidates[static_cast<std::size_t>(label) - 1].pixels;
        }
      }
    }
    nlohmann::json j = {{"category", d.category},       {"template", d.template_index},
                        {"instance", d.instance},       {"labels", d.labels},
                        {"score", round(d.score, 5)},   {"pixels", pixels},
                        {"centroid", vec3(d.centroid)}, {"partial", d.partial}};
    if (d.world) j["world"] = vec3(*d.world);
    out.push_back(std::move(j));
  }
  return out;
}

cv::Vec3b detectionColor(const std::string& category) {
  const int known = synth::categoryFromName(category);
  if (known > synth::kBackground) return synth::categoryColor(known);
  std::uint64_t hash = 1469598103934665603ull;  // FNV-1a: stable across runs and platforms
  for (const char c : category) {
    hash = (hash ^ static_cast<unsigned char>(c)) * 1099511628211ull;
  }
  return idColor(static_cast<std::int64_t>(hash >> 1));
}

void drawDetectionOverlay(const cv::Mat& color, const PipelineResult& result, cv::Mat& out) {
  color.copyTo(out);
  const cv::Mat& objects = result.objects;
  if (objects.empty() || result.detections.empty()) return;
  if (objects.size() != color.size()) {
    throw Error("overlay", "objects mask and colour image differ in size");
  }
  // Colour and bounding box of each instance (instances are 1..D).
  std::size_t instances = 0;
  for (const Detection& d : result.detections) {
    instances = std::max(instances, static_cast<std::size_t>(d.instance));
  }
  std::vector<cv::Vec3b> colour(instances + 1, cv::Vec3b(0, 0, 0));
  std::vector<const Detection*> detection(instances + 1, nullptr);
  for (const Detection& d : result.detections) {
    colour[static_cast<std::size_t>(d.instance)] = detectionColor(d.category);
    detection[static_cast<std::size_t>(d.instance)] = &d;
  }
  std::vector<cv::Rect> box(instances + 1);
  std::vector<bool> seen(instances + 1, false);
  const int rows = objects.rows, cols = objects.cols;
  for (int y = 0; y < rows; ++y) {
    const std::uint16_t* m = objects.ptr<std::uint16_t>(y);
    const std::uint16_t* up = objects.ptr<std::uint16_t>(std::max(0, y - 1));
    const std::uint16_t* down = objects.ptr<std::uint16_t>(std::min(rows - 1, y + 1));
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < cols; ++x) {
      const std::uint16_t id = m[x];
      if (id == 0 || id > instances) continue;
      const cv::Vec3b c = colour[id];
      // Outline: a pixel whose 4-neighbourhood leaves the instance (or the image).
      const bool edge = x == 0 || x == cols - 1 || y == 0 || y == rows - 1 || m[x - 1] != id ||
                        m[x + 1] != id || up[x] != id || down[x] != id;
      if (edge) {
        o[x] = c;
      } else {
        for (int k = 0; k < 3; ++k) {
          o[x][k] = static_cast<std::uint8_t>((o[x][k] * 2 + c[k] * 3) / 5);
        }
      }
      cv::Rect& b = box[id];
      if (!seen[id]) {
        b = cv::Rect(x, y, 1, 1);
        seen[id] = true;
      } else {
        b |= cv::Rect(x, y, 1, 1);
      }
    }
  }
  // A 1 px outline (a thicker one would hide thin objects such as paper) and the name on black.
  const double scale = std::max(0.35, cols / 1400.0);
  const int thickness = 1;
  for (std::size_t id = 1; id <= instances; ++id) {
    if (!seen[id] || detection[id] == nullptr) continue;
    const std::string& text = detection[id]->category;
    int baseline = 0;
    const cv::Size size =
        cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, thickness, &baseline);
    const cv::Rect& b = box[id];
    int x = std::clamp(b.x + (b.width - size.width) / 2, 0, std::max(0, cols - size.width));
    int y = std::clamp(b.y + size.height + 2, size.height, rows - baseline);
    const cv::Rect label(x - 2, y - size.height - 2, size.width + 4, size.height + baseline + 4);
    cv::rectangle(out, label & cv::Rect(0, 0, cols, rows), cv::Scalar(0, 0, 0), cv::FILLED);
    const cv::Vec3b c = colour[id];
    cv::putText(out, text, cv::Point(x, y), cv::FONT_HERSHEY_SIMPLEX, scale,
                cv::Scalar(c[0], c[1], c[2]), thickness, cv::LINE_AA);
  }
}

}  // namespace segcat
