// Writes the seed corpora of the fuzz targets into OUT/<target>/: real files from the shared data
// folder (DATA, ../shared/data) where it has that kind of input, and small inputs made by segcat's
// and PCL's own writers where it has none (SFV streams, template stores, configs, frames.jsonl,
// small PCDs in all three encodings). Usage: make_seeds DATA OUT
#include "objects/sfv_fixtures.hpp"  // tests/: the flat panel SFV of the object tests
#if SEGCAT_FUZZ_PIPELINE
#include "segcat/config.hpp"
#endif
#include "segcat/features.hpp"
#include "segcat/objects.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace segcat;

namespace {

fs::path out_root;

void seed(const std::string& target, const std::string& name, const std::string& bytes) {
  const fs::path dir = out_root / target;
  fs::create_directories(dir);
  std::ofstream(dir / name, std::ios::binary) << bytes;
}

std::string slurp(const fs::path& file, std::size_t max_bytes = 1u << 20) {
  std::ifstream in(file, std::ios::binary);
  std::string text(std::istreambuf_iterator<char>(in), {});
  if (text.size() > max_bytes) text.resize(max_bytes);
  return text;
}

// Files of `folder` whose name ends in `suffix`, at most `limit`, in name order.
std::vector<fs::path> filesIn(const fs::path& folder, const std::string& suffix,
                              std::size_t limit) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() >= suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      files.push_back(e.path());
    }
  }
  std::sort(files.begin(), files.end());
  if (files.size() > limit) files.resize(limit);
  return files;
}

// A width x height organized cloud of x y z rgb floats: a tilted plane, a few NaN points.
pcl::PCLPointCloud2 smallCloud(int width, int height) {
  pcl::PCLPointCloud2 cloud;
  cloud.width = static_cast<std::uint32_t>(width);
  cloud.height = static_cast<std::uint32_t>(height);
  const char* names[] = {"x", "y", "z", "rgb"};
  for (std::uint32_t i = 0; i < 4; ++i) {
    pcl::PCLPointField f;
    f.name = names[i];
    f.offset = 4 * i;
    f.datatype = pcl::PCLPointField::FLOAT32;
    f.count = 1;
    cloud.fields.push_back(f);
  }
  cloud.point_step = 16;
  cloud.row_step = cloud.point_step * cloud.width;
  cloud.is_dense = false;
  cloud.data.resize(static_cast<std::size_t>(cloud.row_step) * cloud.height);
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      const float z = 1.0f + 0.01f * static_cast<float>(r + c);
      float p[4] = {(static_cast<float>(c) - 0.5f * static_cast<float>(width)) * z / 525.0f,
                    (static_cast<float>(r) - 0.5f * static_cast<float>(height)) * z / 525.0f, z,
                    0.0f};
      if ((r * width + c) % 7 == 3) p[0] = p[1] = p[2] = std::nanf("");
      const std::uint32_t rgb = 0x00806040u + static_cast<std::uint32_t>(r * 16 + c);
      std::memcpy(&p[3], &rgb, 4);
      std::memcpy(&cloud.data[(static_cast<std::size_t>(r) * width + c) * 16], p, 16);
    }
  }
  return cloud;
}

void pcdSeeds(const fs::path& data) {
  pcl::PCDWriter writer;
  const fs::path tmp = out_root / "pcd-tmp.pcd";
  const Eigen::Vector4f origin = Eigen::Vector4f::Zero();
  const Eigen::Quaternionf orientation = Eigen::Quaternionf::Identity();
  for (const auto& [w, h] : {std::pair{4, 3}, std::pair{16, 12}}) {
    const pcl::PCLPointCloud2 cloud = smallCloud(w, h);
    const std::string size = std::to_string(w) + "x" + std::to_string(h);
    writer.writeASCII(tmp.string(), cloud, origin, orientation, 6);
    seed("pcd", "ascii-" + size + ".pcd", slurp(tmp));
    writer.writeBinary(tmp.string(), cloud, origin, orientation);
    seed("pcd", "binary-" + size + ".pcd", slurp(tmp));
    writer.writeBinaryCompressed(tmp.string(), cloud, origin, orientation);
    seed("pcd", "compressed-" + size + ".pcd", slurp(tmp));
  }
  fs::remove(tmp);
  // The real clouds are megabytes: their headers (and the start of the body) as seeds.
  for (const fs::path& folder :
       {data / "pcl-organized", data / "pcl-organized/grabber_sequences/pcd",
        data / "pcl-mosd-labeled/test"}) {
    for (const fs::path& f : filesIn(folder, ".pcd", 3)) {
      seed("pcd", "head-" + f.filename().string(), slurp(f, 4096));
    }
  }
}

SegmentFeatureVector panel(float length, float width, float y) {
  return test::panelSfv(length, width, {0.1f, y, 2.0f}, 20, 60, 180);
}

