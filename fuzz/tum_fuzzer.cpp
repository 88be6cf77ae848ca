// The TUM RGB-D reader (src/io/tum.cpp with text.cpp and poses.cpp): associations.txt, or
// rgb.txt + depth.txt and their association, then groundtruth.txt and the pose lookup per frame.
// Input: a layout byte, then up to three files separated by NUL bytes:
//   layout even: associations.txt \0 groundtruth.txt
//   layout odd:  rgb.txt \0 depth.txt \0 groundtruth.txt
// (no groundtruth.txt when its part is absent). rgb/1.png and depth/1.png exist, so list lines
// naming them survive the missing-file check and reach the pair source.
#include "fuzz_support.hpp"
#include "io/detail.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace segcat;
  if (size == 0) return 0;
  static const bool images = [] {
    fuzz::writeScratch("tum/rgb/1.png", "");
    fuzz::writeScratch("tum/depth/1.png", "");
    return true;
  }();
  (void)images;
  const bool lists = (data[0] & 1) != 0;
  const auto parts = fuzz::splitInput(data + 1, size - 1, lists ? 3 : 2);
  for (const char* name :
       {"tum/associations.txt", "tum/rgb.txt", "tum/depth.txt", "tum/groundtruth.txt"}) {
    fuzz::removeScratch(name);
  }
  std::size_t next = 0;
  if (lists) {
    fuzz::writeScratch("tum/rgb.txt", parts[next++]);
    if (next < parts.size()) fuzz::writeScratch("tum/depth.txt", parts[next++]);
  } else {
    fuzz::writeScratch("tum/associations.txt", parts[next++]);
  }
  if (next < parts.size()) fuzz::writeScratch("tum/groundtruth.txt", parts[next]);
  fuzz::expectOnlySegcatErrors([] {
    auto source = io::openTum(fuzz::scratchDir() / "tum", SourceOptions{});
    (void)source->size();
  });
  return 0;
}
