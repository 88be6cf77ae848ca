#include "segcat/output.hpp"

#include "segcat/core.hpp"
#include "test_support.hpp"

#include <opencv2/imgcodecs.hpp>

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
