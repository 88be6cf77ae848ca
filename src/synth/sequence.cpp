// Writing a rendered sequence as a TUM RGB-D folder with ground truth, reading the ground truth
// back, and the in-memory SynthSource.
#include "segcat/json_text.hpp"
#include "segcat/output.hpp"
#include "segcat/synth.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <fstream>
#include <sstream>

namespace segcat::synth {
namespace fs = std::filesystem;

namespace {

std::string frameStem(int frame) {
  char name[32];
  std::snprintf(name, sizeof name, "%06d", frame);
  return name;
}

std::string poseLine(double t, const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.rotation());
  const Eigen::Vector3d p = pose.translation();
  char line[256];
  std::snprintf(line, sizeof line, "%.6f %.7f %.7f %.7f %.9f %.9f %.9f %.9f\n", t, p.x(), p.y(),
                p.z(), q.x(), q.y(), q.z(), q.w());
  return line;
}

}  // namespace

void writeSequence(const Scene& scene, const SynthParams& params, const WriteOptions& options,
                   const fs::path& out_dir, const FrameCallback& progress) {
  if (options.frames <= 0) throw Error("--frames", "must be at least 1");
  // Everything that can fail on bad input fails before the output folder is touched.
  const std::vector<Eigen::Isometry3d> poses =
      makeCameraPath(scene, options.path, options.frames, options.seed, params.path);
  Renderer renderer(scene, params, options.seed);
  OutputFolder out(out_dir, options.overwrite, options.inputs);
  const Intrinsics& k = renderer.intrinsics();
  std::ostringstream rgb_txt, depth_txt, gt_txt;
  rgb_txt << "# color images\n# file: '" << scene.name
          << "' (segcat synth)\n# timestamp filename\n";
  depth_txt << "# depth maps (16-bit PNG, 5000 per metre, 0 = no reading)\n# file: '" << scene.name
            << "' (segcat synth)\n# timestamp filename\n";
  gt_txt << "# ground truth trajectory (world from camera, REP-103 optical frame)\n# file: '"
         << scene.name << "' (segcat synth)\n# timestamp tx ty tz qx qy qz qw\n";
  RgbdFrame frame;
  FrameTruth truth;
  cv::Mat depth16(k.height, k.width, CV_16U);
  for (int i = 0; i < options.frames; ++i) {
    renderer.render(poses[static_cast<std::size_t>(i)], i, frame, truth);
    for (int v = 0; v < k.height; ++v) {
      const float* src = frame.depth.ptr<float>(v);
      auto* dst = depth16.ptr<std::uint16_t>(v);
      for (int u = 0; u < k.width; ++u) {
        const double raw = std::round(static_cast<double>(src[u]) * 5000.0);
        dst[u] = static_cast<std::uint16_t>(std::clamp(raw, 0.0, 65535.0));
      }
    }
    const std::string stem = frameStem(i);
    char ts[32];
    std::snprintf(ts, sizeof ts, "%.6f", frame.timestamp);
    out.writeImage("rgb/" + stem + ".png", frame.color);
    out.writeImage("depth/" + stem + ".png", depth16);
    out.writeImage("instances/" + stem + ".png", truth.instances);
    out.writeImage("categories/" + stem + ".png", truth.categories);
    out.writeImage("parts/" + stem + ".png", truth.parts);
    rgb_txt << ts << " rgb/" << stem << ".png\n";
    depth_txt << ts << " depth/" << stem << ".png\n";
    gt_txt << poseLine(frame.timestamp, poses[static_cast<std::size_t>(i)]);
    if (progress) progress(i, frame, truth);
  }
  out.writeText("rgb.txt", rgb_txt.str());
  out.writeText("depth.txt", depth_txt.str());
  out.writeText("groundtruth.txt", gt_txt.str());
  nlohmann::json scene_json = sceneToJson(scene);
  scene_json["render"] = {{"frames", options.frames},
                          {"seed", options.seed},
                          {"path", pathKindName(options.path)},
                          {"params", params}};
  out.writeText("scene.json", toJsonText(scene_json, 1) + "\n");
  char intr[160];
  std::snprintf(intr, sizeof intr, "%.6f %.6f %.6f %.6f %d %d\n", k.fx, k.fy, k.cx, k.cy, k.width,
                k.height);
  out.writeText("intrinsics.txt", intr);
  out.commit();
}

GroundTruthReader::GroundTruthReader(fs::path folder) : folder_(std::move(folder)) {
  if (!fs::is_directory(folder_)) throw Error(folder_.string(), "not a folder");
  const fs::path scene_file = folder_ / "scene.json";
  if (!fs::exists(scene_file)) {
    throw Error(scene_file.string(), "missing (not a folder written by `segcat synth`?)");
  }
  scene_ = loadSceneJson(scene_file);
  const fs::path gt_file = folder_ / "groundtruth.txt";
  std::istringstream in(readInputFile(gt_file.string(), kMaxTableBytes, "trajectory file"));
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    double t = 0, tx = 0, ty = 0, tz = 0, qx = 0, qy = 0, qz = 0, qw = 0;
    if (!(ss >> t >> tx >> ty >> tz >> qx >> qy >> qz >> qw)) {
      throw Error(gt_file.string(),
                  "line " + std::to_string(line_no) + ": expected 't tx ty tz qx qy qz qw'");
    }
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
    pose.translation() = Eigen::Vector3d(tx, ty, tz);
    poses_.push_back(pose);
    timestamps_.push_back(t);
  }
  if (poses_.empty()) throw Error(gt_file.string(), "no poses");
}

