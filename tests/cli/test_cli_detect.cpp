// `segcat detect` and `segcat map` end to end: a rendered cabinet orbit, a store learned from its
// ground truth, every SPEC §7 output checked; bad stores and categories leave old output alone.
#include "segcat/objects.hpp"
#include "segcat/output.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

namespace segcat::test {
namespace {

namespace fs = std::filesystem;

constexpr int kFrames = 30;
constexpr int kLearnFrames = 20;

// One rendered sequence and a store learned from its first frames (`segcat learn --from-labels`),
// shared by the tests.
class CliDetect : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    const CommandResult r =
        runSegcat("synth --scene cabinet-orbit --path orbit --frames " + std::to_string(kFrames) +
                  " --seed 3 --width 320 --height 240 --no-noise --quiet -o " + shellQuote(seq()));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const CommandResult learn =
        runSegcat("learn " + shellQuote(seq()) + " --from-labels " + shellQuote(seq()) +
                  " --category file_cabinet -t " + shellQuote(store_path()) + " --count " +
                  std::to_string(kLearnFrames) + " --quiet");
    ASSERT_EQ(learn.exit_code, 0) << learn.err;
    const TemplateStore store = loadTemplateStore(store_path().string());
    ASSERT_NE(store.find("file_cabinet"), nullptr);
    ASSERT_GE(store.templateCount(), 1u);
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path seq() { return dir_->path() / "seq"; }
  static fs::path store_path() { return dir_->path() / "store.json"; }
  static TempDir* dir_;
};
TempDir* CliDetect::dir_ = nullptr;

TEST_F(CliDetect, WritesEveryOutputWithTheKnownDetections) {
  const TempDir tmp;
  const fs::path out = tmp / "out";
  const CommandResult r =
      runSegcat("detect " + shellQuote(seq()) + " -t " + shellQuote(store_path()) + " -o " +
                shellQuote(out) + " --map --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* sub : {"labels", "objects", "overlay"}) {
    EXPECT_EQ(countFiles(out / sub), kFrames) << sub;
  }
  const std::vector<nlohmann::json> frames = readJsonLines(out / "frames.jsonl");
  ASSERT_EQ(frames.size(), static_cast<std::size_t>(kFrames));
  int with_cabinet = 0, partial = 0;
  for (const nlohmann::json& f : frames) {
    const int i = f["frame"].get<int>();
    ASSERT_TRUE(f.contains("pose")) << "synthetic frames have poses";
    for (const char* stage : {"segment", "features", "track", "match", "total"}) {
      EXPECT_TRUE(f["timing_ms"].contains(stage)) << stage;
    }
    EXPECT_FALSE(f["segments"].empty());
    const cv::Mat objects = readLabelImage(out / "objects" / frameFileName(i));
    double lo = 0, hi = 0;
    cv::minMaxLoc(objects, &lo, &hi);
    const auto& detections = f["detections"];
    EXPECT_EQ(static_cast<std::size_t>(hi), detections.size()) << "frame " << i;
    bool cabinet = false;
    for (const auto& d : detections) {
      EXPECT_EQ(d["category"], "file_cabinet");
      EXPECT_EQ(d["world"].size(), 3u);
      ASSERT_TRUE(d["partial"].is_boolean());
      partial += d["partial"].get<bool>();
      const int instance = d["instance"].get<int>();
      EXPECT_EQ(cv::countNonZero(objects == instance), d["pixels"].get<int>()) << "frame " << i;
      cabinet = true;
    }
    with_cabinet += cabinet;
  }
  // Learned on frames 0–14; the tracker needs a few frames before segments are consistent.
  EXPECT_GE(with_cabinet, kFrames - 8);

  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["frames"], kFrames);
  EXPECT_EQ(summary["frames_with_detection"]["file_cabinet"], with_cabinet);
  EXPECT_GE(summary["detections"]["file_cabinet"].get<int>(), with_cabinet);
  EXPECT_TRUE(summary["timing_ms"]["match"].contains("median"));

