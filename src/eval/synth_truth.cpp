// Synthetic sequences (segcat synth) as labelled frames for the segmentation quality benchmark.
#include "segcat/eval_segmentation.hpp"
#include "segcat/io.hpp"
#include "segcat/synth.hpp"

#include <unordered_map>

namespace segcat::eval {

bool isLargeCategory(int category) {
  return category == synth::kDoor || category == synth::kFileCabinet || category == synth::kChair ||
         category == synth::kRefrigerator;
}

std::vector<LabelledFrame> loadSynthFolder(const std::string& dir, int step, int min_pixels) {
  if (step < 1) throw Error(dir, "step must be >= 1");
  const synth::GroundTruthReader truth(dir);
  std::unordered_map<int, int> category_of;  // instance id -> category
  for (const synth::SceneObject& o : truth.scene().objects) category_of[o.instance_id] = o.category;
  auto source = openSource(dir, SourceOptions{});
  std::vector<LabelledFrame> frames;
  RgbdFrame frame;
  for (std::size_t i = 0; source->next(frame); ++i) {
    if (i % static_cast<std::size_t>(step) != 0) continue;
    const synth::SynthGroundTruth gt = truth.read(i);
    LabelledFrame out;
    out.frame = frame;
    out.frame.color = frame.color.clone();  // the reader reuses its buffers
    out.frame.depth = frame.depth.clone();
    // Valid-depth pixels per instance; structure and small objects become "1" (like mOSD's table).
    std::unordered_map<int, int> pixels;
    for (int y = 0; y < gt.instances.rows; ++y) {
      const auto* id = gt.instances.ptr<std::uint16_t>(y);
      const float* z = out.frame.depth.ptr<float>(y);
      for (int x = 0; x < gt.instances.cols; ++x) {
        if (z[x] > 0 && id[x] != 0) ++pixels[id[x]];
      }
    }
    std::unordered_map<int, int> object_of;  // instance id -> 1 or 2..
    out.category.assign(2, -1);
    int next = 2;
    for (int y = 0; y < gt.instances.rows; ++y) {
      for (int x = 0; x < gt.instances.cols; ++x) {
        const int id = gt.instances.at<std::uint16_t>(y, x);
        if (id == 0 || object_of.count(id)) continue;
        const auto category = category_of.find(id);
        const bool object = category != category_of.end() &&
                            category->second != synth::kBackground && pixels[id] >= min_pixels;
        object_of[id] = object ? next++ : 1;
        if (object) out.category.push_back(category->second);
      }
    }
    out.objects.create(gt.instances.size(), CV_32S);
    for (int y = 0; y < gt.instances.rows; ++y) {
      const auto* id = gt.instances.ptr<std::uint16_t>(y);
      const float* z = out.frame.depth.ptr<float>(y);
      int* o = out.objects.ptr<int>(y);
      for (int x = 0; x < gt.instances.cols; ++x)
        o[x] = z[x] > 0 && id[x] != 0 ? object_of[id[x]] : 0;
    }
    frames.push_back(std::move(out));
  }
  if (frames.empty()) throw Error(dir, "no frames");
  return frames;
}

}  // namespace segcat::eval
