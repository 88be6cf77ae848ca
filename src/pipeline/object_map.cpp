#include "segcat/object_map.hpp"

#include "segcat/core.hpp"
#include "segcat/pipeline.hpp"

#include "core/json_number.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>

namespace segcat {

namespace json_detail {
// The macro defines inline functions; the exported ones below forward to them.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(ObjectMapParams, merge_radius, along_floor,
                                                min_sightings, picture_size)
}  // namespace json_detail

void to_json(nlohmann::json& j, const ObjectMapParams& p) {
  json_detail::to_json(j, p);
}
void from_json(const nlohmann::json& j, ObjectMapParams& p) {
  json_detail::from_json(j, p);
}

namespace {

const char* axisName(int axis) {
  return axis == 0 ? "x" : axis == 1 ? "y" : "z";
}

double round4(double v) {
  return std::round(v * 1e4) / 1e4;
}

nlohmann::json vec3(const Eigen::Vector3d& v) {
  return nlohmann::json::array({round4(v.x()), round4(v.y()), round4(v.z())});
}

// Marker shapes, one per category in name order (Figure 6-20: triangles, diamonds, circles).
enum class Marker { triangle, diamond, circle, square, inverted_triangle, cross };
constexpr int kMarkerCount = 6;

void drawMarker(cv::Mat& img, cv::Point2d at, Marker marker, int r, cv::Scalar fill) {
  const cv::Scalar outline(0, 0, 0);
  auto polygon = [&](std::initializer_list<cv::Point2d> pts) {
    std::vector<cv::Point> p;
    for (const auto& q : pts) p.emplace_back(cvRound(at.x + q.x * r), cvRound(at.y + q.y * r));
    cv::fillConvexPoly(img, p, fill, cv::LINE_AA);
    cv::polylines(img, p, true, outline, 1, cv::LINE_AA);
  };
  switch (marker) {
    case Marker::triangle:
      polygon({{0, -1.15}, {1, 0.75}, {-1, 0.75}});
      break;
    case Marker::diamond:
      polygon({{0, -1.2}, {1.2, 0}, {0, 1.2}, {-1.2, 0}});
      break;
    case Marker::circle:
      cv::circle(img, at, r, fill, cv::FILLED, cv::LINE_AA);
      cv::circle(img, at, r, outline, 1, cv::LINE_AA);
      break;
    case Marker::square:
      polygon({{-0.9, -0.9}, {0.9, -0.9}, {0.9, 0.9}, {-0.9, 0.9}});
      break;
    case Marker::inverted_triangle:
      polygon({{0, 1.15}, {1, -0.75}, {-1, -0.75}});
      break;
    case Marker::cross:
      cv::line(img, at + cv::Point2d(-r, -r), at + cv::Point2d(r, r), outline, 4, cv::LINE_AA);
      cv::line(img, at + cv::Point2d(-r, r), at + cv::Point2d(r, -r), outline, 4, cv::LINE_AA);
      cv::line(img, at + cv::Point2d(-r, -r), at + cv::Point2d(r, r), fill, 2, cv::LINE_AA);
      cv::line(img, at + cv::Point2d(-r, r), at + cv::Point2d(r, -r), fill, 2, cv::LINE_AA);
      break;
  }
}

cv::Scalar scalar(const cv::Vec3b& c) {
  return {double(c[0]), double(c[1]), double(c[2])};
}

}  // namespace

ObjectMap::ObjectMap(ObjectMapParams params) : params_(params) {}

