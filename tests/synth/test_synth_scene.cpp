// Scenes, paths, the written folder and the ground-truth reader.
#include "segcat/synth.hpp"
#include "test_support.hpp"

#include <opencv2/imgcodecs.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace segcat::synth {
namespace {

namespace fs = std::filesystem;

// Non-comment lines of a TUM list file, split into fields.
std::vector<std::vector<std::string>> tumLines(const fs::path& p) {
  std::ifstream in(p);
  std::vector<std::vector<std::string>> lines;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::vector<std::string> fields;
    std::string f;
    while (ss >> f) fields.push_back(f);
    lines.push_back(fields);
  }
  return lines;
}

// Numbers equal within `tol`, everything else exactly.
bool jsonNear(const nlohmann::json& a, const nlohmann::json& b, double tol) {
  if (a.is_number() && b.is_number()) return std::abs(a.get<double>() - b.get<double>()) <= tol;
  if (a.type() != b.type() || a.size() != b.size()) return false;
  if (a.is_object()) {
    for (const auto& [key, value] : a.items()) {
      if (!b.contains(key) || !jsonNear(value, b.at(key), tol)) return false;
    }
    return true;
  }
  if (a.is_array()) {
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (!jsonNear(a[i], b[i], tol)) return false;
    }
    return true;
  }
  return a == b;
}

SynthParams small() {
  SynthParams params;
  params.setResolution(96, 72);
  return params;
}

TEST(SynthScene, CategoryNamesRoundTrip) {
  for (int c = 0; c < kCategoryCount; ++c) EXPECT_EQ(categoryFromName(categoryName(c)), c);
  EXPECT_STREQ(categoryName(kFileCabinet), "file_cabinet");
  EXPECT_STREQ(categoryName(42), "unknown");
  EXPECT_EQ(categoryFromName("sofa"), -1);
}

TEST(SynthScene, OfficeTourHasEveryCategorySeveralTimes) {
  const Scene scene = makeScene("office-tour", 1);
  std::map<int, int> count;
  std::set<int> instances, parts;
  for (const SceneObject& o : scene.objects) {
    ++count[o.category];
    EXPECT_TRUE(instances.insert(o.instance_id).second);
    for (const Part& p : o.parts) EXPECT_TRUE(parts.insert(p.part_id).second);
  }
  for (int c : {kDoor, kFileCabinet, kChair, kRefrigerator, kPaper, kTable, kDistractor}) {
    EXPECT_GE(count[c], 2) << categoryName(c);
  }
  EXPECT_GE(count[kBackground], 6);
  EXPECT_FALSE(scene.lights.empty());
  EXPECT_GE(scene.rig.route.size(), 2u);
  // File cabinets have 2–4 drawers and a dark interior that shows through the gaps.
  for (const SceneObject& o : scene.objects) {
    if (o.category != kFileCabinet) continue;
    int drawers = 0;
    bool interior = false;
    for (const Part& p : o.parts) {
      drawers += p.name.rfind("drawer_", 0) == 0;
      interior |= p.name == "interior";
    }
    EXPECT_GE(drawers, 2);
    EXPECT_LE(drawers, 4);
    EXPECT_TRUE(interior);
  }
}

TEST(SynthScene, SeedsChangeScenesDeterministically) {
  for (const std::string& preset : presetNames()) {
    const nlohmann::json a = sceneToJson(makeScene(preset, 1));
    EXPECT_EQ(a, sceneToJson(makeScene(preset, 1))) << preset;
    EXPECT_NE(a, sceneToJson(makeScene(preset, 2))) << preset;
  }
}

TEST(SynthScene, UnknownPresetIsAnError) {
  try {
    makeScene("office-tur", 1);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown scene preset"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("office-tur"), std::string::npos);
  }
}

TEST(SynthScene, JsonRoundTripKeepsTheScene) {
  const test::TempDir tmp;
  const Scene scene = makeScene("cabinet-orbit", 3);
  saveSceneJson(scene, tmp / "scene.json");
  const Scene back = loadSceneJson(tmp / "scene.json");
  EXPECT_TRUE(jsonNear(sceneToJson(scene), sceneToJson(back), 1e-9));
  EXPECT_EQ(back.objects.size(), scene.objects.size());
}

