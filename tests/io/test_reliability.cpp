// Issue 13 regressions in the readers (docs/reliability.md): frame-number patterns never reach
// printf, headers are checked against the file before allocating, special files are refused, and
// non-finite or absurd poses and intrinsics are errors.
#include "io/detail.hpp"
#include "io_test_helpers.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <sys/stat.h>

#include <chrono>
#include <fstream>

namespace segcat {
namespace {

namespace fs = std::filesystem;
using test::writeText;

// The Error's what(), or "" when `f` did not throw.
template <class F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return {};
}

// Opens `path` and reads every frame; the Error's what() or "".
std::string readError(const std::string& path, const SourceOptions& options = {}) {
  return errorOf([&] {
    auto source = openSource(path, options);
    RgbdFrame f;
    while (source->next(f)) {
    }
  });
}

TEST(FrameNumberPattern, FormatsTheDocumentedConversions) {
  EXPECT_EQ(FrameNumberPattern("gt/%06d.png", "--gt-pattern").format(42), "gt/000042.png");
  EXPECT_EQ(FrameNumberPattern("f%d.png", "--gt-pattern").format(1234567), "f1234567.png");
  EXPECT_EQ(FrameNumberPattern("100%%/%03d.png", "--gt-pattern").format(7), "100%/007.png");
  EXPECT_EQ(FrameNumberPattern("%04d", "--gt-pattern").format(-3), "-003");
  EXPECT_EQ(FrameNumberPattern::escaped("/data/50%/x"), "/data/50%%/x");
}

TEST(FrameNumberPattern, RefusesEveryOtherConversion) {
  for (const char* bad : {"x%s.png", "x%n.png", "%x", "%5d", "%*d", "%00d", "%010d", "%d%d",
                          "plain.png", "%", "%ld", "%.3d"}) {
    SCOPED_TRACE(bad);
    const std::string what = errorOf([&] { FrameNumberPattern(bad, "--gt-pattern"); });
    EXPECT_EQ(what.rfind("--gt-pattern: '" + std::string(bad) + "': ", 0), 0u) << what;
  }
  EXPECT_EQ(errorOf([] { FrameNumberPattern("x%s.png", "--gt-pattern"); }),
            "--gt-pattern: 'x%s.png': only %d or %0Nd is allowed (give one frame number as %d or "
            "%0Nd, e.g. 'gt/%06d.png')");
}

const char* kPcdHeader =
    "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z rgba\nSIZE 4 4 4 4\n"
    "TYPE F F F U\nCOUNT 1 1 1 1\n";

TEST(PcdLimits, AHugeHeaderOnATinyFileIsRefusedBeforeAllocating) {
  test::TempDir dir;
  writeText(dir / "ascii.pcd", std::string(kPcdHeader) +
                                   "WIDTH 20000\nHEIGHT 20000\nVIEWPOINT 0 0 0 1 0 0 0\n"
                                   "POINTS 400000000\nDATA ascii\n1 2 3 4\n");
  EXPECT_EQ(readError((dir / "ascii.pcd").string()),
            (dir / "ascii.pcd").string() +
                ": cannot read PCD (header claims 20000x20000 points of 16 bytes, more than "
                "256 MiB)");
  writeText(dir / "binary.pcd", std::string(kPcdHeader) +
                                    "WIDTH 2000\nHEIGHT 2000\nVIEWPOINT 0 0 0 1 0 0 0\n"
                                    "POINTS 4000000\nDATA binary\nxxxx");
  EXPECT_EQ(readError((dir / "binary.pcd").string()),
            (dir / "binary.pcd").string() +
                ": cannot read PCD (header claims 2000x2000 points of 16 bytes, more than the " +
                std::to_string(fs::file_size(dir / "binary.pcd")) + "-byte file can hold)");
}

// Found by fuzz/pcd_fuzzer.cpp: PCL allocates at every POINTS line (keys match by prefix) and,
// without a DATA line, reads on; the precheck looked at the last exact "POINTS" only, and at
// nothing without DATA, so these headers allocated 16 GB (std::bad_alloc) before failing.
TEST(PcdLimits, EveryPointsLineAndAHeaderWithoutDataAreCheckedBeforeAllocating) {
  test::TempDir dir;
  const std::string head = std::string(kPcdHeader) + "WIDTH 4\nHEIGHT 3\nVIEWPOINT 0 0 0 1 0 0 0\n";
  std::string body;  // the 12 points the last POINTS line and WIDTH x HEIGHT promise
  for (int i = 0; i < 12; ++i) body += "1 2 3 4\n";
  writeText(dir / "nodata.pcd", head + "POINTS 1000000000\n" + body);
  EXPECT_EQ(readError((dir / "nodata.pcd").string()),
            (dir / "nodata.pcd").string() +
                ": cannot read PCD (corrupted header: no DATA line in the first 64 KiB)");
  const std::string huge = (dir / "two.pcd").string() +
                           ": cannot read PCD (header claims 1000000000 points of 16 bytes, more "
                           "than 256 MiB)";
  writeText(dir / "two.pcd", head + "POINTS 1000000000\nPOINTS 12\nDATA ascii\n" + body);
  EXPECT_EQ(readError((dir / "two.pcd").string()), huge);
  writeText(dir / "two.pcd", head + "POINTSX 1000000000\nPOINTS 12\nDATA ascii\n" + body);
  EXPECT_EQ(readError((dir / "two.pcd").string()), huge);
  // Found by the fuzzer too: a field SIZE beyond 1 MiB was capped at 1 MiB in the check, so
  // 12 points of 477777789 bytes passed as 12 MiB and PCL allocated 5.7 GB.
  writeText(dir / "wide.pcd",
            "VERSION 0.7\nFIELDS x y z rgba\nSIZE 4 477777777 4 4\nTYPE F F F U\n"
            "COUNT 1 1 1 1\nWIDTH 4\nHEIGHT 3\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 12\nDATA ascii\n" +
                body);
  EXPECT_EQ(readError((dir / "wide.pcd").string()),
            (dir / "wide.pcd").string() +
                ": cannot read PCD (header claims 4x3 points of 477777789 bytes, more than 256 "
                "MiB)");
  // Found by the fuzzer (fuzz/findings/pcd-readheader-257gb.pcd): PCL's readHeader goes on after
  // DATA while the lines start with a header key, so a POINTS line there allocated 257 GB.
  writeText(dir / "after.pcd",
            head + "POINTS 12\nDATA binary\nVIEWPOINT 1 0 0 1 0 0 0\nPOINTS 12858417250\n" + body);
  EXPECT_EQ(readError((dir / "after.pcd").string()),
            (dir / "after.pcd").string() +
                ": cannot read PCD (header claims 12858417250 points of 16 bytes, more than 256 "
                "MiB)");
  // FIELDS alone gives every field 4 bytes (PCL's default), and POINTS allocates with that.
  writeText(dir / "fields.pcd",
            "FIELDS x y z\nWIDTH 4\nHEIGHT 3\nPOINTS 100000000\nPOINTS 12\nDATA ascii\n" + body);
  EXPECT_EQ(readError((dir / "fields.pcd").string()),
            (dir / "fields.pcd").string() +
                ": cannot read PCD (header claims 100000000 points of 12 bytes, more than 256 "
                "MiB)");
  // Found by the fuzzer (fuzz/findings/pcd-fields-after-data.pcd): a FIELDS line after DATA
  // made the points 20 bytes after POINTS had sized the data for 16, and PCL's binary reader read
  // 48 bytes past it (AddressSanitizer: SEGV in PCDReader::readBodyBinary).
  writeText(dir / "late.pcd",
            head + "POINTS 12\nDATA binary\nFIELDS x y z rgba w\n" + std::string(240, '\0'));
  EXPECT_EQ(readError((dir / "late.pcd").string()),
            (dir / "late.pcd").string() +
                ": cannot read PCD (corrupted header: 192 bytes of data for 240)");
  writeText(dir / "good.pcd", head + "POINTS 12\nDATA ascii\n" + body);
  EXPECT_EQ(readError((dir / "good.pcd").string()), "");
}

TEST(PcdLimits, ACompressedSizeBeyondTheFileIsRefused) {
  test::TempDir dir;
  std::string text =
      std::string(kPcdHeader) +
      "WIDTH 2\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA binary_compressed\n";
  const std::uint32_t sizes[2] = {0xFFFFFFF0u, 64};  // 4 GB compressed, in a 200-byte file
  text.append(reinterpret_cast<const char*>(sizes), sizeof sizes).append("abcd");
  writeText(dir / "c.pcd", text);
  EXPECT_EQ(readError((dir / "c.pcd").string()),
            (dir / "c.pcd").string() + ": cannot read PCD (compressed data truncated)");
  text = std::string(kPcdHeader) +
         "WIDTH 2\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA binary_compressed\n";
  const std::uint32_t big[2] = {4, 0xFFFFFFF0u};  // claims 4 GB uncompressed
  text.append(reinterpret_cast<const char*>(big), sizeof big).append("abcd");
  writeText(dir / "u.pcd", text);
  EXPECT_EQ(readError((dir / "u.pcd").string()),
            (dir / "u.pcd").string() +
                ": cannot read PCD (uncompressed size 4294967280 differs from the header's 64 "
                "bytes)");
}

TEST(PcdLimits, NonNumericOrMissingAsciiValuesAreErrors) {
  test::TempDir dir;
  const std::string head = std::string(kPcdHeader) +
                           "WIDTH 2\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA ascii\n";
  writeText(dir / "word.pcd", head + "1 1 1 0\n1 1 one 0\nnan nan nan 0\n1 1 2 0\n");
  EXPECT_EQ(readError((dir / "word.pcd").string()),
            (dir / "word.pcd").string() + ": data line 2: 'one' is not a number");
  writeText(dir / "short.pcd", head + "1 1 1 0\n1 1 1 0\n1 1 1 00000000\n");
  EXPECT_EQ(readError((dir / "short.pcd").string()),
            (dir / "short.pcd").string() +
                ": cannot read PCD (ascii data has fewer numbers than the header's 16)");
  writeText(dir / "tiny.pcd", head + "1 1 1 0\n");
  EXPECT_EQ(readError((dir / "tiny.pcd").string()),
            (dir / "tiny.pcd").string() +
                ": cannot read PCD (header claims 2x2 points of 16 bytes, more than the " +
                std::to_string(fs::file_size(dir / "tiny.pcd")) + "-byte file can hold)");
}

TEST(SpecialFiles, DevZeroAndFifosAreRefusedAtOnce) {
  test::TempDir dir;
  const fs::path fifo = dir / "fifo.txt";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const auto start = std::chrono::steady_clock::now();
  SourceOptions o;
  o.intrinsics_file = "/dev/zero";
  EXPECT_EQ(errorOf([&] { io::chooseIntrinsics(o, {}, std::nullopt); }),
            "/dev/zero: is a device, expected a regular text file");
  o.intrinsics_file = fifo.string();
  EXPECT_EQ(errorOf([&] { io::chooseIntrinsics(o, {}, std::nullopt); }),
            fifo.string() + ": is a FIFO (named pipe), expected a regular text file");
  EXPECT_EQ(errorOf([] { io::readTumTrajectory("/dev/zero"); }),
            "/dev/zero: is a device, expected a regular text file");
  EXPECT_EQ(errorOf([&] { io::readTumTrajectory(dir.path()); }),
            dir.path().string() + ": is a folder, expected a text file");
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(2));
}

