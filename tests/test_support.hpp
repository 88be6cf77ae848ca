// Helpers shared by the tests: where the real data lives, temporary folders, running the CLI.
#pragma once

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace segcat::test {

// ../shared/data beside the source tree (or $SEGCAT_SHARED_DATA); empty when absent.
std::filesystem::path sharedDataDir();

// Paints a CV_8UC3 image grey 120 on its left half and 120 + step on its right half, each pixel
// with uniform ±3 noise drawn from `seed`: one boundary whose strength the step sets.
void paintGreyHalves(cv::Mat& color, int step, unsigned seed);

// A fresh empty folder under the system temp dir, removed by the destructor.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// Result of running the segcat binary.
struct CommandResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs `segcat ARGS` (ARGS is shell-quoted by the caller) with stdin closed.
CommandResult runSegcat(const std::string& args);

// The whole file as bytes ("" when it cannot be read).
std::string readFile(const std::filesystem::path& p);
// One JSON value per non-empty line of a JSON-lines file (frames.jsonl).
std::vector<nlohmann::json> readJsonLines(const std::filesystem::path& path);
// Regular files directly inside `dir`.
int countFiles(const std::filesystem::path& dir);
// The path in single quotes for the shell of runSegcat.
std::string shellQuote(const std::filesystem::path& p);

// Test suites on a static synthetic tabletop (160x120, seed 3, 30 fps timestamps) of `Frames`
// frames, rendered once per suite by `segcat synth` (a few seconds of CPU).
template <int Frames>
class StaticTabletopSuite : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    const CommandResult r =
        runSegcat("synth --scene tabletop-static --path static --frames " + std::to_string(Frames) +
                  " --seed 3 --width 160 --height 120 --quiet -o " + shellQuote(*dir_ / "seq"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::filesystem::path sequence() { return *dir_ / "seq"; }
  static inline TempDir* dir_ = nullptr;
};

}  // namespace segcat::test

// Skips the test (visibly) when ../shared/data/SUB is absent; fails instead when
// SEGCAT_REQUIRE_DATA=1 (set by .ci/run, so CI can never pass by skipping).
#define SEGCAT_SHARED_DATA(var, sub)                                               \
  const std::filesystem::path var = ::segcat::test::sharedDataDir() / (sub);       \
  if (::segcat::test::sharedDataDir().empty() || !std::filesystem::exists(var)) {  \
    if (std::getenv("SEGCAT_REQUIRE_DATA") != nullptr) {                           \
      FAIL() << "shared data missing: " << var << " (SEGCAT_REQUIRE_DATA is set)"; \
    }                                                                              \
    GTEST_SKIP() << "shared data absent: " << var;                                 \
  }
