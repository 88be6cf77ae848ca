// 7-Scenes style folders: frame-NNNNNN.color.{png,jpg}, .depth.png (mm), .pose.txt (4x4).
#include "io/detail.hpp"

#include <algorithm>
#include <regex>

namespace segcat::io {
namespace {

constexpr double kSevenScenesRate = 30.0;  // Hz: Kinect v1 video; the files carry no timestamps

const std::regex& colorName() {
  static const std::regex pattern(R"(frame-(\d+)\.color\.(png|jpg|jpeg))", std::regex::icase);
  return pattern;
}

struct Numbered {
  long number;
  fs::path color;
};

std::vector<Numbered> listColorFrames(const fs::path& folder) {
  std::vector<Numbered> frames;
  std::error_code ec;
  for (const auto& item : fs::directory_iterator(folder, ec)) {
    const std::string name = item.path().filename().string();
    std::smatch m;
    if (std::regex_match(name, m, colorName())) frames.push_back({std::stol(m[1]), item.path()});
  }
  std::sort(frames.begin(), frames.end(), [](const Numbered& a, const Numbered& b) {
    return a.number != b.number ? a.number < b.number : a.color < b.color;
  });
  return frames;
}

}  // namespace

bool looksLikeSevenScenes(const fs::path& folder) {
  std::error_code ec;
  for (const auto& item : fs::directory_iterator(folder, ec)) {
    const std::string name = item.path().filename().string();
    if (std::regex_match(name, colorName())) return true;
  }
  return false;
}

std::unique_ptr<FrameSource> openSevenScenes(const fs::path& folder, const SourceOptions& options) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    throw Error(folder.string(), fs::exists(folder, ec)
                                     ? "not a folder (7-Scenes input is a folder)"
                                     : "no such folder");
  }
  const std::vector<Numbered> frames = listColorFrames(folder);
  if (frames.empty()) throw Error(folder.string(), "no frame-NNNNNN.color.png|jpg files");
  Warnings warnings;
  std::vector<PairEntry> entries;
  entries.reserve(frames.size());
  long last = -1;
  for (const Numbered& f : frames) {
    if (f.number == last) continue;  // both .png and .jpg of one frame: take the first
    last = f.number;
    const std::string stem =
        f.color.filename().string().substr(0, f.color.filename().string().find(".color."));
    PairEntry e;
    e.color = f.color;
    e.name = stem;
    e.depth = folder / (stem + ".depth.png");
    e.timestamp = static_cast<double>(f.number) / kSevenScenesRate;
    if (const fs::path pose = folder / (stem + ".pose.txt"); fs::is_regular_file(pose, ec)) {
      e.world_from_camera = readPoseMatrix(pose);
    }
    entries.push_back(std::move(e));
  }
  dropMissingFiles(entries, folder.string(), warnings);
  auto k = chooseIntrinsics(options, folder, std::nullopt);
  if (!k) {
    // The calibration 7-Scenes publishes for all its sequences.
    warnings.add(folder.string() +
                 ": no camera-intrinsics.txt; using 7-Scenes' published fx=fy=585 cx=320 cy=240");
    k = IntrinsicsSpec{585.0, 585.0, 320.0, 240.0, 640, 480, "7-Scenes published default"};
  }
  return makePairSource(folder.string(), "7scenes", std::move(entries),
                        depthDecoding(options, 1000.0), std::move(*k), std::move(warnings));
}

}  // namespace segcat::io