TEST(SpecialFiles, AnImageThatIsAFifoIsRefused) {
  test::TempDir dir;
  cv::imwrite((dir / "c.png").string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(1, 2, 3)));
  ASSERT_EQ(::mkfifo((dir / "d.png").c_str(), 0600), 0);
  SourceOptions o;
  o.color_pattern = "c.png";
  o.depth_pattern = "d.png";
  o.intrinsics = std::array<double, 4>{525, 525, 319.5, 239.5};
  EXPECT_EQ(readError(dir.path().string(), o),
            (dir / "d.png").string() + ": is a FIFO (named pipe), expected a regular image file");
}

TEST(ImageLimits, APngDeclaringSixtyThousandSquaredIsRefusedNamingTheFile) {
  test::TempDir dir;
  cv::imwrite((dir / "c.png").string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(1, 2, 3)));
  cv::imwrite((dir / "d.png").string(), cv::Mat(48, 64, CV_16U, cv::Scalar(1000)));
  std::string png = test::readFile(dir / "d.png");
  const unsigned char size[8] = {0, 0, 0xEA, 0x60, 0, 0, 0xEA, 0x60};  // 60000 x 60000
  png.replace(16, 8, reinterpret_cast<const char*>(size), 8);
  std::ofstream(dir / "d.png", std::ios::binary | std::ios::trunc) << png;
  SourceOptions o;
  o.color_pattern = "c.png";
  o.depth_pattern = "d.png";
  o.intrinsics = std::array<double, 4>{525, 525, 319.5, 239.5};
  EXPECT_EQ(readError(dir.path().string(), o),
            (dir / "d.png").string() +
                ": header declares 60000x60000 pixels (at most 64 million are read)");
}

