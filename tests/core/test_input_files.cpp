// Reading input files (docs/reliability.md "Limits"): only regular files, never blocking on a FIFO,
// never reading more than the cap, lines of bounded length.
#include "segcat/core.hpp"
#include "segcat/json_text.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <chrono>
#include <fstream>

namespace segcat {
namespace {

namespace fs = std::filesystem;

// The Error's reason, or "" when `read` did not throw.
template <class F>
std::string reasonOf(F&& read) {
  try {
    read();
  } catch (const Error& e) {
    return e.reason();
  }
  return {};
}

TEST(ReadInputFile, ReadsARegularFileWhole) {
  test::TempDir dir;
  std::ofstream(dir / "a.txt") << "one\ntwo\n";
  EXPECT_EQ(readInputFile((dir / "a.txt").string(), 100, "text file"), "one\ntwo\n");
  EXPECT_EQ(readInputFile((dir / "a.txt").string(), 8, "text file"), "one\ntwo\n");  // exactly 8
}

TEST(ReadInputFile, RefusesAFileLargerThanTheCap) {
  test::TempDir dir;
  std::ofstream(dir / "a.txt") << "123456789";
  EXPECT_EQ(reasonOf([&] { readInputFile((dir / "a.txt").string(), 8, "config file"); }),
            "larger than the 8 bytes a config file may be (docs/reliability.md)");
}

TEST(ReadInputFile, RefusesDevicesFoldersAndMissingFiles) {
  test::TempDir dir;
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(reasonOf([] { readInputFile("/dev/zero", kMaxConfigBytes, "config file"); }),
            "is a device, expected a regular config file");
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(1));
  EXPECT_EQ(reasonOf([&] { readInputFile(dir.path().string(), 100, "template store"); }),
            "is a folder, expected a template store");
  EXPECT_EQ(reasonOf([&] { readInputFile((dir / "nope").string(), 100, "template store"); }),
            "no such template store");
}

TEST(ReadInputFile, RefusesAFifoWithoutBlocking) {
  test::TempDir dir;
  const fs::path fifo = dir / "fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(reasonOf([&] { readInputFile(fifo.string(), 100, "config file"); }),
            "is a FIFO (named pipe), expected a regular config file");
  EXPECT_EQ(reasonOf([&] { LineReader lines(fifo.string(), 100, "frames.jsonl file"); }),
            "is a FIFO (named pipe), expected a regular frames.jsonl file");
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(1));
}

TEST(LineReader, ReadsLinesWithAndWithoutTheLastNewline) {
  test::TempDir dir;
  std::ofstream(dir / "a.jsonl") << "{}\n\n{\"a\":1}\nlast";
  LineReader lines((dir / "a.jsonl").string(), 100, "frames.jsonl file");
  std::string line;
  std::vector<std::string> got;
  while (lines.next(line)) got.push_back(line);
  EXPECT_EQ(got, (std::vector<std::string>{"{}", "", "{\"a\":1}", "last"}));
  EXPECT_EQ(lines.lineNumber(), 4);
}

TEST(LineReader, ALineLongerThanTheCapIsAnErrorNamingTheLine) {
  test::TempDir dir;
  // The long line spans several 64 KiB reads.
  std::ofstream(dir / "a.jsonl") << "short\n" << std::string(200000, 'x') << "\n";
  LineReader lines((dir / "a.jsonl").string(), 100000, "frames.jsonl file");
  std::string line;
  ASSERT_TRUE(lines.next(line));
  EXPECT_EQ(line, "short");
  EXPECT_EQ(reasonOf([&] { lines.next(line); }),
            "line 2 is longer than 100000 bytes (docs/reliability.md)");
}

TEST(ByteSize, NamesWholeUnits) {
  EXPECT_EQ(byteSize(kMaxTableBytes), "32 MiB");
  EXPECT_EQ(byteSize(2048), "2 KiB");
  EXPECT_EQ(byteSize(1000), "1000 bytes");
}

TEST(JsonText, AFileNameThatIsNotUtf8IsReplacedNotAnException) {
  const nlohmann::json j = {{"input", std::string("rec\xff")}};
  EXPECT_THROW((void)j.dump(), nlohmann::json::type_error);
  EXPECT_EQ(toJsonText(j), "{\"input\":\"rec\xef\xbf\xbd\"}");  // U+FFFD
  EXPECT_EQ(toJsonText({{"a", 1}}, 2), "{\n  \"a\": 1\n}");
}

TEST(PlausiblePosition, RefusesNonFiniteAndAbsurdCoordinates) {
  EXPECT_TRUE(isPlausiblePosition({1.0, -2.0, 1e6}));
  EXPECT_FALSE(isPlausiblePosition({1e308, 0, 0}));
  EXPECT_FALSE(isPlausiblePosition({0, std::numeric_limits<double>::infinity(), 0}));
  EXPECT_FALSE(isPlausiblePosition({0, 0, std::numeric_limits<double>::quiet_NaN()}));
}

}  // namespace
}  // namespace segcat
