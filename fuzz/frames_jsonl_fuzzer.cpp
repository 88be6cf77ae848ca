// frames.jsonl of a `segcat detect` run, through both of its readers: `segcat map`'s
// (objectMapFromFrames, src/pipeline/object_map.cpp: poses, detections and the map they build)
// and `eval detection --score`'s (readDetectedFrames, src/eval/detected_frames.cpp).
#include "fuzz_support.hpp"
#include "segcat/eval_detection.hpp"
#include "segcat/object_map.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace segcat;
  const auto path =
      fuzz::writeScratch("detect/frames.jsonl", {reinterpret_cast<const char*>(data), size});
  fuzz::expectOnlySegcatErrors([&] { (void)objectMapFromFrames(path, ObjectMapParams{}); });
  fuzz::expectOnlySegcatErrors([&] { (void)readDetectedFrames(path); });
  return 0;
}
