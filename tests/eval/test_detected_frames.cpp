// readDetectedFrames: frames.jsonl as `eval detection --score` reads it.
#include "segcat/eval_detection.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <fstream>

namespace segcat::test {
namespace {

namespace fs = std::filesystem;

TEST(DetectedFrames, ReadsFramesAndTheCategoryOfEachInstance) {
  const TempDir tmp;
  const fs::path file = tmp / "frames.jsonl";
  std::ofstream(file) << R"({"frame":0,"detections":[{"category":"door","instance":2}]})"
                      << "\n\n"
                      << R"({"frame":3,"detections":[]})"
                      << "\n";
  const std::vector<DetectedFrame> frames = readDetectedFrames(file);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].frame, 0);
  EXPECT_EQ(frames[0].categories, (std::vector<std::string>{"", "door"}));
  EXPECT_EQ(frames[1].frame, 3);
  EXPECT_TRUE(frames[1].categories.empty());
}

// Found while writing fuzz/frames_jsonl_fuzzer.cpp: an instance of 1e9 made the reader allocate a billion
// category names, and a frame of 1e20 was converted to int with undefined behaviour.
TEST(DetectedFrames, AbsurdInstancesAndFramesAreErrorsNamingTheLine) {
  const TempDir tmp;
  const fs::path file = tmp / "frames.jsonl";
  for (const char* line :
       {R"({"frame":0,"detections":[{"category":"door","instance":1000000000}]})",
        R"({"frame":0,"detections":[{"category":"door","instance":0}]})", R"({"frame":1e20})",
        R"({"frame":-1})", R"({"frame":0,"detections":5})", R"({"frame":0,"detections":[3]})",
        "{"}) {
    SCOPED_TRACE(line);
    std::ofstream(file, std::ios::trunc) << line << "\n";
    try {
      (void)readDetectedFrames(file);
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      EXPECT_EQ(e.file(), file.string());
      EXPECT_EQ(e.reason().rfind("line 1: ", 0), 0u) << e.reason();
    }
  }
}

}  // namespace
}  // namespace segcat::test