void objectSeeds() {
  // SFV streams: one empty frame, and two frames of panels.
  std::ostringstream one, two;
  writeSfvFrame(one, 0, 0.0, {});
  seed("sfv_stream", "empty-frame.sfv", one.str());
  const std::vector<SegmentFeatureVector> panels = {panel(2.0f, 0.9f, 0.0f),
                                                    panel(0.5f, 0.3f, 0.32f)};
  writeSfvFrame(two, 3, 0.1, panels);
  writeSfvFrame(two, 4, 0.133, std::span(panels).first(1));
  seed("sfv_stream", "two-frames.sfv", two.str());

  // A template store of one single-segment and one three-segment template.
  TemplateStore store;
  ObjectTemplate door(1), cabinet(3);
  for (float d : {0.0f, 0.02f}) {
    const SegmentFeatureVector s[] = {panel(2.0f + d, 0.9f, 0.0f)};
    door.addSample(s);
    const SegmentFeatureVector c[] = {panel(0.5f, 0.3f, 0.0f), panel(0.5f + d, 0.3f, 0.32f),
                                      panel(0.5f, 0.3f + d, 0.64f)};
    cabinet.addSample(c);
  }
  door.source = "seed";
  store.category("door").templates.push_back(door);
  store.category("file_cabinet").templates.push_back(cabinet);
  const fs::path dir = out_root / "template_store";
  fs::create_directories(dir);
  saveTemplateStore(store, (dir / "two-categories.json").string());
  seed("template_store", "empty.json",
       R"({"format": "segcat-templates", "version": 1, "categories": []})");

#if SEGCAT_FUZZ_PIPELINE
  // Configs: every key with its default (what `segcat config` prints), and a sparse one.
  seed("config", "defaults.json", configToJson(Config{}).dump(2));
  seed(
      "config", "sparse.json",
      R"({"segmenter": {"k": 0.5}, "tracker": {"history": 10}, "object_map": {"merge_radius": 0.3}})");
#endif

  // frames.jsonl as `segcat detect` writes it: a posed frame with detections, one without a pose.
  seed(
      "frames_jsonl", "detect.jsonl",
      R"({"frame":0,"name":"0000","timestamp":0.0,"pose":{"t":[0.1,0.2,1.5],"q":[0,0,0,1]},"detections":[{"category":"door","instance":1,"score":0.9,"world":[1.0,0.5,3.0]},{"category":"file_cabinet","instance":2,"score":0.7}]})"
      "\n"
      R"({"frame":1,"name":"0001","timestamp":0.033,"detections":[]})"
      "\n"
      R"({"frame":2,"name":"0002","timestamp":0.066,"pose":{"t":[0.2,0.2,1.5],"q":[0,0.1,0,0.995]},"detections":[{"category":"door","instance":1,"score":0.8,"world":[1.1,0.5,3.0]}]})"
      "\n");
}

void textSeeds(const fs::path& data) {
  const fs::path cabinet = data / "tum-fr3-cabinet-cubeslam";
  const fs::path kitchen = data / "7scenes-redkitchen-tsdf";
  const std::string truth = slurp(cabinet / "truth_cam_poses.txt");
  const std::string popped = slurp(cabinet / "pop_cam_poses_saved.txt");
  const std::string kitchen_k = slurp(kitchen / "camera-intrinsics.txt");
  const std::vector<fs::path> pose_files = filesIn(kitchen, ".pose.txt", 4);
  const std::string nul(1, '\0');

  seed("trajectory", "truth_cam_poses.txt", truth);
  seed("trajectory", "pop_cam_poses_saved.txt", popped);
  for (const fs::path& f : pose_files) {
    seed("trajectory", f.filename().string(), slurp(f));
    seed("seven_scenes", f.filename().string(), slurp(f) + nul + kitchen_k);
  }
  seed("seven_scenes", "lost-tracking.txt",
       "inf inf inf inf\ninf inf inf inf\ninf inf inf inf\n0 0 0 1\n");

  // The TUM layout byte, then the files (see tum_fuzzer.cpp). The timestamps are the cabinet's.
  const std::string t0 = "1341841278.8427", t1 = "1341841279.5107";
  seed("tum", "associations.txt",
       std::string(1, '\0') + "# rgb depth\n" + t0 + " rgb/1.png " + t0 + " depth/1.png\n" + t1 +
           " rgb/2.png " + t1 + " depth/2.png\n" + nul + truth);
  seed("tum", "swapped-associations.txt",
       std::string(1, '\0') + t0 + " depth/1.png " + t0 + " rgb/1.png\n" + nul + truth);
  seed("tum", "rgb-depth-lists.txt",
       std::string(1, '\1') + "# timestamp filename\n" + t0 + " rgb/1.png\n" + nul +
           "# timestamp filename\n1341841278.8500 depth/1.png\n" + nul + truth);

  seed("pattern", "numbered.txt", "%04d_rgb.png" + nul + "%04d_depth.png" + nul + truth);
  seed("pattern", "glob.txt", "*_rgb.png" + nul + "*_depth.png");
  seed("pattern", "single.txt", "0001_rgb.png" + nul + "0001_depth.png");
  seed("pattern", "subfolder.txt", "sub/%d.png" + nul + "sub/%%%d.png");

  // The intrinsics target's first byte: 0 = text, 1 = JSON.
  seed("intrinsics", "camera-intrinsics.txt", std::string(1, '\0') + kitchen_k);
  seed("intrinsics", "synth-intrinsics.txt",
       std::string(1, '\0') + "525 525 319.5 239.5 640 480\n");
  seed("intrinsics", "camera_primesense.json",
       std::string(1, '\1') + slurp(data / "open3d-rgbd-formats/camera_primesense.json"));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: make_seeds DATA OUT\n";
    return 2;
  }
  const fs::path data = argv[1];
  out_root = argv[2];
  if (!fs::is_directory(data)) {
    std::cerr << "make_seeds: " << data << " is not a folder (the shared data)\n";
    return 1;
  }
  fs::create_directories(out_root);
  pcdSeeds(data);
  objectSeeds();
  textSeeds(data);
  return 0;
}
