// frames.jsonl of a `segcat detect` run as `eval detection --score` reads it.
#include "segcat/eval_detection.hpp"

#include "core/json_number.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <limits>

namespace segcat {

std::vector<DetectedFrame> readDetectedFrames(const std::filesystem::path& frames_jsonl) {
  const std::string file = frames_jsonl.string();
  LineReader in(file, kMaxJsonLineBytes, "frames.jsonl file");
  std::vector<DetectedFrame> frames;
  std::string line;
  while (in.next(line)) {
    if (line.empty()) continue;
    const std::string where = "line " + std::to_string(in.lineNumber());
    const auto fail = [&](const std::string& reason) { throw Error(file, where + ": " + reason); };
    nlohmann::json rec;
    try {
      rec = nlohmann::json::parse(line);
    } catch (const nlohmann::json::exception& e) {
      fail(e.what());
    }
    // Checked member by member: nlohmann's value() throws on a non-object and converts a number
    // that does not fit an int with undefined behaviour.
    if (!rec.is_object()) fail("not a JSON object");
    const auto frame = rec.find("frame");
    const auto frame_number =
        frame == rec.end() ? std::nullopt
                           : detail::wholeNumberIn(*frame, 0, std::numeric_limits<int>::max());
    if (!frame_number) fail("no frame");
    DetectedFrame f;
    f.frame = static_cast<int>(*frame_number);
    if (const auto detections = rec.find("detections"); detections != rec.end()) {
      if (!detections->is_array()) fail("\"detections\" is not an array");
      for (const auto& d : *detections) {
        if (!d.is_object()) fail("a detection is not a JSON object");
        const auto instance = d.find("instance");
        const auto instance_number =
            instance == d.end() ? std::nullopt
                                : detail::wholeNumberIn(*instance, 1, kMaxDetectedInstance);
        if (!instance_number) fail("bad instance");
        const auto category = d.find("category");
        if (category != d.end() && !category->is_string()) fail("\"category\" is not a string");
        const auto m = static_cast<std::size_t>(*instance_number);
        if (f.categories.size() < m) f.categories.resize(m);
        f.categories[m - 1] = category == d.end() ? "" : category->get<std::string>();
      }
    }
    frames.push_back(std::move(f));
  }
  return frames;
}

}  // namespace segcat