TEST(PoseLimits, NonFiniteOrAbsurdTrajectoryPositionsAreErrors) {
  test::TempDir dir;
  writeText(dir / "inf.txt", "1.0 0 0 0 0 0 0 1\n2.0 inf 0 0 0 0 0 1\n");
  EXPECT_EQ(errorOf([&] { io::readTumTrajectory(dir / "inf.txt"); }),
            (dir / "inf.txt").string() + ": line 2: position is not finite or beyond 1e6 m");
  writeText(dir / "far.txt", "1.0 0 1e20 0 0 0 0 1\n");
  EXPECT_EQ(errorOf([&] { io::readTumTrajectory(dir / "far.txt"); }),
            (dir / "far.txt").string() + ": line 1: position is not finite or beyond 1e6 m");
  writeText(dir / "time.txt", "nan 0 0 0 0 0 0 1\n");
  EXPECT_EQ(errorOf([&] { io::readTumTrajectory(dir / "time.txt"); }),
            (dir / "time.txt").string() + ": line 1: timestamp is not finite");
}

TEST(PoseLimits, PoseMatricesMustBeRigidAndNear) {
  test::TempDir dir;
  writeText(dir / "far.pose.txt", "1 0 0 1e20\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_EQ(errorOf([&] { io::readPoseMatrix(dir / "far.pose.txt"); }),
            (dir / "far.pose.txt").string() + ": position is beyond 1e6 m");
  writeText(dir / "scaled.pose.txt", "1e20 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_EQ(errorOf([&] { io::readPoseMatrix(dir / "scaled.pose.txt"); }),
            (dir / "scaled.pose.txt").string() +
                ": not a rigid transform (rotation not orthonormal or last row not 0 0 0 1)");
  writeText(dir / "lost.pose.txt", "inf 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_FALSE(io::readPoseMatrix(dir / "lost.pose.txt").has_value());  // 7-Scenes: lost tracking
}

TEST(IntrinsicsLimits, FlagValuesGetTheSameChecksAsAFile) {
  SourceOptions o;
  o.intrinsics = std::array<double, 4>{std::numeric_limits<double>::infinity(),
                                       std::numeric_limits<double>::infinity(), 1, 1};
  EXPECT_EQ(errorOf([&] { io::chooseIntrinsics(o, {}, std::nullopt); }),
            "--intrinsics: focal lengths must be positive and finite");
  o.intrinsics = std::array<double, 4>{1e300, 1e300, 1, 1};
  EXPECT_EQ(errorOf([&] { io::chooseIntrinsics(o, {}, std::nullopt); }),
            "--intrinsics: focal lengths and principal point must be at most 1000000 px");
  o.intrinsics = std::array<double, 4>{525, 525, 319.5, 239.5};
  EXPECT_EQ(io::chooseIntrinsics(o, {}, std::nullopt)->origin, "--intrinsics");
}

// Found by the fuzzer: an Open3D intrinsics JSON whose width is 6.5e126 was converted to int with
// undefined behaviour (nlohmann's value<int> casts a float); image sizes must be whole numbers.
TEST(IntrinsicsLimits, OpenJsonImageSizesMustBeWholePixelCounts) {
  test::TempDir dir;
  const std::string matrix = R"("intrinsic_matrix": [525, 0, 0, 0, 525, 0, 319.5, 239.5, 1])";
  writeText(dir / "huge.json", R"({"width": 6.5e126, "height": 480, )" + matrix + "}");
  writeText(dir / "half.json", R"({"width": 640.5, "height": 480, )" + matrix + "}");
  writeText(dir / "text.json", R"({"width": 640, "height": "480", )" + matrix + "}");
  writeText(dir / "good.json", R"({"width": 640, "height": 480, )" + matrix + "}");
  for (const char* name : {"huge.json", "half.json"}) {
    EXPECT_EQ(errorOf([&] { io::readIntrinsicsFile(dir / name); }),
              (dir / name).string() + ": width must be a whole number of pixels below 1e6");
  }
  EXPECT_EQ(errorOf([&] { io::readIntrinsicsFile(dir / "text.json"); }),
            (dir / "text.json").string() + ": height must be a whole number of pixels below 1e6");
  const io::IntrinsicsSpec k = io::readIntrinsicsFile(dir / "good.json");
  EXPECT_EQ(k.width, 640);
  EXPECT_EQ(k.height, 480);
}

}  // namespace
}  // namespace segcat
