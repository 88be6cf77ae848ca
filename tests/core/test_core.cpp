#include "segcat/core.hpp"

#include "core/json_number.hpp"

#include <gtest/gtest.h>

namespace segcat {
namespace {

// The readers' whole-number check: integers in range pass, floats (even whole ones, and 6.5e126,
// which get<int>() converts with undefined behaviour), other types and values out of range do not.
TEST(WholeNumberIn, AcceptsIntegersInRangeOnly) {
  using detail::wholeNumberIn;
  EXPECT_EQ(wholeNumberIn(nlohmann::json(640), 0, 999999), 640);
  EXPECT_EQ(wholeNumberIn(nlohmann::json(0), 0, 999999), 0);
  EXPECT_EQ(wholeNumberIn(nlohmann::json(999999), 0, 999999), 999999);
  EXPECT_FALSE(wholeNumberIn(nlohmann::json(1000000), 0, 999999));
  EXPECT_FALSE(wholeNumberIn(nlohmann::json(-1), 0, 999999));
  EXPECT_FALSE(wholeNumberIn(nlohmann::json(640.0), 0, 999999));
  EXPECT_FALSE(wholeNumberIn(nlohmann::json(6.5e126), 0, 999999));
  EXPECT_FALSE(wholeNumberIn(nlohmann::json("640"), 0, 999999));
  EXPECT_FALSE(wholeNumberIn(nlohmann::json(nullptr), 0, 999999));
  // An unsigned beyond int64 does not wrap into the range.
  EXPECT_FALSE(wholeNumberIn(nlohmann::json(std::uint64_t{1} << 63), 0, 999999));
  EXPECT_EQ(wholeNumberIn(nlohmann::json(std::uint64_t{7}), 1, 65535), 7);
  EXPECT_EQ(wholeNumberIn(nlohmann::json(-5), -10, -1), -5);
}

TEST(Intrinsics, ScalingKeepsTheImageCentre) {
  const Intrinsics vga;  // 525, 525, 319.5, 239.5 at 640x480
  const Intrinsics qvga = vga.scaled(320, 240);
  EXPECT_DOUBLE_EQ(qvga.fx, 262.5);
  EXPECT_DOUBLE_EQ(qvga.fy, 262.5);
  EXPECT_DOUBLE_EQ(qvga.cx, 159.5);
  EXPECT_DOUBLE_EQ(qvga.cy, 119.5);
  EXPECT_EQ(qvga.width, 320);
  EXPECT_EQ(qvga.height, 240);
}

TEST(BackProject, PrincipalPointLiesOnTheOpticalAxis) {
  const Intrinsics k;
  const Eigen::Vector3d p = backProject(k, k.cx, k.cy, 2.0);
  EXPECT_DOUBLE_EQ(p.x(), 0.0);
  EXPECT_DOUBLE_EQ(p.y(), 0.0);
  EXPECT_DOUBLE_EQ(p.z(), 2.0);
  const Eigen::Vector3d q = backProject(k, k.cx + 525.0, k.cy - 262.5, 2.0);
  EXPECT_DOUBLE_EQ(q.x(), 2.0);
  EXPECT_DOUBLE_EQ(q.y(), -1.0);
}

TEST(Error, MessageNamesTheFileAndTheReason) {
  const Error e("depth/0001.png", "truncated PNG");
  EXPECT_STREQ(e.what(), "depth/0001.png: truncated PNG");
  EXPECT_EQ(e.file(), "depth/0001.png");
  EXPECT_EQ(e.reason(), "truncated PNG");
}

}  // namespace
}  // namespace segcat
