#include "segcat/output.hpp"

#include "segcat/core.hpp"
#include "test_support.hpp"

#include <opencv2/imgcodecs.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <fstream>

namespace segcat {
namespace {

namespace fs = std::filesystem;

std::string readAll(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(OutputFolder, LabelsRoundTripExactly) {
  test::TempDir tmp;
  cv::Mat labels(4, 5, CV_32S);
  for (int i = 0; i < labels.rows * labels.cols; ++i) labels.at<int>(i) = i * 3000;  // up to 57000
  {
    OutputFolder out(tmp / "run", false);
    out.writeLabels(7, labels);
    out.commit();
  }
  const cv::Mat back = readLabelImage(tmp / "run" / "labels" / "000007.png");
  ASSERT_EQ(back.type(), CV_32S);
  EXPECT_EQ(cv::countNonZero(back != labels), 0);
}

TEST(OutputFolder, LabelTooLargeForSixteenBitsIsAnError) {
  test::TempDir tmp;
  OutputFolder out(tmp / "run", false);
  cv::Mat labels(2, 2, CV_32S, cv::Scalar(70000));
  EXPECT_THROW(out.writeLabels(0, labels), Error);
}

TEST(OutputFolder, FramesJsonlHasOneObjectPerLine) {
  test::TempDir tmp;
  {
    OutputFolder out(tmp / "run", false);
    out.appendFrame({{"frame", 0}});
    out.appendFrame({{"frame", 1}, {"name", "b"}});
    out.writeSummary({{"frames", 2}});
    out.commit();
  }
  EXPECT_EQ(readAll(tmp / "run" / "frames.jsonl"), "{\"frame\":0}\n{\"frame\":1,\"name\":\"b\"}\n");
  EXPECT_EQ(nlohmann::json::parse(readAll(tmp / "run" / "summary.json"))["frames"], 2);
}

TEST(OutputFolder, RefusesANonEmptyFolderWithoutOverwrite) {
  test::TempDir tmp;
  fs::create_directories(tmp / "run");
  std::ofstream(tmp / "run" / "keep.txt") << "old";
  try {
    OutputFolder out(tmp / "run", false);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not empty"), std::string::npos) << e.what();
    EXPECT_EQ(e.file(), (tmp / "run").string());
  }
  EXPECT_EQ(readAll(tmp / "run" / "keep.txt"), "old");
}

TEST(OutputFolder, AnEmptyExistingFolderIsFine) {
  test::TempDir tmp;
  fs::create_directories(tmp / "run");
  OutputFolder out(tmp / "run", false);
  out.writeText("a.txt", "x");
  out.commit();
  EXPECT_EQ(readAll(tmp / "run" / "a.txt"), "x");
}

TEST(OutputFolder, OverwriteReplacesTheOldRunOnlyAtCommit) {
  test::TempDir tmp;
  fs::create_directories(tmp / "run");
  std::ofstream(tmp / "run" / "old.txt") << "old";
  {
    OutputFolder out(tmp / "run", true);
    out.writeText("new.txt", "new");
    EXPECT_TRUE(fs::exists(tmp / "run" / "old.txt"));  // untouched until commit
    out.commit();
  }
  EXPECT_FALSE(fs::exists(tmp / "run" / "old.txt"));
  EXPECT_EQ(readAll(tmp / "run" / "new.txt"), "new");
  // No staging or backup folder is left beside it.
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(tmp.path())) ++entries;
  EXPECT_EQ(entries, 1);
}

TEST(OutputFolder, AFailedRunLeavesTheOldOutputIntactAndNoDebris) {
  test::TempDir tmp;
  fs::create_directories(tmp / "run");
  std::ofstream(tmp / "run" / "old.txt") << "old";
  {
    OutputFolder out(tmp / "run", true);
    out.writeText("new.txt", "new");
    // no commit: the run failed
  }
  EXPECT_EQ(readAll(tmp / "run" / "old.txt"), "old");
  EXPECT_FALSE(fs::exists(tmp / "run" / "new.txt"));
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(tmp.path())) ++entries;
  EXPECT_EQ(entries, 1);
}

TEST(OutputFolder, OutputPathThatIsAFileIsAnError) {
  test::TempDir tmp;
  std::ofstream(tmp / "file") << "x";
  EXPECT_THROW(OutputFolder(tmp / "file", true), Error);
}

TEST(ReadLabelImage, EightBitImageIsRejectedNamingTheFile) {
  test::TempDir tmp;
  const auto file = tmp / "eight.png";
  cv::imwrite(file.string(), cv::Mat(3, 3, CV_8U, cv::Scalar(5)));
  try {
    readLabelImage(file);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), file.string());
    EXPECT_NE(e.reason().find("16-bit"), std::string::npos);
  }
}

