// The 7-Scenes reader (src/io/seven_scenes.cpp): a folder with one frame whose pose file is the
// input's first part and, when there is a second part (after a NUL byte), camera-intrinsics.txt.
#include "fuzz_support.hpp"
#include "io/detail.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace segcat;
  static const bool images = [] {
    fuzz::writeScratch("7scenes/frame-000000.color.png", "");
    fuzz::writeScratch("7scenes/frame-000000.depth.png", "");
    return true;
  }();
  (void)images;
  const auto parts = fuzz::splitInput(data, size, 2);
  fuzz::writeScratch("7scenes/frame-000000.pose.txt", parts[0]);
  if (parts.size() > 1) {
    fuzz::writeScratch("7scenes/camera-intrinsics.txt", parts[1]);
  } else {
    fuzz::removeScratch("7scenes/camera-intrinsics.txt");
  }
  fuzz::expectOnlySegcatErrors([] {
    auto source = io::openSevenScenes(fuzz::scratchDir() / "7scenes", SourceOptions{});
    (void)source->size();
  });
  return 0;
}
