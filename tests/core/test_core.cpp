#include "segcat/core.hpp"

#include <gtest/gtest.h>

namespace segcat {
namespace {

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
