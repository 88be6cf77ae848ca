// Trajectories and pose files (src/io/poses.cpp on text.cpp): one input read both as a TUM
// trajectory (groundtruth.txt, --poses), looked up at its own stamps and between them, and as a
// 7-Scenes 4x4 pose matrix.
#include "fuzz_support.hpp"
#include "io/detail.hpp"

#include <algorithm>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace segcat;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const auto trajectory_file = fuzz::writeScratch("poses/trajectory.txt", bytes);
  fuzz::expectOnlySegcatErrors([&] {
    std::vector<io::StampedPose> poses = io::readTumTrajectory(trajectory_file);
    std::stable_sort(poses.begin(), poses.end(),
                     [](const auto& a, const auto& b) { return a.timestamp < b.timestamp; });
    for (std::size_t i = 0; i < poses.size() && i < 64; ++i) {
      (void)io::poseAt(poses, poses[i].timestamp);
      if (i + 1 < poses.size()) {
        (void)io::poseAt(poses, 0.5 * (poses[i].timestamp + poses[i + 1].timestamp));
      }
    }
  });
  const auto matrix_file = fuzz::writeScratch("poses/frame-000000.pose.txt", bytes);
  fuzz::expectOnlySegcatErrors([&] { (void)io::readPoseMatrix(matrix_file); });
  return 0;
}
