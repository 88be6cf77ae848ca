// `segcat learn` end to end on a short rendered sequence: ground-truth and scripted selection,
// adding to a store, and bad input that must leave the store untouched.
#include "segcat/objects.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>
#include <memory>
#include <sstream>

namespace segcat::test {
namespace {

namespace fs = std::filesystem;

// cabinet-orbit seed 1, 20 frames at 320 × 240: the file cabinet in view the whole time.
class CliLearn : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<TempDir>();
    const CommandResult r = runSegcat(
        "synth --scene cabinet-orbit --frames 20 --seed 1 --width 320 "
        "--height 240 --quiet -o " +
        shellQuote(seq()));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() { dir_.reset(); }
  static fs::path seq() { return dir_->path() / "seq"; }
  static std::unique_ptr<TempDir> dir_;
  TempDir tmp_;
};
std::unique_ptr<TempDir> CliLearn::dir_;

TEST_F(CliLearn, FromLabelsLearnsTheCabinetAndAddsToTheStore) {
  const fs::path store = tmp_ / "t.json";
  CommandResult r =
      runSegcat("learn " + shellQuote(seq()) + " --from-labels --category file_cabinet -t " +
                shellQuote(store) + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("20 frames"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("file_cabinet: 1 template(s)"), std::string::npos) << r.out;
  TemplateStore s = loadTemplateStore(store.string());
  ASSERT_NE(s.find("file_cabinet"), nullptr);
  ASSERT_EQ(s.find("file_cabinet")->templates.size(), 1u);
  const ObjectTemplate& t = s.find("file_cabinet")->templates[0];
  EXPECT_GE(t.samples(), 10);
  EXPECT_LE(t.samples(), 20);
  EXPECT_NE(t.source.find("ground-truth instance"), std::string::npos) << t.source;

  // A second run (explicit DIR, JSON report) adds to the same category.
  r = runSegcat("learn " + shellQuote(seq()) + " --from-labels " + shellQuote(seq()) +
                " --category file_cabinet --category paper -t " + shellQuote(store) +
                " --quiet --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json report = nlohmann::json::parse(r.out);
  EXPECT_EQ(report.at("frames"), 20);
  ASSERT_EQ(report.at("categories").size(), 2u);
  EXPECT_EQ(report["categories"][0]["category"], "file_cabinet");
  EXPECT_EQ(report["categories"][0]["templates"][0]["samples"], t.samples());  // deterministic
  EXPECT_FALSE(report["categories"][0]["runs"][0]["stop_reason"].get<std::string>().empty());
  s = loadTemplateStore(store.string());
  EXPECT_EQ(s.find("file_cabinet")->templates.size(), 2u);
}

TEST_F(CliLearn, BrokenStoreIsReportedAndNeverOverwritten) {
  const fs::path store = tmp_ / "broken.json";
  { std::ofstream(store) << "{\"format\": \"segcat-templates\", \"version\": 1, \"categ"; }
  const std::string before = readFile(store);
  const CommandResult r =
      runSegcat("learn " + shellQuote(seq()) + " --from-labels --category all -t " +
                shellQuote(store) + " --quiet");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(store.string()), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;  // one line
  EXPECT_EQ(readFile(store), before);
}

// The report says why nothing was selected: the instances never well in view, or in view but
// without a selectable segment.
TEST_F(CliLearn, FromLabelsSaysWhyNothingWasSelected) {
  const fs::path store = tmp_ / "t.json";
  const fs::path config = tmp_ / "config.json";
  const auto learn = [&](const std::string& json) {
    { std::ofstream(config) << json; }
    return runSegcat("learn " + shellQuote(seq()) + " --from-labels --category file_cabinet -t " +
                     shellQuote(store) + " --config " + shellQuote(config) + " --quiet");
  };
  CommandResult r = learn(R"({"label_learning": {"min_area_fraction": 1}})");
  EXPECT_EQ(r.exit_code, 1);  // nothing learned
  EXPECT_NE(r.out.find("no selection: no instance was well in view\n"), std::string::npos) << r.out;
  r = learn(R"({"learner": {"select_min_fraction": 1}})");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("no selection: an instance was well in view in 20 frame(s), but its "
                       "segments were never selectable"),
            std::string::npos)
      << r.out;
  EXPECT_FALSE(fs::exists(store));
}

// The ground-truth mask of the file cabinet in frame `frame`, as 0/255.
cv::Mat cabinetMask(const fs::path& seq, int frame) {
  const nlohmann::json scene = nlohmann::json::parse(readFile(seq / "scene.json"));
  int id = -1;
  for (const auto& o : scene.at("objects")) {
    if (o.at("category") == "file_cabinet") id = o.at("instance").get<int>();
  }
  char name[32];
  std::snprintf(name, sizeof name, "instances/%06d.png", frame);
  const cv::Mat instances = cv::imread((seq / name).string(), cv::IMREAD_UNCHANGED);
  return instances == id;
}

TEST_F(CliLearn, ScriptedBoxAndMaskSelections) {
  const fs::path store = tmp_ / "t.json";
  // The box around the cabinet on the first frame: the tracker warms up before samples count.
  const cv::Rect box = cv::boundingRect(cabinetMask(seq(), 0));
  ASSERT_GT(box.area(), 2000);
  CommandResult r = runSegcat(
      "learn " + shellQuote(seq()) + " --category cabinet --frame 0 --select-box " +
      std::to_string(box.x) + "," + std::to_string(box.y) + "," + std::to_string(box.width) + "," +
      std::to_string(box.height) + " -t " + shellQuote(store) + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("selected on frame 0"), std::string::npos) << r.out;
  // Its mask on frame 5.
  const fs::path mask = tmp_ / "cabinet.png";
  cv::imwrite(mask.string(), cabinetMask(seq(), 5));
  r = runSegcat("learn " + shellQuote(seq()) + " --category cabinet --frame 5 --select-mask " +
                shellQuote(mask) + " -t " + shellQuote(store) + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("selected on frame 5"), std::string::npos) << r.out;
  const TemplateStore s = loadTemplateStore(store.string());
  ASSERT_NE(s.find("cabinet"), nullptr);
  const auto& templates = s.find("cabinet")->templates;
  ASSERT_EQ(templates.size(), 2u);
  EXPECT_GE(templates[0].samples(), 8);  // frames 0-19, the first three warm up
  EXPECT_LE(templates[0].samples(), 17);
  EXPECT_GE(templates[1].samples(), 8);  // frames 5-19
  EXPECT_LE(templates[1].samples(), 15);
  EXPECT_NE(templates[1].source.find("frames 5-"), std::string::npos) << templates[1].source;
}

TEST_F(CliLearn, BadSelectionsLeaveTheStoreUntouched) {
  // An existing store that must survive every failure byte for byte.
  const fs::path store = tmp_ / "t.json";
  TemplateStore existing;
  existing.category("door").templates.emplace_back(1);
  saveTemplateStore(existing, store.string());
  const std::string before = readFile(store);

  // A pixel without depth in frame 0.
  const cv::Mat depth =
      cv::imread((seq() / "depth").string() + "/000000.png", cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(depth.empty());
  cv::Point hole(-1, -1);
  for (int y = 0; y < depth.rows && hole.x < 0; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      if (depth.at<std::uint16_t>(y, x) == 0) {
        hole = {x, y};
        break;
      }
    }
  }
  ASSERT_GE(hole.x, 0) << "frame 0 has depth everywhere";
  const fs::path small_mask = tmp_ / "small.png";
  cv::imwrite(small_mask.string(), cv::Mat(10, 10, CV_8U, cv::Scalar(255)));
  const fs::path garbage = tmp_ / "garbage.png";
  std::ofstream(garbage) << "not a png";

  struct Case {
    std::string args;
    std::string expect;  // in the error line
  };
  const std::vector<Case> cases = {
      {"--select " + std::to_string(hole.x) + "," + std::to_string(hole.y), "no depth reading"},
      {"--select 400,10", "outside the 320x240 image"},
      {"--select-box 1000,1000,20,20", "lies outside the 320x240 image"},
      {"--frame 500 --select-box 0,0,320,240", "frame 500 is beyond the sequence (20 frame(s))"},
      {"--select-mask " + shellQuote(tmp_ / "missing.png"), "cannot read the selection mask"},
      {"--select-mask " + shellQuote(garbage), "cannot read the selection mask"},
      {"--select-mask " + shellQuote(small_mask), "the selection mask is 10x10, the frame 320x240"},
      {"--select 1,1 --select-box 0,0,5,5", "give one of --select"},
      {"--from-labels --select 1,1", "cannot be combined"},
      {"--category chair --select 1,1", "learns one category"},
  };
  for (const Case& c : cases) {
    const CommandResult r = runSegcat("learn " + shellQuote(seq()) + " --category file_cabinet " +
                                      c.args + " -t " + shellQuote(store) + " --quiet");
    EXPECT_EQ(r.exit_code, 1) << c.args;
    EXPECT_EQ(r.err.rfind("segcat: ", 0), 0u) << c.args << ": " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.args << ": " << r.err;
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << c.args << ": " << r.err;
    EXPECT_EQ(readFile(store), before) << c.args;
  }
}

TEST_F(CliLearn, GroundTruthErrors) {
  const fs::path store = tmp_ / "t.json";
  CommandResult r = runSegcat("learn " + shellQuote(seq()) + " --from-labels --category sofa -t " +
                              shellQuote(store) + " --quiet");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("unknown category 'sofa'"), std::string::npos) << r.err;
  r = runSegcat("learn " + shellQuote(seq()) + " --from-labels " + shellQuote(tmp_.path()) +
                " --category door -t " + shellQuote(store) + " --quiet");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no ground truth here"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(store));
}

// Real keyframes (TUM fr3/cabinet via CubeSLAM, ~0.67 s apart): the cabinet selected by its first
// 2-D box is learned (docs/objects.md, "Measured").
TEST(CliLearnReal, TumCabinetByItsFirstBox) {
  SEGCAT_SHARED_DATA(dir, "tum-fr3-cabinet-cubeslam");
  std::ifstream box_file(dir / "filter_2d_obj_txts" / "0000_yolo2_0.15.txt");
  double x1 = 0, y1 = 0, w = 0, h = 0;
  ASSERT_TRUE(box_file >> x1 >> y1 >> w >> h);
  // MATLAB 1-based → 0-based pixels.
  const std::string box =
      std::to_string(static_cast<int>(x1) - 1) + "," + std::to_string(static_cast<int>(y1) - 1) +
      "," + std::to_string(static_cast<int>(w)) + "," + std::to_string(static_cast<int>(h));
  EXPECT_EQ(box, "174,23,385,373");
  const TempDir tmp;
  const fs::path store = tmp / "t.json";
  const CommandResult r = runSegcat(
      "learn " + shellQuote(dir) +
      " --color 'raw_imgs/%04d_rgb_raw.jpg' --depth 'depth_imgs/%04d_depth_raw.png' "
      "--depth-scale 5000 --poses truth_cam_poses.txt --intrinsics 535.4,539.2,320.1,247.6 "
      "--category file_cabinet --frame 0 --select-box " +
      box + " -t " + shellQuote(store) + " --quiet");
  // Issue 14's acceptance: at least 10 samples. The box holds the top, the front face and a
  // sliver of the side face; the sliver turns out of view before the tracker has made the
  // selection consistent and is dropped, the top is followed over all keyframes (29 samples
  // measured; a segment missing for up to 3 keyframes is waited for).
  EXPECT_NE(r.out.find("file_cabinet: 3 segment(s) selected on frame 0 (2 lost before the first "
                       "sample and dropped)"),
            std::string::npos)
      << r.out;
  const std::size_t at = r.out.find(" samples over frames");
  ASSERT_NE(at, std::string::npos) << r.out;
  const std::size_t from = r.out.rfind(' ', at - 1) + 1;
  EXPECT_GE(std::stoi(r.out.substr(from, at - from)), 10) << r.out;
  EXPECT_NE(r.out.find(" samples over frames 0-57"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("stopped: end of the sequence"), std::string::npos) << r.out;
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const TemplateStore learned = loadTemplateStore(store.string());
  ASSERT_EQ(learned.templateCount(), 1u);
}

bool haveProgram(const std::string& name) {
  return std::system(("command -v " + name + " >/dev/null 2>&1").c_str()) == 0;
}

// Drives the interactive window: waits for it, clicks at ($X, $Y) until the selection is logged,
// presses Return, and waits for learning to end (q after 30 s).
constexpr const char* kDriver = R"(#!/bin/sh
"$SEGCAT" learn "$SEQ" --category cabinet -t "$STORE" --quiet > "$OUT" 2>&1 &
pid=$!
w=""
for i in $(seq 200); do
  w=$(xdotool search --name "segcat learn" 2>/dev/null | head -1)
  [ -n "$w" ] && break
  sleep 0.1
done
if [ -z "$w" ]; then echo "no window" >> "$OUT"; kill $pid; exit 3; fi
sleep 0.5
xdotool windowfocus --sync "$w" 2>/dev/null
xdotool mousemove --window "$w" "$X" "$Y" click 1
# Under load the window may take a while to handle the click: wait for it (then click again).
for i in $(seq 100); do grep -q "selected segment" "$OUT" && break; sleep 0.1; done
grep -q "selected segment" "$OUT" || xdotool mousemove --window "$w" "$X" "$Y" click 1
sleep 0.5
xdotool key Return
for i in $(seq 300); do kill -0 $pid 2>/dev/null || break; sleep 0.1; done
if kill -0 $pid 2>/dev/null; then xdotool key q; sleep 1; fi
wait $pid
)";

TEST_F(CliLearn, InteractiveSelectionUnderXvfb) {
  if (!haveProgram("xvfb-run") || !haveProgram("xdotool")) {
    GTEST_SKIP() << "xvfb-run or xdotool missing (scripts/install-deps.sh installs them)";
  }
  // Click on the most interior pixel of the cabinet in frame 0: one of its segments.
  cv::Mat inside = cabinetMask(seq(), 0), distance;
  cv::distanceTransform(inside, distance, cv::DIST_L2, 3);
  cv::Point click;
  cv::minMaxLoc(distance, nullptr, nullptr, nullptr, &click);
  const fs::path driver = tmp_ / "drive.sh";
  std::ofstream(driver) << kDriver;
  fs::permissions(driver, fs::perms::owner_all);
  const fs::path store = tmp_ / "t.json", out = tmp_ / "out.txt";
  // -n 171: not the display search start of test_cli_detect's Xvfb test (no race under ctest -j).
  const std::string cmd = "SEGCAT='" SEGCAT_BINARY "' SEQ=" + shellQuote(seq()) +
                          " STORE=" + shellQuote(store) + " OUT=" + shellQuote(out) +
                          " X=" + std::to_string(click.x) + " Y=" + std::to_string(click.y) +
                          " xvfb-run -a -n 171 " + shellQuote(driver) + " >/dev/null 2>&1";
  const int status = std::system(cmd.c_str());
  const std::string log = readFile(out);
  ASSERT_EQ(status, 0) << log;
  EXPECT_NE(log.find("frame 0: selected segment"), std::string::npos) << log;
  EXPECT_NE(log.find("cabinet: 1 segment(s) selected on frame 0"), std::string::npos) << log;
  const TemplateStore s = loadTemplateStore(store.string());
  ASSERT_NE(s.find("cabinet"), nullptr) << log;
  ASSERT_EQ(s.find("cabinet")->templates.size(), 1u);
  const ObjectTemplate& t = s.find("cabinet")->templates[0];
  EXPECT_EQ(t.segmentCount(), 1);  // one click, one segment
  EXPECT_GT(t.samples(), 0);
  EXPECT_LE(t.samples(), 20);
  EXPECT_NE(t.source.find("(interactive)"), std::string::npos) << t.source;
}

TEST_F(CliLearn, InteractiveWithoutADisplayIsAnError) {
  const fs::path store = tmp_ / "t.json", err = tmp_ / "err.txt";
  const std::string cmd = "env -u DISPLAY -u WAYLAND_DISPLAY '" SEGCAT_BINARY "' learn " +
                          shellQuote(seq()) + " --category cabinet -t " + shellQuote(store) +
                          " --quiet </dev/null >/dev/null 2>" + shellQuote(err);
  const int status = std::system(cmd.c_str());
  EXPECT_NE(status, 0);
  EXPECT_NE(readFile(err).find("no display for the interactive selection"), std::string::npos)
      << readFile(err);
  EXPECT_FALSE(fs::exists(store));
}

}  // namespace
}  // namespace segcat::test
