// ROS 1 bags end to end: the first 7-Scenes frames written into a bag (bgr8 colour, 16UC1 mm depth,
// CameraInfo, PoseStamped poses) give `segcat detect` the same frames.jsonl as the folder; bad bags
// are one line, exit 1.
#include "segcat/io.hpp"
#include "test_support.hpp"

#if SEGCAT_WITH_ROSBAG
#include "io/rosbag_writer.hpp"
#endif

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <fstream>

namespace segcat::test {
namespace {

namespace fs = std::filesystem;

#if SEGCAT_WITH_ROSBAG

constexpr int kFrames = 20;

// Frames 0..kFrames-1 of `folder` as a bag with the default topics and `/pose`.
void writeBagFrom(const fs::path& folder, const fs::path& file) {
  SourceOptions o;
  o.count = kFrames;
  const auto source = openSource(folder.string(), o);
  bag::BagWriter w(file.string(), bag::BagWriter::Compression::kLz4);
  RgbdFrame frame;
  int n = 0;
  while (source->next(frame)) {
    const double t = frame.timestamp;
    bag::CameraInfoMessage info;
    info.width = static_cast<std::uint32_t>(frame.color.cols);
    info.height = static_cast<std::uint32_t>(frame.color.rows);
    info.k = {frame.intrinsics.fx,
              0,
              frame.intrinsics.cx,
              0,
              frame.intrinsics.fy,
              frame.intrinsics.cy,
              0,
              0,
              1};
    if (n == 0) w.cameraInfo("/camera/rgb/camera_info", t, info);
    bag::ImageMessage color;
    color.stamp = t;
    color.encoding = "bgr8";
    color.width = info.width;
    color.height = info.height;
    color.step = info.width * 3;
    const cv::Mat c = frame.color.clone();  // continuous
    color.data.assign(c.data, c.data + c.total() * 3);
    w.image("/camera/rgb/image_color", color);
    bag::ImageMessage depth = color;
    depth.encoding = "16UC1";
    depth.step = info.width * 2;
    cv::Mat mm;
    frame.depth.convertTo(mm, CV_16U, 1000.0);  // back to the folder's millimetres (rounded)
    depth.data.assign(mm.data, mm.data + mm.total() * 2);
    w.image("/camera/depth/image", depth);
    if (frame.world_from_camera) {
      bag::PoseMessage p;
      p.stamp = t;
      p.parent = "world";
      const Eigen::Quaterniond q(frame.world_from_camera->linear());
      p.rotation = {q.x(), q.y(), q.z(), q.w()};
      const Eigen::Vector3d x = frame.world_from_camera->translation();
      p.position = {x.x(), x.y(), x.z()};
      w.pose("/pose", p);
    }
    ++n;
  }
  w.close();
  ASSERT_EQ(n, kFrames);
}

// Compares two JSON values: numbers to `tolerance` (bag stamps are whole nanoseconds), under
// "pose" and "world" to 3e-4 (see the test; world is written to 0.1 mm), everything else exactly;
// `timing_ms` and `name` are left out.
void expectSameJson(const nlohmann::json& a, const nlohmann::json& b, const std::string& where,
                    double tolerance) {
  if (a.is_number() && b.is_number()) {
    EXPECT_NEAR(a.get<double>(), b.get<double>(), tolerance) << where;
    return;
  }
  ASSERT_EQ(a.type(), b.type()) << where;
  if (a.is_object()) {
    ASSERT_EQ(a.size(), b.size()) << where << ": " << a.dump() << " vs " << b.dump();
    for (auto it = a.begin(); it != a.end(); ++it) {
      if (it.key() == "timing_ms" || it.key() == "name") continue;
      ASSERT_TRUE(b.contains(it.key())) << where << "." << it.key();
      const bool posed = it.key() == "pose" || it.key() == "world";
      expectSameJson(it.value(), b[it.key()], where + "." + it.key(), posed ? 3e-4 : tolerance);
    }
  } else if (a.is_array()) {
    ASSERT_EQ(a.size(), b.size()) << where;
    for (std::size_t i = 0; i < a.size(); ++i) {
      expectSameJson(a[i], b[i], where + "[" + std::to_string(i) + "]", tolerance);
    }
  } else {
    EXPECT_EQ(a, b) << where;
  }
}

TEST(CliRosbag, DetectOnABagOfTheSevenScenesFramesEqualsDetectOnTheFolder) {
  SEGCAT_SHARED_DATA(folder, "7scenes-redkitchen-tsdf");
  const TempDir tmp;
  const fs::path bag = tmp / "redkitchen.bag";
  writeBagFrom(folder, bag);

  const CommandResult info = runSegcat("info " + shellQuote(bag) + " --pose-topic /pose --json");
  ASSERT_EQ(info.exit_code, 0) << info.err;
  EXPECT_EQ(info.err, "");
  const nlohmann::json j = nlohmann::json::parse(info.out);
  EXPECT_EQ(j["format"], "rosbag");
  EXPECT_EQ(j["frames"], kFrames);

  // A template learned on the folder, so that detect has something to find.
  const fs::path store = tmp / "store.json";
  const CommandResult learn =
      runSegcat("learn " + shellQuote(folder) + " --category chair -t " + shellQuote(store) +
                " --frame 0 --select-box 160,140,120,200 --count 20 --quiet");  // the chair
  ASSERT_EQ(learn.exit_code, 0) << learn.err;

  // The default motion (the poses): the folder's 4×4 matrices are read as the rotation of their
  // unit quaternion, which is what the bag's PoseStamped carries.
  const CommandResult a = runSegcat("detect " + shellQuote(folder) + " -t " + shellQuote(store) +
                                    " -o " + shellQuote(tmp / "folder") + " --count " +
                                    std::to_string(kFrames) + " --no-overlay --quiet");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const CommandResult b =
      runSegcat("detect " + shellQuote(bag) + " --pose-topic /pose -t " + shellQuote(store) +
                " -o " + shellQuote(tmp / "bag") + " --no-overlay --quiet");
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_EQ(b.err, "");
  const std::vector<nlohmann::json> fa = readJsonLines(tmp / "folder" / "frames.jsonl");
  const std::vector<nlohmann::json> fb = readJsonLines(tmp / "bag" / "frames.jsonl");
  ASSERT_EQ(fa.size(), static_cast<std::size_t>(kFrames));
  ASSERT_EQ(fb.size(), fa.size());
  std::size_t detections = 0, segments = 0;
  for (std::size_t i = 0; i < fa.size(); ++i) {
    expectSameJson(fa[i], fb[i], "frame " + std::to_string(i), 1e-6);
    detections += fa[i]["detections"].size();
    segments += fa[i]["segments"].size();
  }
  EXPECT_GT(segments, 20u * kFrames);
  EXPECT_EQ(fb[0]["name"], "0.000000");  // bag frames are named by their stamp
  EXPECT_EQ(fb[1]["name"], "0.033333");
  std::cout << "bag vs folder: " << fa.size() << " frames, " << segments << " segments, "
            << detections << " detections equal\n";
  // The label images are the same too.
  for (int i = 0; i < kFrames; i += 7) {
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", i);
    EXPECT_EQ(readFile(tmp / "folder" / "labels" / name), readFile(tmp / "bag" / "labels" / name))
        << name;
  }
}

TEST(CliRosbag, BadBagsAreOneLineWithExitStatusOne) {
  const TempDir tmp;
  { std::ofstream(tmp / "garbage.bag") << "#ROSBAG V2.0\n\x01\x02 not a bag"; }
  CommandResult r = runSegcat("info " + shellQuote(tmp / "garbage.bag"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(
      r.err.rfind("segcat: " + (tmp / "garbage.bag").string() + ": not a readable ROS 1 bag", 0),
      0u)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  {
    bag::BagWriter w((tmp / "one.bag").string());
    bag::ImageMessage m;
    m.stamp = 1.0;
    m.encoding = "bgr8";
    m.width = 2;
    m.height = 1;
    m.step = 6;
    m.data = {1, 2, 3, 4, 5, 6};
    w.image("/rgb", m);
    w.close();
  }
  r = runSegcat("segment " + shellQuote(tmp / "one.bag") + " --color-topic /rgb -o " +
                shellQuote(tmp / "out"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err, "segcat: " + (tmp / "one.bag").string() +
                       ": no topic /camera/depth/image (--depth-topic); the bag has /rgb "
                       "(sensor_msgs/Image)\n");
  EXPECT_FALSE(fs::exists(tmp / "out"));
  r = runSegcat("track " + shellQuote(tmp / "one.bag") + " --intrinsics 500,500,1,0.5" +
                " --color-topic /rgb --depth-topic /rgb -o " + shellQuote(tmp / "out"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err, "segcat: " + (tmp / "one.bag").string() +
                       ": topic /rgb: depth encoding 'bgr8' is not supported (expected 16UC1 or "
                       "32FC1)\n");
}

#endif

}  // namespace
}  // namespace segcat::test
