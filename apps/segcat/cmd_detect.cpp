// `segcat detect INPUT -t STORE -o OUT`: the whole pipeline (segment, SFVs, track, match) on a
// stream, written as the SPEC §7 output folder (labels/, objects/, overlay/, frames.jsonl,
// summary.json); `--view` shows it live, `--map` adds the object map (map.json, map.png).
#include "commands.hpp"
#include "progress.hpp"
#include "segcat/config.hpp"
#include "segcat/frame_images.hpp"
#include "segcat/io.hpp"
#include "segcat/object_map.hpp"
#include "segcat/output.hpp"
#include "segcat/pipeline.hpp"
#include "segcat/result_copy.hpp"
#include "segcat/runner.hpp"

#include <opencv2/imgproc.hpp>
#include "window.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <set>

namespace segcat::cli {
namespace {

struct DetectOptions {
  std::string input;
  std::string store;
  std::string output;
  std::vector<std::string> categories;  // --category: only these (default: every category)
  bool overwrite = false;
  bool no_overlay = false;
  bool view = false;
  bool map = false;
  SourceOptions source;
  VideoOptions video;
  RunOptions run;
};

// The store's categories named by --category (all when none is named). Every failure names the
// store: a store without templates, an unknown category, a chosen category without templates.
TemplateStore chooseCategories(const TemplateStore& store, const std::string& path,
                               const std::vector<std::string>& names) {
  if (store.templateCount() == 0) {
    throw Error(path, "the store has no templates (learn some with `segcat learn`)");
  }
  if (names.empty()) return store;
  TemplateStore chosen;
  for (const std::string& name : names) {
    const Category* c = store.find(name);
    if (c == nullptr) {
      std::string have;
      for (const auto& k : store.categories) have += (have.empty() ? "" : ", ") + k.name;
      throw Error(path, "no category '" + name + "' (the store has: " + have + ")");
    }
    if (c->templates.empty()) throw Error(path, "category '" + name + "' has no templates");
    if (chosen.find(name) == nullptr) chosen.categories.push_back(*c);
  }
  return chosen;
}

nlohmann::json poseJson(const Eigen::Isometry3d& pose) {
  const Eigen::Vector3d t = pose.translation();
  const Eigen::Quaterniond q(pose.rotation());
  return {{"t", {t.x(), t.y(), t.z()}}, {"q", {q.x(), q.y(), q.z(), q.w()}}};
}

// Whether a local X display (":N" or ":N.S") accepts connections on its socket. OpenCV's Qt backend
// aborts the process when it cannot connect, so this is checked first; other forms (host:N) are
// left to the backend.
bool localDisplayReachable(const std::string& display) {
  if (display.empty() || display[0] != ':') return true;
  const std::string number = display.substr(1, display.find('.') - 1);
  const std::string path = "/tmp/.X11-unix/X" + number;
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  if (fd < 0) return true;
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::snprintf(address.sun_path, sizeof address.sun_path, "%s", path.c_str());
  const bool ok = ::connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) == 0;
  ::close(fd);
  return ok;
}

// The live window: image | segments / consistency | objects, with the frame rate.
class LiveView {
 public:
  LiveView() {
    const char* display = std::getenv("DISPLAY");
    if (display == nullptr || *display == '\0') {
      throw Error("--view", "no display (DISPLAY is not set); run without --view or under X");
    }
    if (!localDisplayReachable(display)) {
      throw Error("--view", std::string("cannot connect to display ") + display);
    }
    window::open(kWindow, cv::WINDOW_AUTOSIZE);
  }
  ~LiveView() { window::close(kWindow); }
  LiveView(const LiveView&) = delete;
  LiveView& operator=(const LiveView&) = delete;