TEST(IdColor, IsStableAndNeverDark) {
  EXPECT_EQ(idColor(17), idColor(17));
  EXPECT_NE(idColor(1), idColor(2));
  for (int id = 0; id < 1000; ++id) {
    const cv::Vec3b c = idColor(id);
    EXPECT_GE(std::min({c[0], c[1], c[2]}), 40);
  }
}

TEST(DrawLabelOverlay, LeavesNoDepthPixelsAndMarksBoundaries) {
  cv::Mat color(2, 4, CV_8UC3, cv::Scalar(100, 100, 100));
  cv::Mat labels = (cv::Mat_<int>(2, 4) << 0, 1, 1, 2, 0, 1, 1, 2);
  cv::Mat out;
  drawLabelOverlay(color, labels, nullptr, 0.5, out);
  EXPECT_EQ(out.at<cv::Vec3b>(0, 0), cv::Vec3b(100, 100, 100));  // label 0 untouched
  EXPECT_EQ(out.at<cv::Vec3b>(0, 2), cv::Vec3b(20, 20, 20));     // 1|2 boundary
  const cv::Vec3b c = idColor(1);
  EXPECT_EQ(out.at<cv::Vec3b>(0, 1)[0], static_cast<std::uint8_t>(0.5 * 100 + 0.5 * c[0] + 0.5));
}

TEST(StageTimes, MedianMeanAndCount) {
  StageTimes t;
  for (double ms : {5.0, 1.0, 3.0, 100.0}) t.add("segment", ms);
  t.add(nlohmann::json{{"track", 2.0}, {"note", "x"}});
  const auto s = t.summary();
  EXPECT_DOUBLE_EQ(s["segment"]["median"].get<double>(), 4.0);
  EXPECT_DOUBLE_EQ(s["segment"]["mean"].get<double>(), 27.25);
  EXPECT_EQ(s["segment"]["frames"].get<int>(), 4);
  EXPECT_DOUBLE_EQ(t.median("track"), 2.0);
  EXPECT_FALSE(s.contains("note"));
  EXPECT_TRUE(std::isnan(t.median("missing")));
}

}  // namespace
}  // namespace segcat

// ---- issue 13: outputs never overlap inputs; staging folders never outlive their process ----

namespace segcat {
namespace {

std::string overlapError(const fs::path& out, const std::vector<std::string>& inputs,
                         bool overwrite = true) {
  try {
    OutputFolder folder(out, overwrite, inputs);
  } catch (const Error& e) {
    return e.what();
  }
  return {};
}

int countEntries(const fs::path& dir) {
  int n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}

// A process id that no longer runs: a child that has exited and been reaped.
pid_t deadPid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);
  return child;
}

TEST(OutputFolderInputs, AnOutputThatIsContainsOrLiesInsideAnInputIsRefusedUntouched) {
  test::TempDir tmp;
  const fs::path input = tmp / "rec";
  fs::create_directories(input / "rgb");
  std::ofstream(input / "rgb.txt") << "keep";
  const std::string in = input.string();
  EXPECT_EQ(overlapError(input, {in}),
            in + ": output is the input " + in + "; refusing to replace what the run reads");
  EXPECT_EQ(overlapError(input.string() + "/", {in}),
            in + "/: output is the input " + in + "; refusing to replace what the run reads");
  EXPECT_EQ(overlapError(tmp.path(), {in}), tmp.path().string() + ": output contains the input " +
                                                in + "; refusing to replace what the run reads");
  EXPECT_EQ(overlapError(input / "out", {in}), (input / "out").string() +
                                                   ": output lies inside the input " + in +
                                                   "; write it somewhere else");
  // Through `..` and a symbolic link too.
  fs::create_directory_symlink(input, tmp / "link");
  EXPECT_NE(overlapError(tmp / "link", {in}).find("output is the input"), std::string::npos);
  EXPECT_NE(overlapError(tmp / "rec" / "rgb" / "..", {in}).find("output is the input"),
            std::string::npos);
  // A file input inside the output (a template store, a config).
  EXPECT_NE(overlapError(input, {(input / "rgb.txt").string()}).find("output contains the input"),
            std::string::npos);
  EXPECT_EQ(test::readFile(input / "rgb.txt"), "keep");
  EXPECT_TRUE(fs::is_directory(input / "rgb"));
  EXPECT_EQ(countEntries(tmp.path()), 2);  // rec and link: no staging folder was made
  // Siblings, a shared prefix, empty paths and device URIs are fine.
  EXPECT_EQ(overlapError(tmp / "rec2", {in, "", "openni2://"}), "");
}

