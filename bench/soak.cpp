// Soak benchmark (issue 13, docs/reliability.md "Soak"): a recording played in a loop through
// everything `segcat detect` does per frame — read and decode, Pipeline::process with templates,
// the overlay, PNG encoding of labels/objects/overlay, the frames.jsonl record and the per-stage
// times — for many frames, with the resident set size sampled as it goes. The PNGs and records are
// encoded in full and then dropped (written to /dev/null), so a run of 10⁵ frames needs no disk.
// Memory is flat when the largest RSS after the warm-up stays within --limit-mb of the RSS at the
// end of the warm-up. Usage:
//   soak --input PATH [--templates STORE] [--frames N] [--warmup N] [--sample N] [--limit-mb M]
//        [reader flags as for segcat: --color --depth --depth-scale --intrinsics --poses]
#include "segcat/config.hpp"
#include "segcat/io.hpp"
#include "segcat/motion.hpp"
#include "segcat/objects.hpp"
#include "segcat/output.hpp"
#include "segcat/pipeline.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

namespace {

// Resident and peak resident set size of this process, MB (/proc/self/status VmRSS, VmHWM).
struct Rss {
  double now_mb = 0.0;
  double peak_mb = 0.0;
};

Rss readRss() {
  std::ifstream status("/proc/self/status");
  std::string key;
  Rss r;
  while (status >> key) {
    double kb = 0.0;
    if (key == "VmRSS:" && status >> kb) r.now_mb = kb / 1024.0;
    if (key == "VmHWM:" && status >> kb) r.peak_mb = kb / 1024.0;
  }
  return r;
}

struct SoakOptions {
  std::string input;
  std::string templates;
  long frames = 100000;   // frames through the pipeline, the recording looped as often as needed
  long warmup = 2000;     // frames before the reference RSS is taken (caches, pools, reservoirs)
  long sample = 1000;     // frames between two RSS samples
  double limit_mb = 2.0;  // flat: max RSS after the warm-up − RSS at the warm-up ≤ this
  segcat::SourceOptions source;
};

SoakOptions parse(int argc, char** argv) {
  SoakOptions o;
  auto value = [&](int& i) -> std::string {
    if (i + 1 >= argc) throw segcat::Error(argv[i], "needs a value");
    return argv[++i];
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--input")
      o.input = value(i);
    else if (a == "--templates")
      o.templates = value(i);
    else if (a == "--frames")
      o.frames = std::stol(value(i));
    else if (a == "--warmup")
      o.warmup = std::stol(value(i));
    else if (a == "--sample")
      o.sample = std::stol(value(i));
    else if (a == "--limit-mb")
      o.limit_mb = std::stod(value(i));
    else if (a == "--color")
      o.source.color_pattern = value(i);
    else if (a == "--depth")
      o.source.depth_pattern = value(i);
    else if (a == "--poses")
      o.source.poses_file = value(i);
    else if (a == "--depth-scale")
      o.source.depth_scale = std::stod(value(i));
    else
      throw segcat::Error(a, "unknown option (see the usage at the top of bench/soak.cpp)");
  }
  if (o.input.empty()) throw segcat::Error("soak", "--input PATH is required");
  if (o.frames < 1 || o.warmup < 0 || o.warmup >= o.frames || o.sample < 1) {
    throw segcat::Error("soak", "need frames ≥ 1, 0 ≤ warmup < frames, sample ≥ 1");
  }
  return o;
}

int run(const SoakOptions& o) {
  using Clock = std::chrono::steady_clock;
  segcat::Pipeline pipeline{segcat::Config{}};
  if (!o.templates.empty()) pipeline.setTemplates(segcat::loadTemplateStore(o.templates));
  auto source = segcat::openSource(o.input, o.source);
  std::ofstream sink("/dev/null");
  segcat::RgbdFrame frame;
  segcat::StageTimes times;
  cv::Mat overlay, labels16;
  std::vector<uchar> png;
  const std::vector<int> png_params = {cv::IMWRITE_PNG_COMPRESSION, 1};  // as OutputFolder
  long loops = 0, detections = 0;
  double warm_mb = 0.0, max_after_mb = 0.0;
  const auto start = Clock::now();
  auto last = start;
  std::printf("%10s %8s %10s %10s %8s\n", "frames", "loops", "rss_mb", "peak_mb", "fps");
  for (long f = 1; f <= o.frames; ++f) {
    if (!source->next(frame)) {
      ++loops;
      pipeline.reset();  // a new pass is a new sequence, as a second `detect` run would be
      source = segcat::openSource(o.input, o.source);
      if (!source->next(frame)) throw segcat::Error(o.input, "no frames");
    }
    const segcat::PipelineResult& r = pipeline.process(frame);
    r.segmentation.labels.convertTo(labels16, CV_16U);
    cv::imencode(".png", labels16, png, png_params);
    sink.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
    cv::imencode(".png", r.objects, png, png_params);
    sink.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
    segcat::drawDetectionOverlay(frame.color, r, overlay);
    cv::imencode(".png", overlay, png, png_params);
    sink.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
    const nlohmann::json timing = segcat::timingToJson(r.timing_ms, true);
    const nlohmann::json record = {{"frame", f},
                                   {"name", frame.name},
                                   {"timestamp", frame.timestamp},
                                   {"segments", segcat::segmentsToJson(r)},
                                   {"detections", segcat::detectionsToJson(r)},
                                   {"motion", segcat::motionToJson(r.motion)},
                                   {"timing_ms", timing}};
    sink << record.dump() << '\n';
    times.add(timing);
    detections += static_cast<long>(r.detections.size());
    if (f % o.sample == 0 || f == o.warmup || f == o.frames) {
      const Rss rss = readRss();
      if (f == o.warmup) warm_mb = rss.now_mb;
      if (f > o.warmup) max_after_mb = std::max(max_after_mb, rss.now_mb);
      const auto now = Clock::now();
      const double seconds = std::chrono::duration<double>(now - last).count();
      const long since = f % o.sample == 0 ? o.sample : f % o.sample;
      std::printf("%10ld %8ld %10.2f %10.2f %8.1f\n", f, loops, rss.now_mb, rss.peak_mb,
                  seconds > 0 ? since / seconds : 0.0);
      std::fflush(stdout);
      last = now;
    }
  }
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();
  const Rss end = readRss();
  const double growth = max_after_mb - warm_mb;
  const nlohmann::json summary = {
      {"input", o.input},
      {"frames", o.frames},
      {"loops", loops},
      {"warmup_frames", o.warmup},
      {"rss_at_warmup_mb", warm_mb},
      {"max_rss_after_warmup_mb", max_after_mb},
      {"growth_mb", growth},
      {"peak_rss_mb", end.peak_mb},
      {"limit_mb", o.limit_mb},
      {"flat", growth <= o.limit_mb},
      {"detections_per_frame", static_cast<double>(detections) / static_cast<double>(o.frames)},
      {"frames_per_second", static_cast<double>(o.frames) / wall},
      {"timing_ms", times.summary()}};
  std::cout << summary.dump(2) << '\n';
  return growth <= o.limit_mb ? 0 : 3;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(parse(argc, argv));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "soak: %s\n", e.what());
    return 1;
  }
}
