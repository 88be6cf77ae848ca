// --motion on the commands that track: frames.jsonl's per-frame "motion", summary.json's tally, and
// `--motion pose` on an input without poses as a one-line error.
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <string>
#include <vector>

namespace segcat::test {
namespace {

namespace fs = std::filesystem;

constexpr int kFrames = 5;

class CliMotion : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    const CommandResult r =
        runSegcat("synth --scene cabinet-orbit --path orbit --frames " + std::to_string(kFrames) +
                  " --seed 2 --width 160 --height 120 --quiet -o " + shellQuote(*dir_ / "seq"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    // The same frames without poses.
    fs::copy(*dir_ / "seq", *dir_ / "unposed", fs::copy_options::recursive);
    fs::remove(*dir_ / "unposed" / "groundtruth.txt");
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static TempDir* dir_;
};
TempDir* CliMotion::dir_ = nullptr;

TEST_F(CliMotion, TrackWritesTheMotionOfEveryFrame) {
  const TempDir tmp;
  for (const std::string mode : {"", "pose", "odometry", "none"}) {
    const fs::path out = tmp / ("out-" + (mode.empty() ? std::string("auto") : mode));
    const CommandResult r =
        runSegcat("track " + shellQuote(*dir_ / "seq") + " -o " + shellQuote(out) +
                  " --no-overlay --quiet" + (mode.empty() ? "" : " --motion " + mode));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::vector<nlohmann::json> frames = readJsonLines(out / "frames.jsonl");
    ASSERT_EQ(static_cast<int>(frames.size()), kFrames);
    for (int i = 0; i < kFrames; ++i) {
      const nlohmann::json& m = frames[static_cast<std::size_t>(i)]["motion"];
      const std::string source = m["source"];
      if (i == 0 || mode == "none") {
        EXPECT_EQ(source, "none") << mode << " frame " << i;
        EXPECT_TRUE(m["current_from_previous"].is_null());
        continue;
      }
      if (mode == "odometry") {
        EXPECT_TRUE(source == "odometry" || source == "failed") << source;
      } else {
        EXPECT_EQ(source, "pose") << mode << " frame " << i;
      }
      if (source != "failed") {
        ASSERT_EQ(m["current_from_previous"].size(), 16u);
        EXPECT_EQ(m["current_from_previous"][15].get<double>(), 1.0);
      }
      EXPECT_TRUE(frames[static_cast<std::size_t>(i)]["timing_ms"].contains("motion"));
    }
    const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
    const nlohmann::json tally = summary["motion"]["frames"];
    EXPECT_EQ(tally["pose"].get<int>() + tally["odometry"].get<int>() + tally["none"].get<int>() +
                  tally["odometry_failed"].get<int>(),
              kFrames);
    EXPECT_EQ(summary["config"]["motion"]["source"], mode.empty() ? "auto" : mode);
  }
}

TEST_F(CliMotion, PoseWithoutPosesIsAOneLineError) {
  const TempDir tmp;
  CommandResult r = runSegcat("track " + shellQuote(*dir_ / "unposed") + " -o " +
                              shellQuote(tmp / "o") + " --motion pose --quiet");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err.rfind("segcat: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("no camera pose"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "o" / "summary.json"));
  // The default (auto) falls back to odometry there.
  r = runSegcat("track " + shellQuote(*dir_ / "unposed") + " -o " + shellQuote(tmp / "a") +
                " --no-overlay --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(tmp / "a" / "summary.json"));
  EXPECT_EQ(summary["motion"]["frames"]["pose"], 0);
  EXPECT_EQ(summary["motion"]["frames"]["odometry"].get<int>() +
                summary["motion"]["frames"]["odometry_failed"].get<int>(),
            kFrames - 1);
  // An unknown mode is a usage error; eval tracking takes the flag too.
  r = runSegcat("track " + shellQuote(*dir_ / "seq") + " -o " + shellQuote(tmp / "b") +
                " --motion gps --quiet");
  EXPECT_NE(r.exit_code, 0);
  r = runSegcat("eval tracking " + shellQuote(*dir_ / "seq") +
                " --motion none --offsets 1 --quiet --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["motion"]["frames"]["none"], kFrames);
}

}  // namespace
}  // namespace segcat::test