TEST(SynthScene, MinimalUserSceneFileWorks) {
  const test::TempDir tmp;
  std::ofstream(tmp / "mine.json") << R"({"objects": [
    {"category": "background", "parts": [{"primitive": "box", "position": [3, 0, 0], "size": [0.1, 10, 10]}]},
    {"category": "chair", "position": [2, 0, 0], "yaw_deg": 90,
     "parts": [{"name": "seat", "primitive": "box", "position": [0, 0, 0.45], "size": [0.45, 0.45, 0.06], "rgb": [200, 30, 30]}]}],
    "camera": {"default_path": "static", "static_eye": [0, 0, 0.45], "target": [2, 0, 0.45]}})";
  const Scene scene = loadSceneJson(tmp / "mine.json");
  ASSERT_EQ(scene.objects.size(), 2u);
  EXPECT_EQ(scene.objects[1].category, kChair);
  EXPECT_EQ(scene.objects[1].instance_id, 2);
  SynthParams params = small();
  params.sensor.enabled = false;
  const auto poses = makeCameraPath(scene, PathKind::still, 1, 1, params.path);
  Renderer renderer(scene, params, 1);
  RgbdFrame frame;
  FrameTruth truth;
  renderer.render(poses[0], 0, frame, truth);
  EXPECT_EQ(truth.categories.at<std::uint8_t>(36, 48), kChair);
  EXPECT_NEAR(frame.depth.at<float>(36, 48), 2.0 - 0.225, 1e-4);
}

TEST(SynthScene, BrokenSceneFilesNameFileAndReason) {
  const test::TempDir tmp;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{\"objects\": [", "not valid JSON"},
      {"[]", "must be a JSON object"},
      {"{}", "missing 'objects'"},
      {R"({"objects": [{"parts": [{"primitive": "sphere", "size": [1,1,1]}]}]})",
       "objects[0].parts[0].primitive: unknown 'sphere'"},
      {R"({"objects": [{"parts": [{"size": [1,1]}]}]})", "objects[0].parts[0].size"},
      {R"({"objects": [{"category": "sofa", "parts": [{"size": [1,1,1]}]}]})", "unknown 'sofa'"},
      {R"({"objects": [{"parts": []}]})", "non-empty"},
      {R"({"objects": [{"instance": 3, "parts": [{"size": [1,1,1]}]}, {"instance": 3, "parts": [{"size": [1,1,1]}]}]})",
       "duplicate instance id 3"},
      {R"({"objects": [{"parts": [{"size": [1,-1,1]}]}]})", "size must be positive"},
      {R"({"camera": {"default_path": "fly"}, "objects": []})", "unknown path 'fly'"},
  };
  for (const auto& [text, reason] : cases) {
    const fs::path file = tmp / "bad.json";
    std::ofstream(file, std::ios::trunc) << text;
    try {
      loadSceneJson(file);
      ADD_FAILURE() << "no error for " << text;
    } catch (const Error& e) {
      EXPECT_EQ(e.file(), file.string());
      EXPECT_NE(e.reason().find(reason), std::string::npos) << e.reason() << " for " << text;
    }
  }
  EXPECT_THROW(loadSceneJson(tmp / "missing.json"), Error);
}

TEST(SynthPath, PathsHaveTheRequestedShape) {
  const Scene scene = makeScene("office-tour", 1);
  PathParams params;
  const auto robot = makeCameraPath(scene, PathKind::robot, 300, 1, params);
  ASSERT_EQ(robot.size(), 300u);
  for (const auto& pose : robot) {
    EXPECT_GE(pose.translation().z(), params.height_min - 0.01);
    EXPECT_LE(pose.translation().z(), params.height_max + 0.01);
    EXPECT_NEAR(pose.linear().determinant(), 1.0, 1e-9);
  }
  // Driving at robot_speed: 10 s at 0.6 m/s (minus the start of the turn at corners).
  EXPECT_NEAR((robot.back().translation() - robot.front().translation()).head<2>().norm(),
              params.robot_speed * 299 / params.fps, 0.05);
  // Slow motion between frames (30 Hz).
  for (std::size_t i = 1; i < robot.size(); ++i) {
    EXPECT_LT((robot[i].translation() - robot[i - 1].translation()).norm(), 0.03);
    const double angle =
        Eigen::AngleAxisd(robot[i - 1].linear().transpose() * robot[i].linear()).angle();
    EXPECT_LT(angle, 0.05);
  }
  const auto still = makeCameraPath(scene, PathKind::still, 3, 1, params);
  EXPECT_TRUE(still[0].isApprox(still[2]));
  const Scene cab = makeScene("cabinet-orbit", 1);
  const auto orbit = makeCameraPath(cab, PathKind::orbit, 60, 1, params);
  for (const auto& pose : orbit) {
    EXPECT_NEAR((pose.translation() - cab.rig.target).head<2>().norm(), cab.rig.orbit_radius, 1e-9);
    // Looking at the target: it projects onto the optical axis.
    const Eigen::Vector3d t = pose.inverse() * cab.rig.target;
    EXPECT_NEAR(t.x() / t.z(), 0, 1e-9);
    EXPECT_NEAR(t.y() / t.z(), 0, 1e-9);
  }
  const auto hand = makeCameraPath(scene, PathKind::handheld, 90, 1, params);
  EXPECT_EQ(hand.size(), 90u);
  EXPECT_THROW(pathKindFromName("fly"), Error);
  Scene no_route = cab;
  no_route.rig.route.clear();
  EXPECT_THROW(makeCameraPath(no_route, PathKind::robot, 3, 1, params), Error);
}