void ObjectMap::addFrame(int frame, const Eigen::Isometry3d& world_from_camera,
                         std::span<const MapSighting> sightings) {
  // Absurd coordinates would make the picture kilometres of grid lines (docs/reliability.md).
  if (!isPlausiblePosition(world_from_camera.translation()) ||
      !world_from_camera.linear().allFinite()) {
    throw Error("object map",
                "frame " + std::to_string(frame) + ": camera pose is not finite or beyond 1e6 m");
  }
  for (const MapSighting& s : sightings) {
    if (!isPlausiblePosition(s.world)) {
      throw Error("object map", "frame " + std::to_string(frame) + ": " + s.category +
                                    " detection position is not finite or beyond 1e6 m");
    }
  }
  trajectory_.push_back(world_from_camera.translation());
  up_sum_ -= world_from_camera.linear().col(1);       // optical −y is up for an upright camera
  const std::size_t frame_start = sightings_.size();  // this frame's sightings follow
  const double radius_sq = params_.merge_radius * params_.merge_radius;
  // The up axis of the picture so far (this frame's camera included): the world axis nearest the
  // cameras' mean up, as floor() draws it — a camera pitched down would tilt the mean itself and
  // mix height into the floor distance. Zero = distances in 3-D.
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  if (params_.along_floor) up[floor().up] = 1.0;
  // More above or below than beside: a piece of the same object (a door's panel and its part below
  // a chair, a chair's back and seat), not a second object standing next to it.
  auto stacked = [&](const Eigen::Vector3d& offset) {
    const double height = offset.dot(up);
    return up.squaredNorm() > 0.0 && height * height > (offset - height * up).squaredNorm();
  };
  for (const MapSighting& s : sightings) {
    int best = -1;
    double best_sq = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < objects_.size(); ++i) {
      const MapObject& o = objects_[i];
      if (o.category != s.category) continue;
      const Eigen::Vector3d offset = s.world - o.position;
      const double height = offset.dot(up);
      const double d_sq = (offset - height * up).squaredNorm();
      if (d_sq > radius_sq || d_sq >= best_sq) continue;
      // An object that a detection of this frame has joined takes another only as a piece of it.
      bool taken = false;
      for (std::size_t j = frame_start; j < sightings_.size() && !taken; ++j) {
        taken =
            sighting_object_[j] == static_cast<int>(i) && !stacked(s.world - sightings_[j].world);
      }
      if (taken) continue;
      best = static_cast<int>(i);
      best_sq = d_sq;
    }
    if (best < 0) {
      MapObject o;
      o.category = s.category;
      o.position = s.world;
      o.sightings = 1;
      o.first_frame = o.last_frame = frame;
      best = static_cast<int>(objects_.size());
      objects_.push_back(std::move(o));
    } else {
      MapObject& o = objects_[static_cast<std::size_t>(best)];
      ++o.sightings;
      const Eigen::Vector3d delta = s.world - o.position;
      o.position += delta / o.sightings;
      o.sum_sq += delta.dot(s.world - o.position);
      o.spread = std::sqrt(o.sum_sq / o.sightings);
      o.last_frame = frame;
    }
    sightings_.push_back(s);
    sighting_object_.push_back(best);
  }
}

int ObjectMap::mappedObjectCount() const {
  return static_cast<int>(std::count_if(objects_.begin(), objects_.end(), [&](const MapObject& o) {
    return o.sightings >= params_.min_sightings;
  }));
}

ObjectMap::Floor ObjectMap::floor() const {
  Floor f;
  if (up_sum_.squaredNorm() == 0.0) return f;  // no poses: z up
  up_sum_.cwiseAbs().maxCoeff(&f.up);
  f.up_positive = up_sum_[f.up] > 0;
  // (right, up_in_picture, up) right-handed seen from above: x–y under +z, z–x under +y, ...
  f.right = (f.up + 1) % 3;
  f.up_in_picture = (f.up + 2) % 3;
  if (!f.up_positive) std::swap(f.right, f.up_in_picture);
  return f;
}

nlohmann::json ObjectMap::toJson() const {
  const Floor f = floor();
  double length = 0.0;
  for (std::size_t i = 1; i < trajectory_.size(); ++i) {
    length += (trajectory_[i] - trajectory_[i - 1]).norm();
  }
  std::map<std::string, std::pair<int, int>> per_category;  // objects, sightings
  nlohmann::json objects = nlohmann::json::array();
  std::vector<int> id_of(objects_.size(), 0);  // 0 = below min_sightings
  for (std::size_t i = 0; i < objects_.size(); ++i) {
    const MapObject& o = objects_[i];
    per_category[o.category].second += o.sightings;
    if (o.sightings < params_.min_sightings) continue;
    ++per_category[o.category].first;
    id_of[i] = static_cast<int>(objects.size()) + 1;
    objects.push_back({{"id", id_of[i]},
                       {"category", o.category},
                       {"position", vec3(o.position)},
                       {"sightings", o.sightings},
                       {"first_frame", o.first_frame},
                       {"last_frame", o.last_frame},
                       {"spread_m", round4(o.spread)}});
  }
  nlohmann::json categories = nlohmann::json::object();
  for (const auto& [name, counts] : per_category) {
    categories[name] = {{"objects", counts.first}, {"sightings", counts.second}};
  }
  nlohmann::json sightings = nlohmann::json::array();
  for (std::size_t i = 0; i < sightings_.size(); ++i) {
    const MapSighting& s = sightings_[i];
    const int id = id_of[static_cast<std::size_t>(sighting_object_[i])];
    sightings.push_back({{"frame", s.frame},
                         {"category", s.category},
                         {"world", vec3(s.world)},
                         {"score", round4(s.score)},
                         {"object", id > 0 ? nlohmann::json(id) : nlohmann::json(nullptr)}});
  }
  return {{"format", "segcat-map"},
          {"version", 1},
          {"floor",
           {{"right", axisName(f.right)},
            {"up_in_picture", axisName(f.up_in_picture)},
            {"up", std::string(f.up_positive ? "+" : "-") + axisName(f.up)}}},
          {"params", params_},
          {"frames_with_pose", trajectory_.size()},
          {"trajectory_length_m", round4(length)},
          {"categories", categories},
          {"objects", objects},
          {"sightings", sightings}};
}

