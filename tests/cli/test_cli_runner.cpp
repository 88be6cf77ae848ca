// The stream runner end to end: segment, track and detect write byte-identical outputs whatever
// --threads says (real TUM cabinet and 7-Scenes frames); a bad frame in the middle of a stream is
// the usual one-line error with nothing left behind; --realtime accounts for every frame.
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

namespace segcat::test {
namespace {

namespace fs = std::filesystem;

const std::string kCabinetFlags =
    " --color 'raw_imgs/%04d_rgb_raw.jpg' --depth 'depth_imgs/%04d_depth_raw.png'"
    " --depth-scale 5000 --poses truth_cam_poses.txt --intrinsics 535.4,539.2,320.1,247.6";

// Every file below `dir` (relative path → bytes); frames.jsonl and summary.json without their
// timing fields (timing_ms per frame; timing_ms and run in the summary).
std::map<std::string, std::string> outputFiles(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string name = fs::relative(e.path(), dir).string();
    if (name == "frames.jsonl") {
      std::string text;
      for (nlohmann::json record : readJsonLines(e.path())) {
        EXPECT_TRUE(record.contains("timing_ms"));
        record.erase("timing_ms");
        text += record.dump() + "\n";
      }
      files[name] = text;
    } else if (name == "summary.json") {
      nlohmann::json summary = nlohmann::json::parse(readFile(e.path()));
      EXPECT_TRUE(summary.contains("run"));
      summary.erase("timing_ms");
      summary.erase("run");
      files[name] = summary.dump();
    } else {
      files[name] = readFile(e.path());
    }
  }
  return files;
}

// Runs `command` with --threads 1 and `threads` and expects the same files, at least `min_files`.
void expectSameOutputs(const std::string& command, const TempDir& dir, std::size_t min_files,
                       int threads_to_compare) {
  std::map<std::string, std::string> reference;
  for (const int threads : {1, threads_to_compare}) {
    const fs::path out = dir / ("out-" + std::to_string(threads));
    const CommandResult r = runSegcat(command + " -o " + shellQuote(out) + " --threads " +
                                      std::to_string(threads) + " --quiet");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto files = outputFiles(out);
    EXPECT_GE(files.size(), min_files);
    if (threads == 1) {
      reference = files;
      continue;
    }
    ASSERT_EQ(files.size(), reference.size()) << threads << " threads";
    for (const auto& [name, bytes] : reference) {
      const auto it = files.find(name);
      ASSERT_NE(it, files.end()) << name << " missing with " << threads << " threads";
      EXPECT_TRUE(it->second == bytes) << name << " differs with " << threads << " threads";
    }
  }
}

TEST(CliRunner, DetectOnTheRealCabinetIsByteIdenticalAcrossThreadCounts) {
  SEGCAT_SHARED_DATA(cabinet, "tum-fr3-cabinet-cubeslam");
  TempDir dir;
  const fs::path store = dir / "store.json";
  const CommandResult learn =
      runSegcat("learn " + shellQuote(cabinet) + kCabinetFlags + " --category file_cabinet -t " +
                shellQuote(store) + " --frame 0 --select-box 174,23,385,373 --count 20 --quiet");
  ASSERT_EQ(learn.exit_code, 0) << learn.err;
  // Keyframes 20-43: 24 frames with labels/, objects/, overlay/ each, frames.jsonl, summary.json.
  expectSameOutputs("detect " + shellQuote(cabinet) + kCabinetFlags + " -t " + shellQuote(store) +
                        " --start 20 --count 24",
                    dir, 3 * 24 + 2, 3);
  const auto frames = readJsonLines(dir / "out-3" / "frames.jsonl");
  ASSERT_EQ(frames.size(), 24u);
  int detections = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i]["frame"], static_cast<int>(i));
    detections += static_cast<int>(frames[i]["detections"].size());
  }
  EXPECT_GE(detections, 12);  // the identity covers real objects/ masks and overlays
  const nlohmann::json summary = nlohmann::json::parse(readFile(dir / "out-3" / "summary.json"));
  EXPECT_EQ(summary["run"]["threads"], 3);
  EXPECT_EQ(summary["run"]["realtime"], false);
  EXPECT_FALSE(summary.contains("realtime"));
}

TEST(CliRunner, SegmentAndTrackOnSevenScenesAreByteIdenticalAcrossThreadCounts) {
  SEGCAT_SHARED_DATA(kitchen, "7scenes-redkitchen-tsdf");
  {
    TempDir dir;
    expectSameOutputs("segment " + shellQuote(kitchen) + " --count 12", dir, 2 * 12 + 2, 2);
  }
  {
    TempDir dir;
    expectSameOutputs("track " + shellQuote(kitchen) + " --count 12 --no-overlay", dir, 12 + 2, 3);
  }
}

