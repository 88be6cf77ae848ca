// `segcat synth` end to end.
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <fstream>

namespace segcat::test {
namespace {

namespace fs = std::filesystem;

TEST(CliSynth, WritesATumFolderWithGroundTruth) {
  const TempDir tmp;
  const fs::path out = tmp / "seq";
  const CommandResult r = runSegcat(
      "synth --scene office-tour --frames 3 --seed 1 --width 160 "
      "--height 120 --quiet -o '" +
      out.string() + "' --preview '" + (tmp / "sheet.png").string() + "' --preview-rows 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* sub : {"rgb", "depth", "instances", "categories", "parts"}) {
    EXPECT_EQ(countFiles(out / sub), 3) << sub;
  }
  for (const char* f :
       {"rgb.txt", "depth.txt", "groundtruth.txt", "scene.json", "intrinsics.txt"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  EXPECT_TRUE(fs::exists(tmp / "sheet.png"));
  std::ifstream intr(out / "intrinsics.txt");
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int w = 0, h = 0;
  intr >> fx >> fy >> cx >> cy >> w >> h;
  EXPECT_EQ(w, 160);
  EXPECT_EQ(h, 120);
  EXPECT_DOUBLE_EQ(fx, 131.25);
  EXPECT_DOUBLE_EQ(cx, 79.5);
}

TEST(CliSynth, EveryPresetAndPathRuns) {
  const TempDir tmp;
  int i = 0;
  for (const char* preset : {"tabletop-static", "cabinet-orbit"}) {
    for (const char* path : {"robot", "handheld", "orbit", "static"}) {
      const fs::path out = tmp / std::string("s").append(std::to_string(i++));
      const CommandResult r = runSegcat(
          std::string("synth --scene ") + preset + " --path " + path +
          " --frames 2 --width 64 --height 48 --no-noise --quiet -o '" + out.string() + "'");
      EXPECT_EQ(r.exit_code, 0) << preset << " " << path << ": " << r.err;
      EXPECT_EQ(countFiles(out / "rgb"), 2);
    }
  }
}

TEST(CliSynth, BadInputGivesOneLineErrors) {
  const TempDir tmp;
  const std::string out = " -o '" + (tmp / "seq").string() + "'";
  CommandResult r = runSegcat("synth --scene nowhere --frames 2 --quiet" + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("unknown scene preset"), std::string::npos) << r.err;
  r = runSegcat("synth --scene office-tour --frames 0 --quiet" + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--frames"), std::string::npos) << r.err;
  r = runSegcat("synth --scene office-tour --frames 2 --path fly --quiet" + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("unknown camera path"), std::string::npos) << r.err;
  const fs::path broken = tmp / "broken.json";
  std::ofstream(broken) << "{\"objects\": [{\"parts\": [{\"primitive\": \"cone\"}]}]}";
  r = runSegcat("synth --scene '" + broken.string() + "' --frames 2 --quiet" + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(broken.string()), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("cone"), std::string::npos) << r.err;
  r = runSegcat("synth --scene office-tour --frames 2 --width 100 --quiet" + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_FALSE(fs::exists(tmp / "seq"));  // nothing written by failed runs
  EXPECT_EQ(countFiles(tmp.path()), 1);   // only broken.json: no staging folders left
}

TEST(CliSynth, RefusesNonEmptyOutputUnlessOverwrite) {
  const TempDir tmp;
  const fs::path out = tmp / "seq";
  fs::create_directories(out);
  std::ofstream(out / "mine.txt") << "keep";
  const std::string args =
      "synth --scene cabinet-orbit --frames 1 --width 32 --height 24 --quiet -o '" + out.string() +
      "'";
  CommandResult r = runSegcat(args);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("not empty"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(out / "mine.txt"));
  r = runSegcat(args + " --overwrite");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(fs::exists(out / "mine.txt"));
  EXPECT_TRUE(fs::exists(out / "scene.json"));
}

TEST(CliSynth, ConfigFileSetsSensorParameters) {
  const TempDir tmp;
  const fs::path config = tmp / "config.json";
  std::ofstream(config) << R"({"synth": {"width": 48, "height": 36, "fx": 39.375, "fy": 39.375,
                               "cx": 23.5, "cy": 17.5, "sensor": {"max_range": 0.1}}})";
  const fs::path out = tmp / "seq";
  CommandResult r = runSegcat("synth --scene cabinet-orbit --frames 1 --quiet --config '" +
                              config.string() + "' -o '" + out.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream intr(out / "intrinsics.txt");
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int w = 0, h = 0;
  intr >> fx >> fy >> cx >> cy >> w >> h;
  EXPECT_EQ(w, 48);
  r = runSegcat("config");
  EXPECT_NE(r.out.find("\"synth\""), std::string::npos);
  EXPECT_NE(r.out.find("max_range"), std::string::npos);
  std::ofstream(config, std::ios::trunc) << R"({"synth": {"sensor": {"max_rnage": 3}}})";
  r = runSegcat("synth --scene cabinet-orbit --frames 1 --quiet --config '" + config.string() +
                "' -o '" + (tmp / "seq2").string() + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("max_rnage"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace segcat::test
