// `segcat eval detection --detections OUT --truth SYNTH` end to end on a hand-made detect output.
#include "segcat/output.hpp"
#include "segcat/synth.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <fstream>

namespace segcat::test {
namespace {

namespace fs = std::filesystem;

TEST(CliEvalDetection, ScoresADetectOutputFolderAgainstSyntheticTruth) {
  const TempDir tmp;
  const fs::path truth = tmp / "truth";
  CommandResult r = runSegcat(
      "synth --scene cabinet-orbit --path orbit --frames 2 --seed 1 "
      "--width 160 --height 120 --quiet -o '" +
      truth.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const synth::GroundTruthReader reader(truth);
  int cabinet = 0;
  for (const auto& o : reader.scene().objects)
    if (o.category == synth::kFileCabinet) cabinet = o.instance_id;
  ASSERT_GT(cabinet, 0);
  // Frame 0: the cabinet's exact mask as a file_cabinet (true). Frame 1: the same pixels called
  // a door (false door; the cabinet missed if in view).
  const fs::path out = tmp / "detect";
  fs::create_directories(out / "objects");
  std::ofstream jsonl(out / "frames.jsonl");
  for (int f = 0; f < 2; ++f) {
    const cv::Mat gt = reader.read(static_cast<std::size_t>(f)).instances;
    ASSERT_GT(cv::countNonZero(gt == cabinet), 0) << "cabinet not in frame " << f;
    cv::Mat mask(gt.size(), CV_16U, cv::Scalar(0));
    mask.setTo(1, gt == cabinet);
    cv::imwrite((out / "objects" / frameFileName(f)).string(), mask);
    jsonl << nlohmann::json{{"frame", f},
                            {"detections",
                             {{{"category", f == 0 ? "file_cabinet" : "door"}, {"instance", 1}}}}}
                 .dump()
          << '\n';
  }
  jsonl.close();
  r = runSegcat("eval detection --json --min-pixels 20 --detections '" + out.string() +
                "' --truth '" + truth.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto report = nlohmann::json::parse(r.out);
  EXPECT_EQ(report["frames"], 2);
  const auto& table = report["table"];
  EXPECT_EQ(table["file_cabinet"]["frames_with_detection"], 1);
  EXPECT_EQ(table["file_cabinet"]["true_detections"], 1);
  EXPECT_EQ(table["file_cabinet"]["fp"], 0.0);
  EXPECT_EQ(table["door"]["frames_with_detection"], 1);
  EXPECT_EQ(table["door"]["fp"], 1.0);
  const int in_view = table["file_cabinet"]["objects_in_view"];
  const int missed = table["file_cabinet"]["objects_missed"];
  EXPECT_EQ(in_view, 2);  // the orbit keeps the cabinet whole in view
  EXPECT_EQ(missed, 1);   // frame 1
  // Masks alone do not show the tracker's consistency: no trackable count, in JSON or as text.
  EXPECT_TRUE(table["file_cabinet"]["objects_trackable"].is_null());
  r = runSegcat("eval detection --min-pixels 20 --detections '" + out.string() + "' --truth '" +
                truth.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("| file_cabinet |   0 % |  50 % | 1 | 0 | 2 | 1 | – |"), std::string::npos)
      << r.out;

  // Bad input: no frames.jsonl is an error naming the file, exit 1.
  fs::remove(out / "frames.jsonl");
  r = runSegcat("eval detection --detections '" + out.string() + "' --truth '" + truth.string() +
                "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("frames.jsonl"), std::string::npos) << r.err;
  // --detections without --truth.
  r = runSegcat("eval detection --detections '" + out.string() + "'");
  EXPECT_EQ(r.exit_code, 1);
}

}  // namespace
}  // namespace segcat::test

namespace segcat::test {
namespace {

// Real keyframes (TUM fr3/cabinet via CubeSLAM): `eval detection --cabinet` learns as `learn
// --frame 0 --select-box` does on frames 0-19 and scores detection on frames 20-57 only
// (docs/detection.md, "Real"). Measured: 3 samples, FP 0 %, FN 7 % (2 of 30), mean box IoU 0.81,
// mask IoU 0.57 (the cabinet's other faces join by their convex creases); without poses FP 0 %,
// FN 23 %, box IoU 0.85. The box IoU bound is issue 16's target, the others leave margin.
TEST(CliEvalDetectionReal, TumCabinetLearnsOnEarlyFramesAndScoresLaterOnes) {
  SEGCAT_SHARED_DATA(dir, "tum-fr3-cabinet-cubeslam");
  CommandResult r = runSegcat("eval detection --cabinet " + shellQuote(dir) + " --quiet --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["selection"]["box"], "174,23,385,373");  // frame 0's box, 0-based
  EXPECT_EQ(j["learned"]["frames"], nlohmann::json({0, 19}));
  EXPECT_GE(j["learned"]["samples"].get<int>(), 2);
  EXPECT_EQ(j["test_frames"], nlohmann::json({20, 57}));
  EXPECT_EQ(j["unlabelled_frames_left_out"], nlohmann::json({20, 21, 22, 23, 33, 35, 53}));
  const nlohmann::json& c = j["table"]["file_cabinet"];
  EXPECT_EQ(c["objects_in_view"], 30);
  ASSERT_TRUE(c["fn"].is_number()) << c;
  EXPECT_LE(c["fn"].get<double>(), 0.2) << c;
  ASSERT_TRUE(c["fp"].is_number()) << c;
  EXPECT_LE(c["fp"].get<double>(), 0.1) << c;
  EXPECT_GE(c["mean_box_iou"].get<double>(), 0.7) << c;
  EXPECT_GE(c["mean_mask_iou"].get<double>(), 0.5) << c;
  // Without poses (motion from odometry): issue 16's FN ≤ 25 %, FP ≤ 10 %.
  r = runSegcat("eval detection --cabinet " + shellQuote(dir) + " --quiet --json --no-poses");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json odometry = nlohmann::json::parse(r.out)["table"]["file_cabinet"];
  ASSERT_TRUE(odometry["fn"].is_number() && odometry["fp"].is_number()) << odometry;
  EXPECT_LE(odometry["fn"].get<double>(), 0.25) << odometry;
  EXPECT_LE(odometry["fp"].get<double>(), 0.1) << odometry;
  EXPECT_GE(odometry["mean_box_iou"].get<double>(), 0.7) << odometry;
  // Bad input: no frame left to test on; a selection box outside the image.
  r = runSegcat("eval detection --cabinet " + shellQuote(dir) + " --quiet --learn-frames 58");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("none to test on"), std::string::npos) << r.err;
  r = runSegcat("eval detection --cabinet " + shellQuote(dir) +
                " --quiet --select-box 700,10,20,20");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("lies outside the 640x480 image"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace segcat::test