  // One cabinet in the scene: its sightings (the detections not cut by the border) fuse into one
  // object.
  const nlohmann::json map = nlohmann::json::parse(readFile(out / "map.json"));
  EXPECT_EQ(map["floor"]["up"], "+z");
  EXPECT_EQ(map["categories"]["file_cabinet"]["objects"], 1);
  EXPECT_EQ(map["categories"]["file_cabinet"]["sightings"].get<int>(),
            summary["detections"]["file_cabinet"].get<int>() - partial);
  EXPECT_TRUE(fs::exists(out / "map.png"));

  // `segcat map` rebuilds the same map from frames.jsonl, into another folder or in place.
  const CommandResult m = runSegcat("map " + shellQuote(out) + " -o " + shellQuote(tmp / "map"));
  ASSERT_EQ(m.exit_code, 0) << m.err;
  EXPECT_NE(m.out.find("1 object from"), std::string::npos) << m.out;
  // frames.jsonl holds positions to 0.1 mm, so the rebuilt mean may differ in the last digit.
  auto sameObjects = [&](const nlohmann::json& rebuilt) {
    ASSERT_EQ(rebuilt["objects"].size(), map["objects"].size());
    for (std::size_t k = 0; k < rebuilt["objects"].size(); ++k) {
      const auto& a = rebuilt["objects"][k];
      const auto& b = map["objects"][k];
      EXPECT_EQ(a["category"], b["category"]);
      EXPECT_EQ(a["sightings"], b["sightings"]);
      for (std::size_t c = 0; c < 3; ++c) {
        EXPECT_NEAR(a["position"][c].get<double>(), b["position"][c].get<double>(), 1e-3);
      }
    }
  };
  sameObjects(nlohmann::json::parse(readFile(tmp / "map" / "map.json")));
  fs::remove(out / "map.json");
  ASSERT_EQ(runSegcat("map " + shellQuote(out) + " --quiet").exit_code, 0);
  sameObjects(nlohmann::json::parse(readFile(out / "map.json")));
}

