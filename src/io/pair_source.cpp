// The image-pair stream behind the TUM, 7-Scenes and pattern readers.
#include "io/detail.hpp"

namespace segcat::io {

void dropMissingFiles(std::vector<PairEntry>& entries, const std::string& source_name,
                      Warnings& warnings) {
  std::size_t missing = 0;
  std::string first;
  std::vector<PairEntry> kept;
  kept.reserve(entries.size());
  for (PairEntry& e : entries) {
    std::error_code ec;
    const bool has_color = fs::is_regular_file(e.color, ec);
    const bool has_depth = fs::is_regular_file(e.depth, ec);
    if (has_color && has_depth) {
      kept.push_back(std::move(e));
      continue;
    }
    if (missing++ == 0) first = (has_color ? e.depth : e.color).string();
  }
  if (missing > 0) {
    warnings.add(source_name + ": " + std::to_string(missing) +
                 " listed frame(s) skipped because an image is missing (first: " + first + ")");
  }
  entries = std::move(kept);
}

namespace {

class PairSource final : public FrameSource {
 public:
  PairSource(std::string name, std::string format, std::vector<PairEntry> entries,
             DepthDecoding decoding, IntrinsicsSpec intrinsics, Warnings warnings,
             std::optional<WorldGravity> gravity)
      : name_(std::move(name)),
        format_(std::move(format)),
        entries_(std::move(entries)),
        decoding_(decoding),
        intrinsics_(std::move(intrinsics)),
        warnings_(std::move(warnings)),
        gravity_(gravity) {}

  bool next(RgbdFrame& frame) override {
    if (position_ >= entries_.size()) return false;
    const PairEntry& e = entries_[position_];
    decoder_.readColor(e.color, frame.color);
    decoder_.readDepth(e.depth, decoding_, frame.depth);
    if (frame.color.size() != frame.depth.size()) {
      throw Error(e.depth.string(),
                  "depth " + std::to_string(frame.depth.cols) + "x" +
                      std::to_string(frame.depth.rows) + " does not match colour " +
                      std::to_string(frame.color.cols) + "x" + std::to_string(frame.color.rows) +
                      " (" + e.color.string() + ")");
    }
    frame.intrinsics = intrinsics_.forImage(frame.color.cols, frame.color.rows);
    frame.timestamp = e.timestamp;
    frame.world_from_camera = e.world_from_camera;
    frame.gravity = e.world_from_camera ? gravity_ : std::nullopt;
    frame.name = e.name.empty() ? e.color.stem().string() : e.name;
    frame.index = static_cast<int>(position_);
    ++position_;
    return true;
  }

  bool skip() override {
    if (position_ >= entries_.size()) return false;
    ++position_;
    return true;
  }

  std::optional<std::size_t> size() const override { return entries_.size(); }
  std::string name() const override { return name_; }
  std::string format() const override { return format_; }
  std::vector<std::string> warnings() const override { return warnings_.all(); }
  std::string intrinsicsOrigin() const override { return intrinsics_.origin; }

 private:
  std::string name_;
  std::string format_;
  std::vector<PairEntry> entries_;
  DepthDecoding decoding_;
  IntrinsicsSpec intrinsics_;
  Warnings warnings_;
  std::optional<WorldGravity> gravity_;
  ImageDecoder decoder_;
  std::size_t position_ = 0;
};

}  // namespace

std::unique_ptr<FrameSource> makePairSource(std::string name, std::string format,
                                            std::vector<PairEntry> entries, DepthDecoding decoding,
                                            IntrinsicsSpec intrinsics, Warnings warnings,
                                            std::optional<WorldGravity> gravity) {
  if (entries.empty()) throw Error(name, "no frames to read");
  return std::make_unique<PairSource>(std::move(name), std::move(format), std::move(entries),
                                      decoding, std::move(intrinsics), std::move(warnings),
                                      gravity);
}

}  // namespace segcat::io
