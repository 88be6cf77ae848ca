// The pattern reader (src/io/pattern.cpp): --color and --depth patterns (printf-like numbers, a
// glob, or one file) matched against a folder, with a --poses trajectory, and the frame-number
// patterns of --gt-pattern (FrameNumberPattern). Input: color \0 depth \0 poses file (no --poses
// when the third part is absent).
#include "fuzz_support.hpp"
#include "io/detail.hpp"

#include <climits>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace segcat;
  static const bool images = [] {
    for (const char* name :
         {"pat/0001_rgb.png", "pat/0001_depth.png", "pat/0002_rgb.png", "pat/0002_depth.png",
          "pat/12_rgb.png", "pat/a_rgb.png", "pat/a_depth.png", "pat/sub/7.png"}) {
      fuzz::writeScratch(name, "");
    }
    return true;
  }();
  (void)images;
  const auto parts = fuzz::splitInput(data, size, 3);
  SourceOptions options;
  options.color_pattern = std::string(parts[0]);
  if (parts.size() > 1) options.depth_pattern = std::string(parts[1]);
  if (parts.size() > 2) {
    fuzz::writeScratch("pat/poses.txt", parts[2]);
    options.poses_file = "poses.txt";
  }
  fuzz::expectOnlySegcatErrors([&] {
    auto source = io::openPattern(fuzz::scratchDir() / "pat", options);
    (void)source->size();
  });
  fuzz::expectOnlySegcatErrors([&] {
    const FrameNumberPattern pattern(options.color_pattern, "--gt-pattern");
    for (int frame : {0, 7, 123456789, -1, INT_MAX, INT_MIN}) (void)pattern.format(frame);
  });
  return 0;
}
