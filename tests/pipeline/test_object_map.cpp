// ObjectMap: fusing hand-made world-frame detections into objects, map.json and the picture.
#include "segcat/core.hpp"
#include "segcat/object_map.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>

namespace segcat {
namespace {

// A camera at (x, y, 1.4) in a z-up world looking along +x (optical z forward, y down).
Eigen::Isometry3d cameraAt(double x, double y) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d(0, -1, 0);  // optical x → world −y
  r.col(1) = Eigen::Vector3d(0, 0, -1);  // optical y (down) → world −z
  r.col(2) = Eigen::Vector3d(1, 0, 0);   // optical z → world +x
  pose.linear() = r;
  pose.translation() = Eigen::Vector3d(x, y, 1.4);
  return pose;
}

// The same camera pitched down by `degrees` (its up vector tilts towards +x).
Eigen::Isometry3d pitchedCameraAt(double x, double y, double degrees) {
  const double p = degrees * 3.14159265358979 / 180.0;
  Eigen::Isometry3d pose = cameraAt(x, y);
  pose.linear().col(1) = Eigen::Vector3d(-std::sin(p), 0, -std::cos(p));  // optical y (down)
  pose.linear().col(2) = Eigen::Vector3d(std::cos(p), 0, -std::sin(p));   // optical z
  return pose;
}

MapSighting sighting(int frame, const std::string& category, double x, double y, double z = 0.5) {
  return {frame, category, Eigen::Vector3d(x, y, z), 0.5};
}

TEST(ObjectMap, RepeatedSightingsMergeDistantOnesDoNot) {
  ObjectMap map;
  const MapSighting f0[] = {sighting(0, "door", 2.0, 0.0), sighting(0, "door", 2.0, 2.0)};
  map.addFrame(0, cameraAt(0, 0), f0);
  const MapSighting f1[] = {sighting(1, "door", 2.05, 0.0)};  // 5 cm from the first door
  map.addFrame(1, cameraAt(0.1, 0), f1);
  ASSERT_EQ(map.objects().size(), 2u);
  EXPECT_EQ(map.objects()[0].sightings, 2);
  EXPECT_NEAR(map.objects()[0].position.x(), 2.025, 1e-12);
  EXPECT_NEAR(map.objects()[0].spread, 0.025, 1e-12);
  EXPECT_EQ(map.objects()[0].first_frame, 0);
  EXPECT_EQ(map.objects()[0].last_frame, 1);
  EXPECT_EQ(map.objects()[1].sightings, 1);
  EXPECT_NEAR(map.objects()[1].position.y(), 2.0, 1e-12);
  EXPECT_EQ(map.trajectory().size(), 2u);
  EXPECT_EQ(map.mappedObjectCount(), 2);
}

TEST(ObjectMap, DifferentCategoriesNeverMerge) {
  ObjectMap map;
  const MapSighting f0[] = {sighting(0, "chair", 1.0, 1.0)};
  map.addFrame(0, cameraAt(0, 0), f0);
  const MapSighting f1[] = {sighting(1, "file_cabinet", 1.0, 1.0)};  // same place
  map.addFrame(1, cameraAt(0, 0), f1);
  ASSERT_EQ(map.objects().size(), 2u);
  EXPECT_EQ(map.objects()[0].category, "chair");
  EXPECT_EQ(map.objects()[1].category, "file_cabinet");
}

TEST(ObjectMap, TwoDetectionsOfOneFrameAreTwoObjects) {
  ObjectMap map;
  // Two chairs 30 cm apart, inside the merge radius, seen together: never one object.
  const MapSighting f0[] = {sighting(0, "chair", 1.0, 0.0), sighting(0, "chair", 1.3, 0.0)};
  map.addFrame(0, cameraAt(0, 0), f0);
  ASSERT_EQ(map.objects().size(), 2u);
  // The next frame's sightings each join the nearer one.
  const MapSighting f1[] = {sighting(1, "chair", 1.32, 0.0), sighting(1, "chair", 0.98, 0.0)};
  map.addFrame(1, cameraAt(0, 0), f1);
  ASSERT_EQ(map.objects().size(), 2u);
  EXPECT_NEAR(map.objects()[0].position.x(), 0.99, 1e-12);
  EXPECT_NEAR(map.objects()[1].position.x(), 1.31, 1e-12);
}

TEST(ObjectMap, PiecesOfOneTallObjectAreOneObjectAlongTheFloor) {
  // A door's panel (centroid 1.25 m up) and, in the same frame, its lower part seen below a chair
  // in front of it (0.2 m up, 0.39 m along the wall): one door on the floor map.
  const MapSighting f0[] = {sighting(0, "door", 8.6, 1.49, 1.25),
                            sighting(0, "door", 8.99, 1.49, 0.2)};
  ObjectMap map;
  map.addFrame(0, cameraAt(5, 0), f0);
  ASSERT_EQ(map.objects().size(), 1u);
  EXPECT_EQ(map.objects()[0].sightings, 2);
  EXPECT_NEAR(map.objects()[0].position.x(), 8.795, 1e-12);
  EXPECT_NEAR(map.objects()[0].position.z(), 0.725, 1e-12);
  // Later frames of either piece join it, whatever their height.
  const MapSighting f1[] = {sighting(1, "door", 8.8, 1.49, 0.2)};
  map.addFrame(1, cameraAt(5.1, 0), f1);
  ASSERT_EQ(map.objects().size(), 1u);
  EXPECT_EQ(map.objects()[0].sightings, 3);

  // A camera pitched down 20° (as a walking robot's looks at the floor ahead): the floor is still
  // the world's x–y, so pieces 0.45 m apart along it and 1.05 m apart in height are one door
  // (along the tilted camera up they would be 0.78 m apart).
  const MapSighting pitched[] = {sighting(0, "door", 8.6, 1.49, 1.25),
                                 sighting(0, "door", 9.05, 1.49, 0.2)};
  ObjectMap from_pitched;
  from_pitched.addFrame(0, pitchedCameraAt(5, 0, 20), pitched);
  EXPECT_EQ(from_pitched.floor().up, 2);
  EXPECT_EQ(from_pitched.objects().size(), 1u);

  // In 3-D (along_floor off) the pieces are 1.12 m apart: two doors.
  ObjectMapParams params;
  params.along_floor = false;
  ObjectMap in_3d(params);
  in_3d.addFrame(0, cameraAt(5, 0), f0);
  EXPECT_EQ(in_3d.objects().size(), 2u);
}

TEST(ObjectMap, AChairsBackAndSeatInOneFrameAreOneChair) {
  // Back 0.83 m up, seat 0.51 m up and 0.28 m in front: more below than beside, one chair.
  const MapSighting f0[] = {sighting(0, "chair", 7.36, 1.30, 0.83),
                            sighting(0, "chair", 7.31, 1.02, 0.51)};
  ObjectMap map;
  map.addFrame(0, cameraAt(5, 0), f0);
  ASSERT_EQ(map.objects().size(), 1u);
  EXPECT_EQ(map.objects()[0].sightings, 2);
}

TEST(ObjectMap, SideBySideObjectsOfOneFrameStayTwo) {
  // Two chairs 0.4 m apart at the same height in one frame: within merge_radius along the floor,
  // but neither stands above the other, so they are two chairs.
  const MapSighting f0[] = {sighting(0, "chair", 3.0, 0.0, 0.5),
                            sighting(0, "chair", 3.0, 0.4, 0.5)};
  ObjectMap map;
  map.addFrame(0, cameraAt(0, 0), f0);
  ASSERT_EQ(map.objects().size(), 2u);
  EXPECT_EQ(map.objects()[0].sightings, 1);
  EXPECT_EQ(map.objects()[1].sightings, 1);
}

TEST(ObjectMap, MinSightingsAndJson) {
  ObjectMapParams params;
  params.min_sightings = 2;
  ObjectMap map(params);
  for (int f = 0; f < 3; ++f) {
    const MapSighting s[] = {sighting(f, "door", 3.0 + 0.01 * f, 0.0)};
    map.addFrame(f, cameraAt(f * 0.5, 0), s);
  }
  const MapSighting once[] = {sighting(3, "door", -3.0, 0.0)};
  map.addFrame(3, cameraAt(1.5, 0), once);
  EXPECT_EQ(map.objects().size(), 2u);
  EXPECT_EQ(map.mappedObjectCount(), 1);
  const nlohmann::json j = map.toJson();
  EXPECT_EQ(j["format"], "segcat-map");
  EXPECT_EQ(j["floor"]["right"], "x");
  EXPECT_EQ(j["floor"]["up_in_picture"], "y");
  EXPECT_EQ(j["floor"]["up"], "+z");
  ASSERT_EQ(j["objects"].size(), 1u);
  EXPECT_EQ(j["objects"][0]["sightings"], 3);
  EXPECT_EQ(j["categories"]["door"]["objects"], 1);
  EXPECT_EQ(j["categories"]["door"]["sightings"], 4);
  EXPECT_EQ(j["sightings"].size(), 4u);
  EXPECT_EQ(j["sightings"][3]["object"], nullptr);
  EXPECT_NEAR(j["trajectory_length_m"].get<double>(), 1.5, 1e-9);
  const cv::Mat picture = map.drawTopDown();
  EXPECT_EQ(picture.type(), CV_8UC3);
  EXPECT_GT(picture.cols, params.picture_size);
}

TEST(ObjectMap, FloorFollowsTheCamerasUp) {
  // A y-up world (camera optical y = world −y): the floor is z–x.
  ObjectMap map;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();  // x right, y down→−y, z forward→−z
  map.addFrame(0, pose, {});
  const ObjectMap::Floor f = map.floor();
  EXPECT_EQ(f.up, 1);
  EXPECT_TRUE(f.up_positive);
  EXPECT_EQ(f.right, 2);
  EXPECT_EQ(f.up_in_picture, 0);
}

TEST(ObjectMap, ReadsFramesJsonlAndRejectsBrokenFiles) {
  const test::TempDir tmp;
  const auto path = tmp / "frames.jsonl";
  {
    std::ofstream out(path);
    out << R"({"frame":0,"pose":{"t":[0,0,1.4],"q":[0,0,0,1]},"detections":[{"category":"door","world":[2,0,1]}]})"
        << "\n"
        << R"({"frame":1,"detections":[{"category":"door","centroid":[0,0,2]}]})"
        << "\n"
        << R"({"frame":2,"pose":{"t":[0.5,0,1.4],"q":[0,0,0,1]},"detections":[{"category":"door","world":[2.1,0,1]}]})"
        << "\n"
        // A partial view (cut by the image border): its centroid is no place of the object.
        << R"({"frame":3,"pose":{"t":[0.6,0,1.4],"q":[0,0,0,1]},"detections":[{"category":"door","world":[2.4,0,1],"partial":true},{"category":"chair","world":[5,0,1],"partial":true}]})"
        << "\n";
  }
  const ObjectMap map = objectMapFromFrames(path, {});
  ASSERT_EQ(map.objects().size(), 1u);
  EXPECT_EQ(map.objects()[0].sightings, 2);
  EXPECT_NEAR(map.objects()[0].position.x(), 2.05, 1e-9);
  EXPECT_EQ(map.trajectory().size(), 3u);

  EXPECT_THROW(objectMapFromFrames(tmp / "missing.jsonl", {}), Error);
  {
    std::ofstream out(tmp / "broken.jsonl");
    out << R"({"frame":0,"pose":{"t":[0,0,1.4],"q":[0,0,0,1]},"detections":[]})"
        << "\n{oops\n";
  }
  try {
    objectMapFromFrames(tmp / "broken.jsonl", {});
    FAIL() << "broken line accepted";
  } catch (const Error& e) {
    EXPECT_NE(e.reason().find("line 2"), std::string::npos) << e.what();
  }
  {
    std::ofstream out(tmp / "noposes.jsonl");
    out << R"({"frame":0,"detections":[]})"
        << "\n";
  }
  EXPECT_THROW(objectMapFromFrames(tmp / "noposes.jsonl", {}), Error);
  // A frame number that is no int (a float far beyond int converted with undefined behaviour).
  for (const char* frame : {"1e20", "-1", "2.5"}) {
    {
      std::ofstream out(tmp / "frame.jsonl");
      out << R"({"frame":)" << frame << R"(,"pose":{"t":[0,0,1.4],"q":[0,0,0,1]},"detections":[]})"
          << "\n";
    }
    try {
      objectMapFromFrames(tmp / "frame.jsonl", {});
      ADD_FAILURE() << "frame " << frame << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(e.reason().find("frame must be a whole number"), std::string::npos) << e.what();
    }
  }
}

TEST(ObjectMap, AbsurdPosesAndPositionsAreErrorsAndAWideMapDrawsQuickly) {
  ObjectMap map;
  const MapSighting far{0, "door", Eigen::Vector3d(1e308, 0, 0), 1.0};
  try {
    map.addFrame(0, cameraAt(0, 0), std::span<const MapSighting>(&far, 1));
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "object map: frame 0: door detection position is not finite or beyond 1e6 m");
  }
  Eigen::Isometry3d inf = cameraAt(0, 0);
  inf.translation().x() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(map.addFrame(1, inf, {}), Error);
  EXPECT_TRUE(map.trajectory().empty());
  // The largest map allowed (2000 km across) draws a coarser grid instead of 2e6 lines.
  const MapSighting edge{2, "door", Eigen::Vector3d(1e6, 1e6, 1), 1.0};
  map.addFrame(2, cameraAt(-1e6, -1e6), std::span<const MapSighting>(&edge, 1));
  const auto start = std::chrono::steady_clock::now();
  const cv::Mat picture = map.drawTopDown();
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(2));
  EXPECT_FALSE(picture.empty());
}

}  // namespace
}  // namespace segcat
