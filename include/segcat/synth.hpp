// Synthetic RGB-D scenes with ground truth (SPEC §8, last item; docs/synth.md): indoor scenes built
// from analytic primitives, camera paths, a ray-casting renderer with a Kinect-like sensor model, a
// TUM-format writer with instance/category/part masks, and a reader of that ground truth.
//
// Conventions: world frame z up (metres); camera frame REP-103 optical (x right, y down, z
// forward); an object's frame has its origin at the centre of its footprint on the floor (or, for
// wall-mounted objects, on the wall surface), z up, and its front facing +y.
#pragma once

#include "segcat/core.hpp"
#include "segcat/io.hpp"

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace segcat::synth {

// ---------------------------------------------------------------------------------------------
// Categories (the ids written to categories/NNNNNN.png)

enum Category : int {
  kBackground = 0,  // walls, floor, ceiling (structure) and pixels where nothing was hit
  kDoor = 1,
  kFileCabinet = 2,
  kChair = 3,
  kRefrigerator = 4,
  kPaper = 5,
  kTable = 6,
  kDistractor = 7,  // boxes, posters, bins: things the recognisers must not report
};
constexpr int kCategoryCount = 8;

// "background", "door", "file_cabinet", "chair", "refrigerator", "paper", "table", "distractor";
// "unknown" for any other id.
const char* categoryName(int category);
// The id of a category name above; -1 when unknown.
int categoryFromName(const std::string& name);

// ---------------------------------------------------------------------------------------------
// Scene model

enum class Primitive {
  box,       // size = full extents along the part's x, y, z
  cylinder,  // axis = part z; size.x = diameter, size.z = height (size.y ignored)
  plane,     // rectangle in the part's xy plane, normal +z, size.x × size.y (size.z ignored)
};

enum class Texture {
  none,     // flat colour
  wood,     // grain stripes along the part's longest face axis
  tiles,    // 0.5 m floor tiles with dark grout lines
  carpet,   // fine 1 cm speckle
  text,     // lines of dark "text" with margins (paper, notices)
  poster,   // random coloured blocks (posters, box prints)
  speckle,  // faint 5 cm mottling (painted walls, ceilings)
};

// One analytic primitive of an object.
struct Part {
  Primitive primitive = Primitive::box;
  Eigen::Isometry3d object_from_part = Eigen::Isometry3d::Identity();  // pose in the object frame
  Eigen::Vector3d size = Eigen::Vector3d::Ones();                      // m, see Primitive
  std::array<std::uint8_t, 3> rgb = {200, 200, 200};                   // albedo, sRGB 0..255
  Texture texture = Texture::none;
  int part_id = 0;     // unique in the scene, 1..65535 (parts/NNNNNN.png); 0 = assign on add
  std::string name;    // role: "panel", "drawer_2", "seat", "wall", ...
  bool dark = false;   // absorbs the IR pattern: most depth pixels missing (black plastic, cloth)
  bool shiny = false;  // specular: missing depth near the mirror direction, highlights in colour
};

// One object: a category, an instance id and its parts.
struct SceneObject {
  int category = kBackground;
  int instance_id = 0;  // unique in the scene, 1..65535 (instances/NNNNNN.png); 0 = assign on add
  std::string name;     // e.g. "door", "file_cabinet", "wall_north"
  Eigen::Isometry3d world_from_object = Eigen::Isometry3d::Identity();
  std::vector<Part> parts;
  // Axis-aligned bounds of the parts in the object frame (computed by Scene::add / finalize).
  Eigen::Vector3d bbox_min = Eigen::Vector3d::Zero();
  Eigen::Vector3d bbox_max = Eigen::Vector3d::Zero();
  Eigen::Vector3d size() const { return bbox_max - bbox_min; }
};

// A point light with quadratic falloff: irradiance = intensity · max(0, n·l) / (1 + (d/falloff)²).
struct PointLight {
  Eigen::Vector3d position = Eigen::Vector3d(0, 0, 2.5);  // world, m
  double intensity = 1.0;                                 // relative
  double falloff = 3.0;                                   // m: distance at which it halves
};

// Where the camera paths of a scene go.
struct CameraRig {
  std::string default_path = "robot";  // robot | handheld | orbit | static
  std::vector<Eigen::Vector2d> route;  // floor waypoints (world x, y) for robot and handheld
  Eigen::Vector3d target = Eigen::Vector3d(0, 0, 0.8);       // orbit centre / static look-at point
  double orbit_radius = 2.0;                                 // m
  double orbit_height = 1.4;                                 // m, camera height of the orbit
  Eigen::Vector3d static_eye = Eigen::Vector3d(-2, 0, 1.4);  // static camera position
};

struct Scene {
  std::string name;                  // preset name or the scene file's
  std::uint32_t seed = 0;            // the seed it was generated with
  std::vector<SceneObject> objects;  // structure (category 0) and objects
  std::vector<PointLight> lights;
  double ambient = 0.35;  // ambient irradiance, relative to a light's
  CameraRig rig;

  // Adds an object, assigning instance and part ids that are still 0, and computes its bounds.
  SceneObject& add(SceneObject object);
  // Recomputes bounds and checks ids (unique, in range); throws Error(source, reason) if broken.
  void finalize(const std::string& source);
  // The object with this instance id, or nullptr.
  const SceneObject* findInstance(int instance_id) const;
};

// ---------------------------------------------------------------------------------------------
// Parameters (config section "synth"; every field documented in docs/synth.md)

// Kinect-like sensor model. `enabled = false` (--no-noise) turns every effect off: exact frames.
struct SensorParams {
  bool enabled = true;  // master switch for everything below
  // Axial noise σ(z) = a + b·(z − z0)² + c·θ²/(π/2 − θ)²/√z (Nguyen, Izadi, Lovell 2012, eq. 5).
  bool depth_noise = true;
  double noise_a = 0.0012;      // m
  double noise_b = 0.0019;      // m⁻¹
  double noise_z0 = 0.4;        // m
  double noise_angle = 0.0001;  // m^1.5, incidence term of the same paper
  // Disparity quantisation: z = f·b/d with d in steps of disparity_step px (Kinect v1: 1/8 px).
  bool quantisation = true;
  double disparity_step = 0.125;      // px (Konolige & Mihelich; Khoshelham & Elberink 2012)
  double disparity_focal = 580.0;     // px, IR camera focal length (Khoshelham & Elberink 2012)
  double disparity_baseline = 0.075;  // m, projector–IR camera baseline (same source)
  // Missing returns.
  bool range_limits = true;
  double min_range = 0.5;  // m, closer gives no depth (Kinect v1 spec: 0.5–4.5 m... docs/synth.md)
  double max_range = 4.5;  // m, farther gives no depth
  bool grazing_dropout = true;
  double max_incidence_deg = 75.0;  // deg between ray and normal beyond which depth is missing
  bool material_dropout = true;
  double dark_dropout = 0.7;    // share of missing pixels on dark parts (spatially coherent blobs)
  double shiny_dropout = 0.15;  // share of missing pixels on shiny parts, plus the mirror spot
  double shiny_mirror_deg = 12.0;  // deg: incidence below this on shiny parts saturates (no depth)
  bool projector_shadow = true;
  double projector_offset = 0.075;  // m, projector to the camera's +x (shadows fall left of edges)
  // Colour.
  bool colour_noise = true;
  double colour_read_sigma = 1.5;  // grey levels (of 255), signal-independent
  double colour_shot_gain = 0.04;  // grey levels² per grey level: σ² = read² + gain·I
  bool exposure_change = true;
  double exposure_sigma = 0.08;  // relative std of the exposure gain over a sequence
  double exposure_period = 6.0;  // s, typical time scale of the auto-exposure drift
};

// Camera paths (30 Hz by default).
struct PathParams {
  double fps = 30.0;                // frames per second (timestamps, speeds)
  double robot_speed = 0.6;         // m/s along the route
  double height_min = 1.2;          // m, robot camera height range (drawn once per sequence)
  double height_max = 1.6;          // m
  double pan_amplitude_deg = 30.0;  // deg, slow pan to both sides of the driving direction
  double pan_period = 9.0;          // s
  double tilt_deg = -6.0;           // deg, mean tilt (negative = looking down)
  double tilt_amplitude_deg = 3.0;  // deg
  double tilt_period = 13.0;        // s
  double handheld_speed = 0.35;     // m/s along the route
  double handheld_wobble = 0.25;    // m, lateral/vertical wander of the hand-held camera
  double handheld_turn_deg = 35.0;  // deg, wander of the viewing direction
  double orbit_period = 24.0;       // s per revolution
};

struct SynthParams {
  // Intrinsics at width × height (Kinect v1 colour defaults, SPEC §2); --width/--height rescale.
  double fx = 525.0;    // px
  double fy = 525.0;    // px
  double cx = 319.5;    // px
  double cy = 239.5;    // px
  int width = 640;      // px
  int height = 480;     // px
  bool shading = true;  // Lambert + point lights + specular; false = flat albedo (exact colours)
  SensorParams sensor;
  PathParams path;

  Intrinsics intrinsics() const { return {fx, fy, cx, cy, width, height}; }
  // The same camera at another resolution.
  void setResolution(int new_width, int new_height);
};

void to_json(nlohmann::json& j, const SensorParams& p);
void from_json(const nlohmann::json& j, SensorParams& p);
void to_json(nlohmann::json& j, const PathParams& p);
void from_json(const nlohmann::json& j, PathParams& p);
void to_json(nlohmann::json& j, const SynthParams& p);
void from_json(const nlohmann::json& j, SynthParams& p);

// ---------------------------------------------------------------------------------------------
// Scenes

// The preset names: "office-tour", "tabletop-static", "cabinet-orbit".
std::vector<std::string> presetNames();
// A randomised preset scene (sizes, colours, placement, lighting from `seed`); Error for an unknown
// preset.
Scene makeScene(const std::string& preset, std::uint32_t seed);
// A scene from a JSON scene file (the format saveSceneJson writes, docs/synth.md); Error naming the
// file and the reason (the JSON path of the bad field) on any problem.
Scene loadSceneJson(const std::filesystem::path& path);
void saveSceneJson(const Scene& scene, const std::filesystem::path& path);
nlohmann::json sceneToJson(const Scene& scene);
Scene sceneFromJson(const nlohmann::json& json, const std::string& source);

// ---------------------------------------------------------------------------------------------
// Camera paths

enum class PathKind { robot, handheld, orbit, still };
// "robot", "handheld", "orbit", "static" ↔ PathKind; Error for an unknown name.
PathKind pathKindFromName(const std::string& name);
const char* pathKindName(PathKind kind);

// World-from-camera poses of `frames` frames at params.fps, deterministic from `seed`. Robot and
// hand-held paths drive the rig's route back and forth.
std::vector<Eigen::Isometry3d> makeCameraPath(const Scene& scene, PathKind kind, int frames,
                                              std::uint32_t seed, const PathParams& params);

// A camera at `eye` looking at `target` with the world's z up (REP-103 optical frame).
Eigen::Isometry3d lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target);