TEST(OutputFolderSignals, SigtermRemovesTheStagingFolderAndKeepsTheOldOutput) {
  test::TempDir tmp;
  fs::create_directories(tmp / "run");
  std::ofstream(tmp / "run" / "old.txt") << "old";
  const pid_t child = ::fork();
  if (child == 0) {
    OutputFolder out(tmp / "run", true);
    out.writeText("labels/000000.png", "x");
    out.writeText("frames.jsonl", "{}\n");
    ::raise(SIGTERM);
    ::_exit(3);  // not reached
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(WTERMSIG(status), SIGTERM);
  EXPECT_FALSE(fs::exists(tmp / (".run.partial-" + std::to_string(child))));
  EXPECT_EQ(countEntries(tmp.path()), 1);
  EXPECT_EQ(readAll(tmp / "run" / "old.txt"), "old");
}

TEST(OutputFolderSignals, StagingFoldersOfDeadProcessesAreRemovedByTheNextRun) {
  test::TempDir tmp;
  const pid_t dead = deadPid();
  const fs::path stale = tmp / (".run.partial-" + std::to_string(dead));
  fs::create_directories(stale / "labels");
  std::ofstream(stale / "labels" / "000000.png") << "x";
  const fs::path alive = tmp / (".run.partial-" + std::to_string(::getppid()));
  fs::create_directories(alive);
  const fs::path other = tmp / (".other.partial-" + std::to_string(dead));
  fs::create_directories(other);
  {
    OutputFolder out(tmp / "run", false);
    out.writeText("a.txt", "a");
    out.commit();
  }
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(alive));  // a running process's staging folder is left alone
  EXPECT_TRUE(fs::exists(other));  // another output's
  EXPECT_EQ(readAll(tmp / "run" / "a.txt"), "a");
}

TEST(OutputFolderSignals, AnInterruptedCommitsOldOutputIsPutBack) {
  test::TempDir tmp;
  const fs::path old = tmp / (".run.old-" + std::to_string(deadPid()));
  fs::create_directories(old);
  std::ofstream(old / "old.txt") << "old";
  // The commit had moved the old output aside and died before the new one was in place.
  EXPECT_NE(overlapError(tmp / "run", {}, false).find("output folder is not empty"),
            std::string::npos);
  EXPECT_EQ(readAll(tmp / "run" / "old.txt"), "old");
  EXPECT_FALSE(fs::exists(old));
}

TEST(StageTimes, MemoryIsBoundedOnLongStreamsAndCountMeanMaxStayExact) {
  StageTimes t;
  const int n = 100000;
  for (int i = 0; i < n; ++i) t.add("segment", i % 100 == 0 ? 50.0 : 10.0);
  const auto s = t.summary()["segment"];
  EXPECT_EQ(s["frames"].get<int>(), n);
  EXPECT_DOUBLE_EQ(s["mean"].get<double>(), (1000 * 50.0 + 99000 * 10.0) / n);
  EXPECT_DOUBLE_EQ(s["max"].get<double>(), 50.0);
  EXPECT_DOUBLE_EQ(s["median"].get<double>(), 10.0);  // from the 8192-value reservoir
  EXPECT_DOUBLE_EQ(s["p90"].get<double>(), 10.0);
}

}  // namespace
}  // namespace segcat