cv::Mat ObjectMap::drawTopDown() const {
  const Floor f = floor();
  auto planar = [&](const Eigen::Vector3d& p) {
    return cv::Point2d(p[f.right], p[f.up_in_picture]);
  };
  // Bounds of everything drawn, with 0.5 m around it and at least 2 m across.
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  auto extend = [&](const Eigen::Vector3d& p) {
    const cv::Point2d q = planar(p);
    x0 = std::min(x0, q.x), x1 = std::max(x1, q.x), y0 = std::min(y0, q.y), y1 = std::max(y1, q.y);
  };
  for (const auto& p : trajectory_) extend(p);
  for (const auto& s : sightings_) extend(s.world);
  if (!(x0 <= x1)) x0 = y0 = -1.0, x1 = y1 = 1.0;
  const double cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  const double span_x = std::max(2.0, x1 - x0 + 1.0), span_y = std::max(2.0, y1 - y0 + 1.0);
  const int size = std::max(200, params_.picture_size);
  const double scale = size / std::max(span_x, span_y);  // px per m
  const int map_w = static_cast<int>(std::ceil(span_x * scale));
  const int map_h = static_cast<int>(std::ceil(span_y * scale));

  std::map<std::string, std::pair<int, int>> per_category;  // objects, sightings
  for (const MapObject& o : objects_) {
    per_category[o.category].second += o.sightings;
    if (o.sightings >= params_.min_sightings) ++per_category[o.category].first;
  }
  std::map<std::string, Marker> marker;
  int k = 0;
  for (const auto& entry : per_category)
    marker[entry.first] = static_cast<Marker>(k++ % kMarkerCount);

  auto entry = [](const std::string& name, std::pair<int, int> counts) {
    return name + ": " + std::to_string(counts.first) +
           (counts.first == 1 ? " object, " : " objects, ") + std::to_string(counts.second) +
           (counts.second == 1 ? " sighting" : " sightings");
  };
  int text_w = 220;  // "detection (category colour)"
  for (const auto& [name, counts] : per_category) {
    int baseline = 0;
    text_w = std::max(
        text_w,
        cv::getTextSize(entry(name, counts), cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &baseline).width);
  }
  const int legend_w = text_w + 60, title_h = 34;
  const int legend_h = 40 + 26 * (static_cast<int>(per_category.size()) + 3);
  cv::Mat img(std::max(map_h, legend_h) + title_h, map_w + legend_w, CV_8UC3,
              cv::Scalar(245, 245, 245));
  auto toPixel = [&](const Eigen::Vector3d& p) {
    const cv::Point2d q = planar(p);
    return cv::Point2d(map_w / 2.0 + (q.x - cx) * scale,
                       title_h + map_h / 2.0 - (q.y - cy) * scale);
  };
  // 1 m grid; 10 m, 100 m, ... when a 1 m grid would have more than kMaxGridLines lines (a map
  // spanning kilometres would otherwise draw millions of lines).
  constexpr double kMaxGridLines = 100;
  double step = 1.0;
  while (std::max(span_x, span_y) / step > kMaxGridLines) step *= 10.0;
  const cv::Scalar grid(215, 215, 215);
  for (double gx = std::ceil((cx - span_x / 2) / step) * step; gx <= cx + span_x / 2; gx += step) {
    const double px = map_w / 2.0 + (gx - cx) * scale;
    cv::line(img, cv::Point2d(px, title_h), cv::Point2d(px, title_h + map_h), grid, 1);
  }
  for (double gy = std::ceil((cy - span_y / 2) / step) * step; gy <= cy + span_y / 2; gy += step) {
    const double py = title_h + map_h / 2.0 - (gy - cy) * scale;
    cv::line(img, cv::Point2d(0, py), cv::Point2d(map_w, py), grid, 1);
  }
  const cv::Scalar red(30, 30, 220);
  std::vector<cv::Point> path;
  for (const auto& p : trajectory_) path.push_back(toPixel(p));
  if (path.size() > 1) cv::polylines(img, path, false, red, 2, cv::LINE_AA);
  if (!path.empty()) {
    cv::circle(img, path.front(), 6, red, 2, cv::LINE_AA);
    cv::putText(img, "start", path.front() + cv::Point(8, -8), cv::FONT_HERSHEY_SIMPLEX, 0.45, red,
                1, cv::LINE_AA);
  }
  for (const MapSighting& s : sightings_) {
    const cv::Point2d at = toPixel(s.world);
    cv::circle(img, at, 3, scalar(detectionColor(s.category)), cv::FILLED, cv::LINE_AA);
    cv::circle(img, at, 3, cv::Scalar(90, 90, 90), 1, cv::LINE_AA);
  }
  for (const MapObject& o : objects_) {
    if (o.sightings < params_.min_sightings) continue;
    drawMarker(img, toPixel(o.position), marker[o.category], 9, scalar(detectionColor(o.category)));
  }
  // Title, scale bar, legend.
  const std::string title = std::string("top-down: ") + axisName(f.right) + " right, " +
                            axisName(f.up_in_picture) + " up (" + (f.up_positive ? "+" : "-") +
                            axisName(f.up) + " is up), grid 1 m";
  cv::putText(img, title, cv::Point(8, 22), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  const cv::Point bar(10, title_h + map_h - 14);
  cv::line(img, bar, bar + cv::Point(cvRound(scale), 0), cv::Scalar(0, 0, 0), 3);
  cv::putText(img, "1 m", bar + cv::Point(cvRound(scale) + 6, 5), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  const int lx = map_w + 16;
  int ly = title_h + 20;
  cv::rectangle(img, cv::Rect(map_w, title_h, legend_w, legend_h), cv::Scalar(255, 255, 255),
                cv::FILLED);
  auto legendText = [&](const std::string& text) {
    cv::putText(img, text, cv::Point(lx + 26, ly + 5), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    ly += 26;
  };
  cv::line(img, cv::Point(lx, ly), cv::Point(lx + 18, ly), red, 2, cv::LINE_AA);
  legendText("camera trajectory");
  cv::circle(img, cv::Point(lx + 9, ly), 3, cv::Scalar(160, 160, 160), cv::FILLED, cv::LINE_AA);
  cv::circle(img, cv::Point(lx + 9, ly), 3, cv::Scalar(90, 90, 90), 1, cv::LINE_AA);
  legendText("detection (category colour)");
  for (const auto& [name, counts] : per_category) {
    drawMarker(img, cv::Point2d(lx + 9, ly), marker[name], 8, scalar(detectionColor(name)));
    legendText(entry(name, counts));
  }
  return img;
}

ObjectMap objectMapFromFrames(const std::filesystem::path& frames_jsonl,
                              const ObjectMapParams& params) {
  const std::string file = frames_jsonl.string();
  {
    std::error_code ec;
    if (!std::filesystem::exists(frames_jsonl, ec)) {
      throw Error(file, "cannot read (is this a `segcat detect` output folder?)");
    }
  }
  LineReader in(file, kMaxJsonLineBytes, "frames.jsonl file");
  ObjectMap map(params);
  std::vector<MapSighting> sightings;
  std::string line;
  int line_number = 0;
  bool any_pose = false;
  while (in.next(line)) {
    line_number = in.lineNumber();
    if (line.empty()) continue;
    const std::string where = "line " + std::to_string(line_number);
    try {
      const nlohmann::json j = nlohmann::json::parse(line);
      if (!j.contains("pose")) continue;
      const auto& t = j.at("pose").at("t");
      const auto& q = j.at("pose").at("q");
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.linear() = Eigen::Quaterniond(q.at(3).get<double>(), q.at(0).get<double>(),
                                         q.at(1).get<double>(), q.at(2).get<double>())
                          .normalized()
                          .toRotationMatrix();
      pose.translation() =
          Eigen::Vector3d(t.at(0).get<double>(), t.at(1).get<double>(), t.at(2).get<double>());
      if (!isPlausiblePosition(pose.translation()) || !pose.linear().allFinite()) {
        throw Error(file, where + ": pose is not finite or beyond 1e6 m");
      }
      sightings.clear();
      const auto frame_number =
          detail::wholeNumberIn(j.at("frame"), 0, std::numeric_limits<int>::max());
      if (!frame_number) {
        throw Error(file, where + ": frame must be a whole number from 0 to 2^31 - 1");
      }
      const int frame = static_cast<int>(*frame_number);
      for (const auto& d : j.at("detections")) {
        if (!d.contains("world") || d.value("partial", false)) continue;
        const auto& w = d.at("world");
        const Eigen::Vector3d position(w.at(0).get<double>(), w.at(1).get<double>(),
                                       w.at(2).get<double>());
        if (!isPlausiblePosition(position)) {
          throw Error(file, where + ": detection position is not finite or beyond 1e6 m");
        }
        sightings.push_back(
            {frame, d.at("category").get<std::string>(), position, d.value("score", 0.0)});
      }
      map.addFrame(frame, pose, sightings);
      any_pose = true;
    } catch (const nlohmann::json::exception& e) {
      throw Error(file, where + ": " + e.what());
    }
  }
  if (line_number == 0) throw Error(file, "empty: no frames");
  if (!any_pose) throw Error(file, "no frame has a pose: the map needs camera poses");
  return map;
}

}  // namespace segcat