// The recognition helpers learn from office-tour: every category must be fully in view at 1–4 m in
// many frames of the default 300-frame robot path.
TEST(SynthScene, OfficeTourShowsEveryCategoryFullyAtOneToFourMetres) {
  const Scene scene = makeScene("office-tour", 1);
  SynthParams params;
  params.setResolution(160, 120);
  params.sensor.enabled = false;
  const auto poses = makeCameraPath(scene, PathKind::robot, 300, 1, params.path);
  Renderer renderer(scene, params, 1);
  const Intrinsics k = params.intrinsics();
  std::map<int, int> frames_with;
  RgbdFrame frame;
  FrameTruth truth;
  for (std::size_t i = 0; i < poses.size(); i += 3) {
    renderer.render(poses[i], static_cast<int>(i), frame, truth);
    std::set<int> seen;
    for (const SceneObject& o : scene.objects) {
      if (o.category == kBackground || o.category == kTable || o.category == kDistractor) continue;
      const Eigen::Isometry3d camera_from_object = poses[i].inverse() * o.world_from_object;
      bool inside = true;
      for (int c = 0; c < 8 && inside; ++c) {
        const Eigen::Vector3d p =
            camera_from_object * Eigen::Vector3d(c & 1 ? o.bbox_max.x() : o.bbox_min.x(),
                                                 c & 2 ? o.bbox_max.y() : o.bbox_min.y(),
                                                 c & 4 ? o.bbox_max.z() : o.bbox_min.z());
        const double u = k.fx * p.x() / p.z() + k.cx, v = k.fy * p.y() / p.z() + k.cy;
        inside = p.z() > 0 && u > 1 && u < k.width - 2 && v > 1 && v < k.height - 2;
      }
      if (!inside) continue;
      // Distance: the median depth of its visible pixels (what a recogniser sees).
      std::vector<float> depths;
      for (int v = 0; v < k.height; ++v) {
        for (int u = 0; u < k.width; ++u) {
          if (truth.instances.at<std::uint16_t>(v, u) == o.instance_id) {
            depths.push_back(truth.ideal_depth.at<float>(v, u));
          }
        }
      }
      if (depths.size() < 12) continue;  // hidden behind something
      std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
      const double distance = depths[depths.size() / 2];
      if (distance < 1.0 || distance > 4.0) continue;
      seen.insert(o.category);
    }
    for (int c : seen) ++frames_with[c];
  }
  for (int c : {kDoor, kFileCabinet, kChair, kRefrigerator, kPaper}) {
    std::printf("office-tour seed 1: %s fully in view at 1-4 m in %d of 100 frames\n",
                categoryName(c), frames_with[c]);
    EXPECT_GE(frames_with[c], 10) << categoryName(c);
  }
}