SynthGroundTruth GroundTruthReader::read(std::size_t index) const {
  if (index >= poses_.size()) {
    throw Error(folder_.string(), "frame " + std::to_string(index) +
                                      " out of range (the sequence has " +
                                      std::to_string(poses_.size()) + " frames)");
  }
  const std::string name = frameStem(static_cast<int>(index)) + ".png";
  auto load = [&](const char* sub, int type) {
    const fs::path file = folder_ / sub / name;
    cv::Mat m = readImage(file, cv::IMREAD_UNCHANGED);
    if (m.type() != type) {
      throw Error(file.string(), std::string("expected a ") + (type == CV_8U ? "8" : "16") +
                                     "-bit single-channel PNG");
    }
    return m;
  };
  SynthGroundTruth gt;
  gt.instances = load("instances", CV_16U);
  gt.categories = load("categories", CV_8U);
  gt.parts = load("parts", CV_16U);
  if (gt.categories.size() != gt.instances.size() || gt.parts.size() != gt.instances.size()) {
    throw Error((folder_ / "categories" / name).string(), "mask sizes differ");
  }
  gt.world_from_camera = poses_[index];
  gt.timestamp = timestamps_[index];
  gt.objects = scene_.objects;
  return gt;
}

cv::Vec3b categoryColor(int category) {
  static const std::array<cv::Vec3b, kCategoryCount> kColours = {
      cv::Vec3b(90, 90, 90),   cv::Vec3b(40, 200, 40),  cv::Vec3b(230, 120, 20),
      cv::Vec3b(30, 30, 230),  cv::Vec3b(230, 230, 40), cv::Vec3b(250, 250, 250),
      cv::Vec3b(30, 160, 230), cv::Vec3b(200, 60, 200)};  // BGR
  if (category < 0 || category >= kCategoryCount) return {0, 0, 0};
  return kColours[static_cast<std::size_t>(category)];
}

cv::Mat contactSheetRow(const RgbdFrame& frame, const FrameTruth& truth, int tile_width) {
  const int w = frame.color.cols, h = frame.color.rows;
  const int tw = tile_width, th = std::max(1, h * tile_width / w);
  cv::Mat depth8(h, w, CV_8U), depth_rgb, inst(h, w, CV_8UC3), cat(h, w, CV_8UC3);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const float z = frame.depth.at<float>(v, u);
      depth8.at<std::uint8_t>(v, u) = z > 0 ? static_cast<std::uint8_t>(std::clamp(
                                                  (z - 0.5f) / 4.0f * 254.0f + 1.0f, 1.0f, 255.0f))
                                            : 0;
      inst.at<cv::Vec3b>(v, u) = truth.instances.at<std::uint16_t>(v, u) == 0
                                     ? cv::Vec3b(0, 0, 0)
                                     : idColor(truth.instances.at<std::uint16_t>(v, u));
      cat.at<cv::Vec3b>(v, u) = categoryColor(truth.categories.at<std::uint8_t>(v, u));
    }
  }
  cv::applyColorMap(depth8, depth_rgb, cv::COLORMAP_TURBO);
  depth_rgb.setTo(cv::Scalar(0, 0, 0), depth8 == 0);
  cv::Mat row(th, 4 * tw, CV_8UC3);
  const std::array<const cv::Mat*, 4> tiles = {&frame.color, &depth_rgb, &inst, &cat};
  for (int i = 0; i < 4; ++i) {
    cv::resize(*tiles[static_cast<std::size_t>(i)], row(cv::Rect(i * tw, 0, tw, th)),
               cv::Size(tw, th), 0, 0, i == 0 || i == 1 ? cv::INTER_AREA : cv::INTER_NEAREST);
  }
  return row;
}

SynthGroundTruth loadGroundTruth(const fs::path& folder, std::size_t frame_index) {
  return GroundTruthReader(folder).read(frame_index);
}

SynthSource::SynthSource(Scene scene, std::vector<Eigen::Isometry3d> poses,
                         const SynthParams& params, std::uint32_t seed)
    : scene_(std::move(scene)), poses_(std::move(poses)), renderer_(scene_, params, seed) {}

bool SynthSource::next(RgbdFrame& frame) {
  if (next_ >= poses_.size()) return false;
  renderer_.render(poses_[next_], static_cast<int>(next_), frame, truth_);
  ++next_;
  return true;
}

std::optional<std::size_t> SynthSource::size() const {
  return poses_.size();
}

std::string SynthSource::name() const {
  return "synth:" + scene_.name;
}

}  // namespace segcat::synth
