// `segcat track` end to end on a short synthetic sequence: the SPEC §7 output folder (labels/,
// overlay/, frames.jsonl with id/consistent/sfv and timing_ms, summary.json) and bad input.
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace segcat::test {
namespace {

namespace fs = std::filesystem;

constexpr int kFrames = 8;

using CliTrack = StaticTabletopSuite<kFrames>;

TEST_F(CliTrack, WritesTheSpecOutputFolder) {
  const TempDir tmp;
  const fs::path out = tmp / "out";
  const fs::path stream = tmp / "sfv.bin";
  const CommandResult r = runSegcat("track " + shellQuote(sequence()) + " -o " + shellQuote(out) +
                                    " --sfv-stream " + shellQuote(stream) + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(countFiles(out / "labels"), kFrames);
  EXPECT_EQ(countFiles(out / "overlay"), kFrames);
  EXPECT_GT(fs::file_size(stream), 0u);

  const cv::Mat labels = cv::imread((out / "labels" / "000000.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(labels.empty());
  EXPECT_EQ(labels.type(), CV_16U);
  EXPECT_EQ(labels.cols, 160);
  EXPECT_EQ(labels.rows, 120);
  const cv::Mat overlay = cv::imread((out / "overlay" / "000000.png").string(), cv::IMREAD_COLOR);
  EXPECT_EQ(overlay.size(), labels.size());

  const std::vector<nlohmann::json> frames = readJsonLines(out / "frames.jsonl");
  ASSERT_EQ(static_cast<int>(frames.size()), kFrames);
  // Per segment: the track ID of each label, whether it was consistent in the last frame.
  std::map<std::int64_t, int> frames_per_id;
  int consistent_last = 0, segments_last = 0;
  for (int i = 0; i < kFrames; ++i) {
    const nlohmann::json& f = frames[static_cast<std::size_t>(i)];
    EXPECT_EQ(f["frame"], i);
    ASSERT_TRUE(f["segments"].is_array());
    ASSERT_FALSE(f["segments"].empty());
    for (const char* stage : {"segment", "features", "track", "total"}) {
      ASSERT_TRUE(f["timing_ms"].contains(stage)) << stage;
      EXPECT_GE(f["timing_ms"][stage].get<double>(), 0.0) << stage;
    }
    EXPECT_GE(f["timing_ms"]["total"].get<double>(), f["timing_ms"]["segment"].get<double>());
    int label = 0;
    std::set<std::int64_t> ids;
    for (const nlohmann::json& s : f["segments"]) {
      EXPECT_EQ(s["label"], ++label);  // label order, 1..S
      const auto id = s["id"].get<std::int64_t>();
      EXPECT_GE(id, 1);
      EXPECT_TRUE(ids.insert(id).second) << "track ID " << id << " twice in frame " << i;
      ++frames_per_id[id];
      ASSERT_TRUE(s["consistent"].is_boolean());
      // Nobody is consistent before the tracker has seen more than L = 3 frames.
      if (i < 3) {
        EXPECT_FALSE(s["consistent"].get<bool>());
      }
      EXPECT_GT(s["pixels"].get<int>(), 0);
      const nlohmann::json& sfv = s["sfv"];
      for (const char* key : {"length", "width", "area", "flatness", "elongation"}) {
        ASSERT_TRUE(sfv.contains(key)) << key;
        EXPECT_GE(sfv[key].get<double>(), 0.0) << key;
      }
      EXPECT_EQ(sfv["hsv"].size(), 3u);
      EXPECT_EQ(sfv["normal"].size(), 3u);
      EXPECT_EQ(sfv["centroid"].size(), 3u);
      if (i == kFrames - 1) {
        ++segments_last;
        consistent_last += s["consistent"].get<bool>();
      }
    }
  }
  // A static camera: the large surfaces keep their ID through the whole sequence and are
  // consistent at the end.
  int kept_everywhere = 0;
  for (const auto& [id, n] : frames_per_id) kept_everywhere += n == kFrames;
  EXPECT_GE(kept_everywhere, 3);
  EXPECT_GE(consistent_last, 3);
  EXPECT_LE(consistent_last, segments_last);

  std::ifstream summary_file(out / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(summary_file);
  EXPECT_EQ(summary["command"], "track");
  EXPECT_EQ(summary["frames"], kFrames);
  for (const char* stage : {"segment", "features", "track", "total"}) {
    ASSERT_TRUE(summary["timing_ms"].contains(stage)) << stage;
    EXPECT_TRUE(summary["timing_ms"][stage].contains("median")) << stage;
  }
  EXPECT_EQ(summary["track_ids"].get<std::size_t>(), frames_per_id.size());
  EXPECT_GT(summary["consistent_pixel_share"].get<double>(), 0.0);
  EXPECT_LE(summary["consistent_pixel_share"].get<double>(), 1.0);
  EXPECT_TRUE(summary.contains("config"));
}

TEST_F(CliTrack, SameInputGivesTheSameIds) {
  const TempDir tmp;
  for (const char* name : {"a", "b"}) {
    const CommandResult r = runSegcat("track " + shellQuote(sequence()) + " -o " +
                                      shellQuote(tmp / name) + " --no-overlay --quiet");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  EXPECT_FALSE(fs::exists(tmp / "a" / "overlay"));
  const auto a = readJsonLines(tmp / "a" / "frames.jsonl");
  const auto b = readJsonLines(tmp / "b" / "frames.jsonl");
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i]["segments"], b[i]["segments"]);
}

TEST_F(CliTrack, BadInputGivesOneLineErrorsAndKeepsEarlierOutput) {
  const TempDir tmp;
  // Missing input.
  CommandResult r = runSegcat("track " + shellQuote(tmp / "nowhere") + " -o " +
                              shellQuote(tmp / "o1") + " --quiet");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find((tmp / "nowhere").string()), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "o1"));
  // No -o.
  r = runSegcat("track " + shellQuote(sequence()) + " --quiet");
  EXPECT_NE(r.exit_code, 0);
  // An existing output folder is refused without --overwrite and left as it was.
  fs::create_directories(tmp / "kept");
  std::ofstream(tmp / "kept" / "mine.txt") << "do not touch";
  r = runSegcat("track " + shellQuote(sequence()) + " -o " + shellQuote(tmp / "kept") + " --quiet");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find((tmp / "kept").string()), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(tmp / "kept" / "mine.txt"));
  EXPECT_FALSE(fs::exists(tmp / "kept" / "frames.jsonl"));
  // A frame whose depth file is truncated: an error naming it, nothing written.
  const fs::path broken = tmp / "broken";
  fs::copy(sequence(), broken, fs::copy_options::recursive);
  fs::path depth;
  for (const auto& e : fs::directory_iterator(broken / "depth")) depth = e.path();
  fs::resize_file(depth, 20);
  r = runSegcat("track " + shellQuote(broken) + " -o " + shellQuote(tmp / "o2") + " --quiet");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(depth.filename().string()), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "o2"));
  // A broken config file.
  std::ofstream(tmp / "bad.json") << "{\"tracker\": {\"cell_size\": \"eight\"}}";
  r = runSegcat("track " + shellQuote(sequence()) + " -o " + shellQuote(tmp / "o3") + " --config " +
                shellQuote(tmp / "bad.json") + " --quiet");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("bad.json"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "o3"));
}

}  // namespace
}  // namespace segcat::test