TEST(SynthSequence, WrittenFolderIsTumWithGroundTruth) {
  const test::TempDir tmp;
  const fs::path out = tmp / "seq";
  const Scene scene = makeScene("office-tour", 5);
  const SynthParams params = small();
  WriteOptions options;
  options.frames = 4;
  options.seed = 5;
  int calls = 0;
  writeSequence(scene, params, options, out, [&](int i, const RgbdFrame&, const FrameTruth&) {
    EXPECT_EQ(i, calls);
    ++calls;
  });
  EXPECT_EQ(calls, 4);
  for (const char* f :
       {"rgb.txt", "depth.txt", "groundtruth.txt", "scene.json", "intrinsics.txt"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  EXPECT_EQ(test::readFile(out / "intrinsics.txt"),
            "78.750000 78.750000 47.500000 35.500000 96 72\n");
  const auto rgb = tumLines(out / "rgb.txt"), depth = tumLines(out / "depth.txt"),
             gt = tumLines(out / "groundtruth.txt");
  ASSERT_EQ(rgb.size(), 4u);
  ASSERT_EQ(depth.size(), 4u);
  ASSERT_EQ(gt.size(), 4u);
  const auto poses = makeCameraPath(scene, PathKind::robot, 4, 5, params.path);
  SynthSource source(scene, poses, params, 5);
  RgbdFrame frame;
  for (std::size_t i = 0; i < 4; ++i) {
    ASSERT_TRUE(source.next(frame));
    EXPECT_NEAR(std::stod(rgb[i][0]), i / 30.0, 1e-6);
    EXPECT_EQ(rgb[i][0], depth[i][0]);
    EXPECT_EQ(rgb[i][0], gt[i][0]);
    ASSERT_EQ(gt[i].size(), 8u);
    const Eigen::Quaterniond q(std::stod(gt[i][7]), std::stod(gt[i][4]), std::stod(gt[i][5]),
                               std::stod(gt[i][6]));
    EXPECT_TRUE(q.toRotationMatrix().isApprox(poses[i].linear(), 1e-7));
    EXPECT_NEAR(std::stod(gt[i][1]), poses[i].translation().x(), 1e-6);
    EXPECT_NEAR(std::stod(gt[i][3]), poses[i].translation().z(), 1e-6);
    // Images: the same as rendering in memory; depth 16-bit ×5000.
    const cv::Mat color = cv::imread((out / rgb[i][1]).string(), cv::IMREAD_UNCHANGED);
    const cv::Mat depth16 = cv::imread((out / depth[i][1]).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(color.type(), CV_8UC3);
    ASSERT_EQ(depth16.type(), CV_16U);
    EXPECT_EQ(cv::norm(color, frame.color, cv::NORM_INF), 0);
    cv::Mat depth_m;
    depth16.convertTo(depth_m, CV_32F, 1.0 / 5000);
    EXPECT_LE(cv::norm(depth_m, frame.depth, cv::NORM_INF), 0.5 / 5000 + 1e-6);
    EXPECT_GT(cv::countNonZero(depth16), 0);
    // Ground truth through the reader.
    const SynthGroundTruth truth = loadGroundTruth(out, i);
    EXPECT_EQ(cv::norm(truth.instances, source.truth().instances, cv::NORM_INF), 0);
    EXPECT_EQ(cv::norm(truth.categories, source.truth().categories, cv::NORM_INF), 0);
    EXPECT_EQ(cv::norm(truth.parts, source.truth().parts, cv::NORM_INF), 0);
    EXPECT_TRUE(truth.world_from_camera.isApprox(poses[i], 1e-6));
    EXPECT_EQ(truth.objects.size(), scene.objects.size());
  }
  EXPECT_FALSE(source.next(frame));
  const GroundTruthReader reader(out);
  EXPECT_EQ(reader.size(), 4u);
  EXPECT_TRUE(jsonNear(sceneToJson(reader.scene()), sceneToJson(scene), 1e-9));
  EXPECT_THROW(reader.read(4), Error);
  fs::remove(out / "parts" / "000002.png");
  EXPECT_THROW(reader.read(2), Error);
  EXPECT_THROW(GroundTruthReader(tmp / "nothing"), Error);
  EXPECT_THROW(GroundTruthReader(tmp.path()), Error);
}

TEST(SynthSequence, SameSeedSameBytesDifferentSeedDifferentFiles) {
  const test::TempDir tmp;
  const SynthParams params = small();
  WriteOptions options;
  options.frames = 3;
  auto write = [&](std::uint32_t seed, const std::string& name) {
    options.seed = seed;
    writeSequence(makeScene("office-tour", seed), params, options, tmp / name);
    return tmp / name;
  };
  const fs::path a = write(7, "a"), b = write(7, "b"), c = write(8, "c");
  int compared = 0;
  for (const auto& entry : fs::recursive_directory_iterator(a)) {
    if (!entry.is_regular_file()) continue;
    const fs::path rel = fs::relative(entry.path(), a);
    EXPECT_EQ(test::readFile(entry.path()), test::readFile(b / rel)) << rel;
    ++compared;
  }
  EXPECT_EQ(compared, 5 + 5 * 3);
  EXPECT_NE(test::readFile(a / "scene.json"), test::readFile(c / "scene.json"));
  EXPECT_NE(test::readFile(a / "rgb" / "000001.png"), test::readFile(c / "rgb" / "000001.png"));
}

TEST(SynthSequence, RefusesNonEmptyFolderAndFailedRunsLeaveNothing) {
  const test::TempDir tmp;
  const fs::path out = tmp / "seq";
  fs::create_directories(out);
  std::ofstream(out / "keep.txt") << "precious";
  const Scene scene = makeScene("tabletop-static", 1);
  WriteOptions options;
  options.frames = 2;
  options.path = PathKind::still;
  EXPECT_THROW(writeSequence(scene, small(), options, out), Error);
  EXPECT_EQ(test::readFile(out / "keep.txt"), "precious");
  // A run that fails (no route for a robot path) does not touch the folder either.
  options.overwrite = true;
  options.path = PathKind::robot;
  Scene no_route = scene;
  no_route.rig.route.clear();
  EXPECT_THROW(writeSequence(no_route, small(), options, out), Error);
  EXPECT_EQ(test::readFile(out / "keep.txt"), "precious");
  options.frames = 0;
  EXPECT_THROW(writeSequence(scene, small(), options, out), Error);
  EXPECT_EQ(test::readFile(out / "keep.txt"), "precious");
  // --overwrite replaces it; nothing of the staging is left beside it.
  options.frames = 2;
  options.path = PathKind::still;
  writeSequence(scene, small(), options, out);
  EXPECT_FALSE(fs::exists(out / "keep.txt"));
  EXPECT_TRUE(fs::exists(out / "rgb" / "000001.png"));
  int siblings = 0;
  for (const auto& e : fs::directory_iterator(tmp.path())) siblings += e.path() != out;
  EXPECT_EQ(siblings, 0);
}

TEST(SynthConfig, ParamsRoundTripThroughJson) {
  SynthParams params;
  params.sensor.max_range = 3.5;
  params.path.robot_speed = 1.1;
  params.width = 320;
  const nlohmann::json j = params;
  const SynthParams back = j.get<SynthParams>();
  EXPECT_EQ(back.sensor.max_range, 3.5);
  EXPECT_EQ(back.path.robot_speed, 1.1);
  EXPECT_EQ(back.width, 320);
  // Missing keys keep their defaults.
  const SynthParams partial = nlohmann::json{{"sensor", {{"enabled", false}}}}.get<SynthParams>();
  EXPECT_FALSE(partial.sensor.enabled);
  EXPECT_EQ(partial.sensor.noise_a, SensorParams{}.noise_a);
  EXPECT_EQ(partial.fx, 525.0);
}

}  // namespace
}  // namespace segcat::synth

namespace segcat::synth {
namespace {

// The io module's TUM reader takes the written folder as an ordinary input: same frames, poses
// and intrinsics as rendering in memory.
TEST(SynthSequence, TumReaderReadsTheWrittenFolder) {
  const test::TempDir tmp;
  const std::filesystem::path out = tmp / "seq";
  const Scene scene = makeScene("cabinet-orbit", 9);
  SynthParams params;
  params.setResolution(96, 72);
  WriteOptions options;
  options.frames = 3;
  options.seed = 9;
  options.path = PathKind::orbit;
  writeSequence(scene, params, options, out);
  const auto source = openSource(out.string(), SourceOptions{});
  EXPECT_EQ(source->format(), "tum");
  ASSERT_TRUE(source->size().has_value());
  EXPECT_EQ(*source->size(), 3u);
  SynthSource memory(scene, makeCameraPath(scene, PathKind::orbit, 3, 9, params.path), params, 9);
  RgbdFrame read, rendered;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(source->next(read)) << i;
    ASSERT_TRUE(memory.next(rendered));
    EXPECT_EQ(read.intrinsics, params.intrinsics());
    EXPECT_NEAR(read.timestamp, rendered.timestamp, 1e-6);
    ASSERT_TRUE(read.world_from_camera.has_value());
    EXPECT_TRUE(read.world_from_camera->isApprox(*rendered.world_from_camera, 1e-6));
    EXPECT_EQ(cv::norm(read.color, rendered.color, cv::NORM_INF), 0);
    EXPECT_LE(cv::norm(read.depth, rendered.depth, cv::NORM_INF), 0.5 / 5000 + 1e-6);
  }
  EXPECT_FALSE(source->next(read));
}

}  // namespace
}  // namespace segcat::synth