// ---------------------------------------------------------------------------------------------
// Rendering

// Per-pixel ground truth of one frame (of every visible surface, also where the sensor lost depth).
struct FrameTruth {
  cv::Mat instances;    // CV_16U instance id, 0 = nothing hit
  cv::Mat categories;   // CV_8U category id
  cv::Mat parts;        // CV_16U part id, 0 = nothing hit
  cv::Mat ideal_depth;  // CV_32F noise-free depth (m) of the hit surface, 0 = nothing hit
};

// Ray casts a scene: one camera pose → one RgbdFrame (colour, depth with the sensor model) and its
// FrameTruth. Holds every buffer; render() allocates nothing in steady state. Single-threaded;
// output depends only on (scene, params, seed, pose, frame_index).
class Renderer {
 public:
  Renderer(const Scene& scene, const SynthParams& params, std::uint32_t seed);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // `frame_index` seeds the per-frame noise and the exposure; it also becomes frame.index and the
  // timestamp frame_index / fps.
  void render(const Eigen::Isometry3d& world_from_camera, int frame_index, RgbdFrame& frame,
              FrameTruth& truth);
  const Intrinsics& intrinsics() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A FrameSource that renders a scene along a path in memory (no files): the tests' ground truth.
// truth() is the ground truth of the frame last returned by next().
class SynthSource : public FrameSource {
 public:
  SynthSource(Scene scene, std::vector<Eigen::Isometry3d> poses, const SynthParams& params,
              std::uint32_t seed);
  bool next(RgbdFrame& frame) override;
  std::optional<std::size_t> size() const override;
  std::string name() const override;
  std::string format() const override { return "synth"; }
  const FrameTruth& truth() const { return truth_; }
  const Scene& scene() const { return scene_; }
  const std::vector<Eigen::Isometry3d>& poses() const { return poses_; }