// 7-Scenes frames 0-9 with frame 5's depth image cut in half.
fs::path kitchenWithATruncatedFrame(const fs::path& kitchen, const TempDir& dir) {
  const fs::path copy = dir / "kitchen";
  fs::create_directories(copy);
  fs::copy_file(kitchen / "camera-intrinsics.txt", copy / "camera-intrinsics.txt");
  for (int i = 0; i < 10; ++i) {
    char stem[32];
    std::snprintf(stem, sizeof stem, "frame-%06d", i);
    for (const char* ext : {".color.jpg", ".color.png", ".depth.png", ".pose.txt"}) {
      const fs::path from = kitchen / (std::string(stem) + ext);
      if (fs::exists(from)) fs::copy_file(from, copy / (std::string(stem) + ext));
    }
  }
  const fs::path bad = copy / "frame-000005.depth.png";
  const std::string bytes = readFile(bad);
  std::ofstream(bad, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() / 2);
  return copy;
}

TEST(CliRunner, ATruncatedFrameMidStreamIsOneLineAndLeavesNothingWithAnyThreadCount) {
  SEGCAT_SHARED_DATA(kitchen, "7scenes-redkitchen-tsdf");
  TempDir dir;
  const fs::path input = kitchenWithATruncatedFrame(kitchen, dir);
  std::set<std::string> messages;
  for (const std::string command : {"segment", "track --no-overlay", "detect"}) {
    for (const int threads : {1, 3}) {
      {
        const bool realtime =
            false;  // (real time may skip frame 5 unread: the unit tests cover it)
        std::string args = command + " " + shellQuote(input) + " -o " +
                           shellQuote(dir / "runs" / "out") + " --threads " +
                           std::to_string(threads) + (realtime ? " --realtime" : "") + " --quiet";
        if (command == "detect") {
          // A store with a template learned on the intact recording's first frames (the segment
          // at 336,116 keeps away from the image's edge and its band without depth, as learning
          // needs).
          const fs::path store = dir / "store.json";
          if (!fs::exists(store)) {
            const CommandResult learn =
                runSegcat("learn " + shellQuote(kitchen) + " --category thing -t " +
                          shellQuote(store) + " --frame 0 --select 336,116 " + "--count 4 --quiet");
            ASSERT_EQ(learn.exit_code, 0) << learn.err;
          }
          args += " -t " + shellQuote(store);
        }
        const CommandResult r = runSegcat(args);
        const std::string what = args;
        EXPECT_EQ(r.exit_code, 1) << what;
        ASSERT_FALSE(r.err.empty()) << what;
        EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << what << ": " << r.err;
        EXPECT_EQ(r.err.rfind("segcat: ", 0), 0u) << r.err;
        EXPECT_NE(r.err.find("frame-000005.depth.png"), std::string::npos) << r.err;
        messages.insert(r.err);
        // No output and no staging folder: the runs folder stays empty or absent.
        if (fs::exists(dir / "runs")) {
          EXPECT_TRUE(fs::is_empty(dir / "runs")) << what;
        }
      }
    }
  }
  EXPECT_EQ(messages.size(), 1u);  // the same message from every command and thread count
}

TEST(CliRunner, RealtimeAccountsForEveryFrameAndReportsLatency) {
  SEGCAT_SHARED_DATA(kitchen, "7scenes-redkitchen-tsdf");
  TempDir dir;
  const CommandResult r = runSegcat("segment " + shellQuote(kitchen) + " --count 15 -o " +
                                    shellQuote(dir / "out") + " --realtime --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("segment: real time: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" dropped"), std::string::npos) << r.out;
  const nlohmann::json summary = nlohmann::json::parse(readFile(dir / "out" / "summary.json"));
  ASSERT_TRUE(summary.contains("realtime")) << summary.dump();
  const nlohmann::json& rt = summary["realtime"];
  const int processed = rt["frames_processed"];
  const int dropped = rt["dropped"];
  EXPECT_EQ(processed + dropped, 15);
  EXPECT_EQ(summary["frames"], processed);
  EXPECT_EQ(summary["run"]["realtime"], true);
  const auto frames = readJsonLines(dir / "out" / "frames.jsonl");
  ASSERT_EQ(static_cast<int>(frames.size()), processed);
  EXPECT_EQ(countFiles(dir / "out" / "labels"), processed);
  int previous = -1;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i]["frame"], static_cast<int>(i));
    const int index = frames[i]["index"];
    EXPECT_GT(index, previous);  // source frames in order, gaps where frames were dropped
    previous = index;
    const double result = frames[i]["latency_ms"]["result"];
    const double written = frames[i]["latency_ms"]["written"];
    EXPECT_GE(result, 0.0);
    EXPECT_GE(written, result);
  }
  const nlohmann::json& latency = rt["latency_ms"]["written"];
  EXPECT_EQ(latency["frames"], processed);
  EXPECT_LE(latency["p50"].get<double>(), latency["p99"].get<double>());
  EXPECT_LE(latency["p99"].get<double>(), latency["max"].get<double>());
}

}  // namespace
}  // namespace segcat::test