TEST_F(CliDetect, VideoHasOneFramePerDetectedFrame) {
  const TempDir tmp;
  const fs::path video = tmp / "detect.mp4";
  const CommandResult r =
      runSegcat("detect " + shellQuote(seq()) + " -t " + shellQuote(store_path()) + " -o " +
                shellQuote(tmp / "out") + " --video " + shellQuote(video) + " --count 10 --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  cv::VideoCapture capture(video.string(), cv::CAP_FFMPEG);
  ASSERT_TRUE(capture.isOpened());
  EXPECT_NEAR(capture.get(cv::CAP_PROP_FPS), 30.0, 0.01);  // the synthetic tour's timestamps
  int frames = 0;
  cv::Mat frame;
  while (capture.read(frame)) {
    EXPECT_EQ(frame.size(), cv::Size(320, 240));
    ++frames;
  }
  EXPECT_EQ(frames, 10);
  // The video shows the overlays: its first frame is close to overlay/000000.png (lossy codec).
  capture.open(video.string(), cv::CAP_FFMPEG);
  ASSERT_TRUE(capture.read(frame));
  const cv::Mat overlay = cv::imread((tmp / "out" / "overlay" / "000000.png").string());
  ASSERT_EQ(overlay.size(), frame.size());
  EXPECT_LT(cv::norm(overlay, frame, cv::NORM_L1) / static_cast<double>(overlay.total() * 3), 8.0);
}

TEST_F(CliDetect, BadStoresAndCategoriesLeaveTheOldOutputAlone) {
  const TempDir tmp;
  const fs::path out = tmp / "out";
  ASSERT_EQ(runSegcat("detect " + shellQuote(seq()) + " -t " + shellQuote(store_path()) + " -o " +
                      shellQuote(out) + " --count 3 --quiet")
                .exit_code,
            0);
  const std::string before = readFile(out / "frames.jsonl");
  ASSERT_FALSE(before.empty());

  const fs::path empty = tmp / "empty.json";
  TemplateStore no_templates;
  no_templates.category("door");
  saveTemplateStore(no_templates, empty.string());
  const fs::path broken = tmp / "broken.json";
  std::ofstream(broken) << "{\"format\": \"segcat-templates\", \"version\": 1, \"categories\": [";
  const fs::path missing = tmp / "missing.json";

  struct Case {
    std::string args;
    std::string file;  // named in the message
    std::string reason;
  };
  const std::vector<Case> cases = {
      {"-t " + shellQuote(empty), empty.string(), "no templates"},
      {"-t " + shellQuote(broken), broken.string(), ""},
      {"-t " + shellQuote(missing), missing.string(), ""},
      {"-t " + shellQuote(store_path()) + " --category door", store_path().string(), "'door'"},
  };
  for (const Case& c : cases) {
    const CommandResult r = runSegcat("detect " + shellQuote(seq()) + " " + c.args + " -o " +
                                      shellQuote(out) + " --overwrite --quiet");
    EXPECT_EQ(r.exit_code, 1) << c.args;
    EXPECT_EQ(r.err.rfind("segcat: " + c.file + ": ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(c.reason), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(readFile(out / "frames.jsonl"), before) << c.args;
  }
  // Without --overwrite an existing output is refused.
  EXPECT_NE(runSegcat("detect " + shellQuote(seq()) + " -t " + shellQuote(store_path()) + " -o " +
                      shellQuote(out) + " --count 2 --quiet")
                .exit_code,
            0);
  EXPECT_EQ(readFile(out / "frames.jsonl"), before);
  // map: not a detect folder, no poses.
  const CommandResult not_detect = runSegcat("map " + shellQuote(tmp / "nothing"));
  EXPECT_EQ(not_detect.exit_code, 1);
  EXPECT_NE(not_detect.err.find("nothing"), std::string::npos);
}

TEST_F(CliDetect, LiveViewRunsUnderXvfb) {
  if (std::system("command -v xvfb-run >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "xvfb-run is not installed (apt-get install xvfb)";
  }
  const TempDir tmp;
  const fs::path out = tmp / "out";
  const fs::path err = tmp / "stderr";
  // -n: our two Xvfb tests start their display search at different numbers, so that ctest -j
  // running both at once cannot race for the same display (xvfb-run -a alone starts both at 99).
  const std::string cmd = std::string("xvfb-run -a -n 181 '") + SEGCAT_BINARY + "' detect " +
                          shellQuote(seq()) + " -t " + shellQuote(store_path()) + " -o " +
                          shellQuote(out) + " --view --count 6 --quiet </dev/null >/dev/null 2>" +
                          shellQuote(err);
  ASSERT_EQ(std::system(cmd.c_str()), 0) << readFile(err);
  EXPECT_EQ(countFiles(out / "objects"), 6);
  // Without a display, or with one nobody serves, --view is a one-line error, not a crash.
  for (const std::string env : {"env -u DISPLAY", "env DISPLAY=:4242"}) {
    const fs::path x = tmp / "x";
    const std::string run = env + " '" + SEGCAT_BINARY + "' detect " + shellQuote(seq()) + " -t " +
                            shellQuote(store_path()) + " -o " + shellQuote(x) +
                            " --view --count 2 --quiet" + " </dev/null >/dev/null 2>" +
                            shellQuote(err);
    const int status = std::system(run.c_str());
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << env << ": " << readFile(err);
    EXPECT_EQ(readFile(err).rfind("segcat: --view: ", 0), 0u) << readFile(err);
    EXPECT_FALSE(fs::exists(x));
  }
}

}  // namespace
}  // namespace segcat::test
