// The object map (thesis 6.2, Figure 6-20): detections with world positions fused into objects,
// map.json, and a top-down picture of the camera trajectory with each category's objects.
#pragma once

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <array>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace segcat {

struct ObjectMapParams {
  double merge_radius = 0.5;  // m: a sighting joins the nearest object of its category whose mean
                              // position is this close (our choice: detection centroids of one
                              // door or cabinet move ~0.2 m with the visible part)
  bool along_floor = true;    // merge_radius is measured along the floor (height left out, the
                              // up axis from the cameras), and a sighting that lies more above
                              // or below the detections of its frame that joined an object than
                              // beside them is a piece of it (a door split by a chair in front);
                              // false = 3-D distance and one object per detection of a frame
  int min_sightings = 1;      // objects seen fewer times stay out of map.json "objects" and the
                              // picture (1 = every object; raise it to drop one-frame detections)
  int picture_size = 900;     // px, longer side of the map area of map.png
};
void to_json(nlohmann::json& j, const ObjectMapParams& p);
void from_json(const nlohmann::json& j, ObjectMapParams& p);

// One detection with a world position.
struct MapSighting {
  int frame = 0;
  std::string category;
  Eigen::Vector3d world = Eigen::Vector3d::Zero();  // m, world frame
  double score = 0.0;
};

// A fused object: every sighting merged into it.
struct MapObject {
  std::string category;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // m: mean of the sightings
  int sightings = 0;
  int first_frame = 0;
  int last_frame = 0;
  double spread = 0.0;  // m: RMS distance of the sightings from the mean
  double sum_sq = 0.0;  // running sum of squared deviations (Welford, 3-D)
};

// Fuses sightings frame by frame. Rule: each sighting of a frame, in the given order, joins the
// nearest object of the same category whose mean lies within merge_radius (along the floor when
// along_floor) and that no earlier sighting of the same frame has joined (two detections of one
// frame are two objects) — unless, with along_floor, the sighting lies more above or below each of
// those detections than beside it (pieces of one object, not two objects side by side);
// otherwise it starts a new object. Different categories never merge. The object's position is
// the running mean of its sightings.
class ObjectMap {
 public:
  explicit ObjectMap(ObjectMapParams params = {});
  // One frame with a pose: the camera position joins the trajectory, the sightings the objects.
  void addFrame(int frame, const Eigen::Isometry3d& world_from_camera,
                std::span<const MapSighting> sightings);

  const std::vector<MapObject>& objects() const { return objects_; }  // all, any sighting count
  const std::vector<MapSighting>& sightings() const { return sightings_; }
  const std::vector<Eigen::Vector3d>& trajectory() const { return trajectory_; }
  // Objects with at least min_sightings sightings.
  int mappedObjectCount() const;

  // The floor plane of the picture: world axes (0 = x, 1 = y, 2 = z) drawn right and up, and the
  // up axis: the world axis closest to the cameras' mean up direction (−y of the optical frame;
  // cameras are held upright), so x–y for z-up worlds (synthetic) and x–z for y-up ones.
  struct Floor {
    int right = 0;
    int up_in_picture = 1;
    int up = 2;
    bool up_positive = true;
  };
  Floor floor() const;

  // map.json: format, floor axes, parameters, trajectory length, per-category counts, objects
  // (with the index of each sighting's object) and sightings.
  nlohmann::json toJson() const;
  // map.png (BGR): 1 m grid, the trajectory in red (start marked), raw sightings as small dots and
  // objects as markers (one shape per category) in the category colour, a scale bar and a legend.
  cv::Mat drawTopDown() const;

 private:
  ObjectMapParams params_;
  std::vector<MapObject> objects_;
  std::vector<MapSighting> sightings_;
  std::vector<int> sighting_object_;  // per sighting: index into objects_
  std::vector<Eigen::Vector3d> trajectory_;
  Eigen::Vector3d up_sum_ = Eigen::Vector3d::Zero();
};

// Rebuilds the map from a detect run's frames.jsonl ("pose" and the "world" of detections that
// are not "partial", as detect's own map); Error
// naming the file (and line) when it is missing or broken, or when no frame has a pose.
ObjectMap objectMapFromFrames(const std::filesystem::path& frames_jsonl,
                              const ObjectMapParams& params);

}  // namespace segcat