 private:
  Scene scene_;
  std::vector<Eigen::Isometry3d> poses_;
  Renderer renderer_;
  FrameTruth truth_;
  std::size_t next_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Writing and reading sequences

struct WriteOptions {
  int frames = 300;
  std::uint32_t seed = 1;
  PathKind path = PathKind::robot;
  bool overwrite = false;           // replace a non-empty output folder
  std::vector<std::string> inputs;  // files read (scene .json, --config): never replaced
};

// Renders `options.frames` frames and writes a TUM RGB-D folder plus ground truth (docs/synth.md):
// rgb/, depth/ (16-bit ×5000), rgb.txt, depth.txt, groundtruth.txt, instances/, categories/,
// parts/, scene.json, intrinsics.txt. Staged in a sibling folder and moved into place at the end:
// a failed run leaves nothing and never damages an existing folder. `progress` is called after
// every frame with the rendered frame and its ground truth.
using FrameCallback = std::function<void(int frame, const RgbdFrame&, const FrameTruth&)>;
void writeSequence(const Scene& scene, const SynthParams& params, const WriteOptions& options,
                   const std::filesystem::path& out_dir, const FrameCallback& progress = {});

// A picture for people: one row per frame of colour, depth (colour-mapped 0.5–4.5 m, black = no
// reading), instances and categories, each tile scaled to `tile_width` pixels wide.
cv::Mat contactSheetRow(const RgbdFrame& frame, const FrameTruth& truth, int tile_width);
// The colour of a category in contact sheets (background grey).
cv::Vec3b categoryColor(int category);

// Ground truth of one written frame.
struct SynthGroundTruth {
  cv::Mat instances;   // CV_16U
  cv::Mat categories;  // CV_8U
  cv::Mat parts;       // CV_16U
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  double timestamp = 0.0;
  std::vector<SceneObject> objects;  // scene.json's objects (category, pose, size, parts)
};

// Reads the ground truth of a folder written by writeSequence (or `segcat synth`).
class GroundTruthReader {
 public:
  // Reads scene.json and groundtruth.txt; Error naming the file and reason when missing/broken.
  explicit GroundTruthReader(std::filesystem::path folder);
  std::size_t size() const { return poses_.size(); }
  const Scene& scene() const { return scene_; }
  // Frame `index` (0-based, in rgb.txt order); Error when out of range or a mask is missing/wrong.
  SynthGroundTruth read(std::size_t index) const;

 private:
  std::filesystem::path folder_;
  Scene scene_;
  std::vector<Eigen::Isometry3d> poses_;
  std::vector<double> timestamps_;
};

// Convenience: GroundTruthReader(folder).read(frame_index).
SynthGroundTruth loadGroundTruth(const std::filesystem::path& folder, std::size_t frame_index);

}  // namespace segcat::synth
