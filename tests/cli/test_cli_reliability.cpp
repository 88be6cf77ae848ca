// Issue 13 end to end: every reproduction of the bad-input probe ends with exit status 1 and one
// line `segcat: FILE: reason`, quickly, and leaves every input, output and store as it was
// (docs/reliability.md).
#include "segcat/objects.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <fstream>

namespace segcat::test {
namespace {

namespace fs = std::filesystem;

// A static synthetic tabletop, 3 frames at 160x120, with ground truth; written once.
class CliReliability : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    const CommandResult r = runSegcat(
        "synth --scene tabletop-static --path static --frames 3 --seed 3 --width 160 --height 120 "
        "--quiet -o " +
        shellQuote(*dir_ / "seq"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path sequence() { return *dir_ / "seq"; }
  static std::string seq() { return shellQuote(sequence()); }
  static TempDir* dir_;
};
TempDir* CliReliability::dir_ = nullptr;

// Runs `args`; expects exit 1, nothing on stdout and exactly one line on stderr that starts with
// `segcat: ` and contains `text`, within `seconds`.
void expectOneLine(const std::string& args, const std::string& text, double seconds = 30) {
  SCOPED_TRACE(args);
  const auto start = std::chrono::steady_clock::now();
  const CommandResult r = runSegcat(args);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
            seconds);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(r.err.rfind("segcat: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(text), std::string::npos) << r.err;
  EXPECT_LT(r.err.size(), 400u) << r.err;  // no 309-digit range
  EXPECT_TRUE(r.out.empty()) << r.out;
}

// Every file below `dir` with its size: a fingerprint that an input stayed as it was.
std::vector<std::pair<std::string, std::uintmax_t>> listing(const fs::path& dir) {
  std::vector<std::pair<std::string, std::uintmax_t>> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) files.emplace_back(e.path().string(), e.file_size());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// A store with `templates` one-segment door templates at `path`; its contents.
std::string writeDoorStore(const fs::path& path, std::size_t templates) {
  TemplateStore store;
  SegmentFeatureVector s;
  s.length = 2.0f;
  ObjectTemplate door(1);
  const SegmentFeatureVector one[] = {s};
  door.addSample(one);
  store.category("door").templates.assign(templates, door);
  saveTemplateStore(store, path.string());
  return readFile(path);
}

TEST_F(CliReliability, APrintfConversionInGtPatternIsRefused) {
  expectOneLine("eval consistency " + seq() + " --gt-pattern 'x%s.png' --quiet",
                "--gt-pattern: 'x%s.png': only %d or %0Nd is allowed");
  expectOneLine("eval consistency " + seq() + " --gt-pattern 'x%n%n%n.png' --quiet",
                "--gt-pattern: 'x%n%n%n.png'");
  expectOneLine("eval tracking " + seq() + " --gt-pattern '%d%d' --quiet",
                "more than one frame number");
}

TEST_F(CliReliability, AnOutputThatIsContainsOrLiesInsideTheInputIsRefusedUntouched) {
  const auto before = listing(sequence());
  expectOneLine("segment " + seq() + " -o " + seq() + " --overwrite --quiet",
                "output is the input");
  expectOneLine(
      "segment " + seq() + " -o " + shellQuote(sequence().parent_path()) + " --overwrite --quiet",
      "output contains the input");
  expectOneLine("track " + seq() + " -o " + shellQuote(sequence() / "out") + " --quiet",
                "output lies inside the input");
  expectOneLine("track " + seq() + " -o " + shellQuote(*dir_ / "t") + " --sfv-stream " +
                    shellQuote(sequence() / "rgb.txt") + " --quiet",
                "output lies inside the input");
  EXPECT_EQ(listing(sequence()), before);
  EXPECT_FALSE(fs::exists(*dir_ / "t"));
}

TEST_F(CliReliability, ATemplateStoreInsideTheOutputIsNotReplaced) {
  const TempDir tmp;
  fs::create_directories(tmp / "out");
  const std::string before = writeDoorStore(tmp / "out" / "t.json", 1);
  expectOneLine("detect " + seq() + " -t " + shellQuote(tmp / "out" / "t.json") + " -o " +
                    shellQuote(tmp / "out") + " --overwrite --quiet",
                "output contains the input");
  EXPECT_EQ(readFile(tmp / "out" / "t.json"), before);
}

TEST_F(CliReliability, NegativeTemplateIndexAndEmptyCategoryAreRefused) {
  const TempDir tmp;
  const std::string path = (tmp / "t.json").string();
  const std::string before = writeDoorStore(path, 2);
  expectOneLine("templates remove door --template -1 -t " + shellQuote(path),
                "--template: must be in 0..1073741824, got '-1'");
  expectOneLine("templates show door --template -1 -t " + shellQuote(path),
                "--template: must be in 0..1073741824, got '-1'");
  EXPECT_EQ(readFile(path), before);
  expectOneLine("learn " + seq() + " --category '' --from-labels -t " +
                    shellQuote(tmp / "new.json") + " --quiet",
                "a category name cannot be empty");
  EXPECT_FALSE(fs::exists(tmp / "new.json"));
}

TEST_F(CliReliability, FlagRangeErrorsAreOneLineWithExitStatusOne) {
  const std::string out = " -o " + shellQuote(*dir_ / "never") + " --quiet";
  expectOneLine("segment " + seq() + out + " --step 0",
                "--step: must be in 1..1073741824, got '0'");
  expectOneLine("segment " + seq() + out + " --depth-scale 0",
                "--depth-scale: must be positive, got '0'");
  expectOneLine("segment " + seq() + out + " --count -2", "--count: must be in -1..1073741824");
  expectOneLine("segment " + seq() + out + " --intrinsics 0,0,1,1",
                "focal lengths must be positive");
  expectOneLine("segment " + seq() + out + " --intrinsics inf,inf,1,1",
                "'inf' is not a finite number");
  expectOneLine("learn " + seq() + " --category door -t " + shellQuote(*dir_ / "s.json") +
                    " --select a,b --quiet",
                "--select");
  expectOneLine("eval consistency " + seq() + " --min-object-iou nan --quiet",
                "--min-object-iou: must be in 0..1, got 'nan'");
  expectOneLine("eval consistency " + seq() + " --offsets -5 --quiet",
                "--offsets: must be in 1..1048576, got '-5'");
  expectOneLine("synth --frames 2 --width 0 --height 120" + out,
                "--width: must be in 16..8192, got '0'");
  expectOneLine("segment " + seq() + " --no-such-flag" + out, "--no-such-flag");
  EXPECT_FALSE(fs::exists(*dir_ / "never"));
}

TEST_F(CliReliability, DevicesFifosAndFoldersAsInputFilesAreRefusedAtOnce) {
  const TempDir tmp;
  const fs::path fifo = tmp / "fifo.json";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string out = " -o " + shellQuote(tmp / "out") + " --quiet";
  expectOneLine("templates list -t /dev/zero", "/dev/zero: is a device", 5);
  expectOneLine("segment " + seq() + out + " --config " + shellQuote(fifo),
                fifo.string() + ": is a FIFO (named pipe), expected a regular config file", 5);
  expectOneLine("segment " + seq() + out + " --config " + shellQuote(tmp.path()),
                tmp.path().string() + ": is a folder, expected a config file", 5);
  expectOneLine("segment " + seq() + out + " --intrinsics-file /dev/zero", "/dev/zero: is a device",
                5);
  expectOneLine("segment " + seq() + out + " --intrinsics-file " + shellQuote(fifo), ": is a FIFO",
                5);
  expectOneLine("info " + seq() + " --color 'rgb/*.png' --depth 'depth/*.png' --poses /dev/zero",
                "/dev/zero: is a device", 5);
  EXPECT_FALSE(fs::exists(tmp / "out"));
}

TEST_F(CliReliability, ParameterRangesAreCheckedWhenTheConfigIsRead) {
  const TempDir tmp;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {R"({"segmenter": {"threads": 100000}})",
       "parameter 'segmenter.threads' must be in [1, 256], got 100000"},
      {R"({"tracker": {"history": 1000000000}})",
       "parameter 'tracker.history' must be in [1, 1000], got 1000000000"},
      {R"({"segmenter": {"k": -1}})", "parameter 'segmenter.k' must be in [0, 1000000], got -1"},
      {R"({"features": {"min_abs_cos": 5}})",
       "parameter 'features.min_abs_cos' must be in [0, 1], got 5"},
      {R"({"object_map": {"picture_size": 0}})",
       "parameter 'object_map.picture_size' must be in [200, 8192], got 0"},
      {R"({"segmenter": {"k": 1e999}})", "not valid JSON"},
  };
  for (const auto& [json, message] : cases) {
    std::ofstream(tmp / "c.json", std::ios::trunc) << json;
    expectOneLine("config --config " + shellQuote(tmp / "c.json"),
                  (tmp / "c.json").string() + ": " + message, 5);
  }
}

TEST_F(CliReliability, MapRefusesAbsurdCoordinatesInsteadOfLoopingForever) {
  const TempDir tmp;
  fs::create_directories(tmp / "det");
  std::ofstream(tmp / "det" / "frames.jsonl")
      << R"({"frame":0,"pose":{"t":[0,0,0],"q":[0,0,0,1]},"detections":[)"
      << R"({"category":"door","world":[1e308,0,0],"score":1}]})"
      << "\n";
  expectOneLine("map " + shellQuote(tmp / "det") + " --quiet",
                "frames.jsonl: line 1: detection position is not finite or beyond 1e6 m", 5);
  std::ofstream(tmp / "det" / "frames.jsonl", std::ios::trunc)
      << R"({"frame":0,"pose":{"t":[1e20,0,0],"q":[0,0,0,1]},"detections":[]})"
      << "\n";
  expectOneLine("map " + shellQuote(tmp / "det") + " --quiet",
                "frames.jsonl: line 1: pose is not finite or beyond 1e6 m", 5);
  EXPECT_FALSE(fs::exists(tmp / "det" / "map.json"));
}

// Found while writing fuzz/frames_jsonl_fuzzer.cpp: `eval detection --score` read frames.jsonl with
// nlohmann's value(), which throws a message naming no file on a line that is not an object or a
// "frame" that is not a number.
TEST_F(CliReliability, EvalDetectionScoreNamesTheFileAndLineOfABrokenFramesJsonl) {
  const TempDir tmp;
  fs::create_directories(tmp / "det");
  const std::string jsonl = (tmp / "det" / "frames.jsonl").string();
  for (const auto& [line, message] : std::vector<std::pair<std::string, std::string>>{
           {"[1]", "line 1: not a JSON object"},
           {R"({"frame":"x"})", "line 1: no frame"},
           {R"({"frame":0,"detections":[{"instance":1,"category":7}]})",
            "line 1: \"category\" is not a string"}}) {
    std::ofstream(jsonl, std::ios::trunc) << line << "\n";
    expectOneLine("eval detection --detections " + shellQuote(tmp / "det") + " --truth " + seq(),
                  jsonl + ": " + message, 10);
  }
}

TEST_F(CliReliability, AnInputNameThatIsNotUtf8IsWrittenWithAReplacementCharacter) {
  const TempDir tmp;
  const fs::path odd = tmp / "rec\xff";
  fs::copy(sequence(), odd, fs::copy_options::recursive);
  const CommandResult r =
      runSegcat("segment " + shellQuote(odd) + " -o " + shellQuote(tmp / "out") + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto summary = nlohmann::json::parse(readFile(tmp / "out" / "summary.json"));
  EXPECT_EQ(summary["input"], (tmp / "rec\xef\xbf\xbd").string());
  EXPECT_EQ(summary["frames"], 3);
}

TEST_F(CliReliability, ConfigRangesArePrinted) {
  const CommandResult r = runSegcat("config --ranges");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["tracker.history"], nlohmann::json::array({1, 1000}));
  EXPECT_EQ(j["object_map.picture_size"], nlohmann::json::array({200, 8192}));
}

}  // namespace
}  // namespace segcat::test