  // Shows one frame; false when the user asked to stop (q, Esc, or the window was closed).
  bool show(const RgbdFrame& frame, const PipelineResult& r, const cv::Mat& objects_overlay) {
    const auto now = std::chrono::steady_clock::now();
    if (shown_ > 0) {
      const double dt = std::chrono::duration<double>(now - last_).count();
      fps_ = fps_ == 0.0 ? 1.0 / dt : 0.9 * fps_ + 0.1 / dt;  // smoothed over ~10 frames
    }
    last_ = now;
    ++shown_;
    drawLabelOverlay(frame.color, r.segmentation.labels, nullptr, 0.6, segments_);
    drawTrackOverlay(frame.color, r, consistency_);
    const int w = frame.color.cols, h = frame.color.rows;
    canvas_.create(2 * h, 2 * w, CV_8UC3);
    frame.color.copyTo(canvas_(cv::Rect(0, 0, w, h)));
    segments_.copyTo(canvas_(cv::Rect(w, 0, w, h)));
    consistency_.copyTo(canvas_(cv::Rect(0, h, w, h)));
    objects_overlay.copyTo(canvas_(cv::Rect(w, h, w, h)));
    const double scale = std::max(0.4, w / 900.0);
    const char* titles[4] = {"image", "segments", "consistency", "objects"};
    for (int i = 0; i < 4; ++i) {
      caption(titles[i], cv::Point((i % 2) * w + 6, (i / 2) * h + 18), scale);
    }
    char text[96];
    std::snprintf(text, sizeof text, "frame %d  %.1f fps  %zu detections", frame.index, fps_,
                  r.detections.size());
    caption(text, cv::Point(6, 2 * h - 8), scale);
    window::show(kWindow, canvas_);
    const int key = window::waitKey(1);
    if (key == 'q' || key == 27) return false;
    return window::visible(kWindow);
  }

 private:
  void caption(const std::string& text, cv::Point at, double scale) {
    cv::putText(canvas_, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 3,
                cv::LINE_AA);
    cv::putText(canvas_, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(255, 255, 255), 1,
                cv::LINE_AA);
  }
  static constexpr const char* kWindow = "segcat detect";
  cv::Mat segments_, consistency_, canvas_;
  std::chrono::steady_clock::time_point last_;
  double fps_ = 0.0;
  int shown_ = 0;
};

// One frame's buffers in the stream runner: the frame, the pipeline's result copied out of the
// Pipeline, and what the writer side makes of it.
struct DetectSlot {
  RgbdFrame frame;
  PipelineResult result;
  std::vector<Detection> detections;  // result.detections points here
  cv::Mat overlay, scratch16;
  nlohmann::json record;  // frames.jsonl line, without the real-time latency
  int index = 0;          // output frame number
};

void runDetect(const DetectOptions& o, const GlobalOptions& global) {
  const Config config = loadCommandConfig(global);
  const TemplateStore store = chooseCategories(loadTemplateStore(o.store), o.store, o.categories);
  auto source = openSource(o.input, o.source);
  std::unique_ptr<LiveView> view;
  if (o.view) view = std::make_unique<LiveView>();
  const std::vector<std::string> inputs = inputPaths(o.input, o.source, global, {o.store});
  OutputFolder folder(o.output, o.overwrite, inputs);
  std::unique_ptr<VideoOutput> video;
  if (!o.video.file.empty()) {
    video = std::make_unique<VideoOutput>(o.video.file, o.video.fps, o.overwrite, inputs, &folder);
  }
  Pipeline pipeline(config);
  pipeline.setTemplates(store);
  ObjectMap map(config.object_map);
  std::vector<MapSighting> sightings;

  ProgressBar bar("detect", source->size(), global.quiet);
  StageTimes times;
  int frames = 0, frames_with_pose = 0, processed = 0;
  std::map<std::string, int> detections, frames_with;
  MotionTally motion;
  for (const Category& c : store.categories) detections[c.name] = frames_with[c.name] = 0;

  const RunnerParams run_params = runnerParams(o.run, *source);
  FrameRunner runner(run_params);
  std::vector<DetectSlot> slots(static_cast<std::size_t>(runner.slots()));
  const FrameImageWriter images(folder);
  const bool draw = !o.no_overlay || view || video;
  RealtimeReport realtime;
  RunnerStages stages;
  addReadStages(stages, *source, slots);
  // With two or more threads the segmenter's first half of a frame overlaps the previous frame.
  if (run_params.threads > 1) stages.prepare = [&](int s) { pipeline.prepare(slots[s].frame); };
  stages.process = [&](int s) {
    DetectSlot& slot = slots[s];
    copyPipelineResult(pipeline.process(slot.frame), slot.result, slot.detections);
    slot.index = processed++;
  };
  stages.encode = [&](int s) {
    DetectSlot& slot = slots[s];
    const PipelineResult& r = slot.result;
    images.writeLabels(slot.index, r.segmentation.labels, slot.scratch16);
    images.writeObjects(slot.index, r.objects, slot.scratch16);
    if (draw) drawDetectionOverlay(slot.frame.color, r, slot.overlay);
    if (!o.no_overlay) images.writeOverlay(slot.index, slot.overlay);
    nlohmann::json record = {
        {"frame", slot.index}, {"name", slot.frame.name}, {"timestamp", slot.frame.timestamp}};
    if (slot.frame.world_from_camera) record["pose"] = poseJson(*slot.frame.world_from_camera);
    record["segments"] = segmentsToJson(r);
    record["detections"] = detectionsToJson(r);
    record["motion"] = motionToJson(r.motion);
    record["timing_ms"] = timingToJson(r.timing_ms, true);
    slot.record = std::move(record);
  };
  stages.finish = [&](int s, const FrameTimes& t) {
    DetectSlot& slot = slots[s];
    const PipelineResult& r = slot.result;
    if (run_params.realtime) {
      slot.record["index"] = slot.frame.index;
      slot.record["latency_ms"] = realtime.add(t);
    }
    folder.appendFrame(slot.record);
    if (video) video->add(slot.overlay, slot.frame.timestamp);
    if (slot.frame.world_from_camera) ++frames_with_pose;
    motion.add(r.motion);
    times.add(slot.record["timing_ms"]);
    std::set<std::string> seen;
    sightings.clear();
    for (const Detection& d : r.detections) {
      ++detections[d.category];
      seen.insert(d.category);
      if (d.world && !d.partial) sightings.push_back({frames, d.category, *d.world, d.score});
    }
    for (const std::string& c : seen) ++frames_with[c];
    if (slot.frame.world_from_camera)
      map.addFrame(frames, *slot.frame.world_from_camera, sightings);
    ++frames;
    bar.tick();
    return !(view && !view->show(slot.frame, r, slot.overlay));
  };
  const RunnerStats run_stats = runner.run(stages);
  bar.finish();
  if (frames == 0) throw Error(o.input, "no frames to detect in");
  if (o.map) {
    if (frames_with_pose == 0) {
      throw Error(o.input, "--map needs camera poses and no frame has one");
    }
    folder.writeText("map.json", toJsonText(map.toJson(), 2) + "\n");
    folder.writeImage("map.png", map.drawTopDown());
  }
  nlohmann::json categories = nlohmann::json::array();
  for (const Category& c : store.categories) {
    categories.push_back({{"name", c.name}, {"templates", c.templates.size()}});
  }
  nlohmann::json summary = {{"command", "detect"},
                            {"input", source->name()},
                            {"format", source->format()},
                            {"store", o.store},
                            {"categories", categories},
                            {"frames", frames},
                            {"frames_with_pose", frames_with_pose},
                            {"timing_ms", times.summary()},
                            {"detections", detections},
                            {"frames_with_detection", frames_with},
                            {"motion", motion.json(config.motion)},
                            {"config", configToJson(config)},
                            {"run", runJson(run_params)}};
  if (run_params.realtime) summary["realtime"] = realtime.json(run_stats);
  if (o.map) summary["map"] = {{"objects", map.mappedObjectCount()}};
  if (video) {
    video->finish();
    summary["video"] = videoJson(*video);
  }
  folder.writeSummary(summary);
  folder.commit();
  if (video) video->commit();
  if (run_params.realtime) realtime.print("detect", run_stats);
}

}  // namespace

void addDetectCommand(CLI::App& app, GlobalOptions& global) {
  auto* cmd = app.add_subcommand(
      "detect", "recognise the store's object categories in a stream: masks, overlays, JSON");
  auto o = std::make_shared<DetectOptions>();
  cmd->add_option("INPUT", o->input, "recording: TUM/7-Scenes folder, PCD, pattern, openni2://")
      ->required();
  cmd->add_option("-t,--templates", o->store, "template store (segcat learn writes it)")
      ->required();
  cmd->add_option("-o,--output", o->output, "output folder")->required();
  cmd->add_option("--category", o->categories,
                  "detect only this category of the store (repeatable; default: all)");
  cmd->add_flag("--view", o->view, "show a live window: image, segments, consistency, objects");
  cmd->add_flag("--map", o->map, "also fuse detections into map.json and map.png (needs poses)");
  cmd->add_flag("--overwrite", o->overwrite, "replace an existing output folder");
  cmd->add_flag("--no-overlay", o->no_overlay, "do not write overlay/ images");
  addVideoOptions(*cmd, o->video);
  addRunOptions(*cmd, o->run);
  cmd->add_option("--config", global.config_file, "load parameters from this JSON file");
  addMotionOption(*cmd, global);
  cmd->add_flag("--quiet", global.quiet, "no progress bar");
  addSourceOptions(*cmd, o->source);
  cmd->callback([o, &global] { runDetect(*o, global); });
}

}  // namespace segcat::cli
