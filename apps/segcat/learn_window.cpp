// The interactive selection window of `segcat learn` (docs/objects.md, "Learning").
#include "learn_window.hpp"

#include "segcat/core.hpp"
#include "segcat/output.hpp"
#include "segcat/pipeline.hpp"

#include <opencv2/imgproc.hpp>
#include "window.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <optional>

namespace segcat::cli {
namespace {

constexpr int kStatusLine = 17;       // px per status line below the image (clicks keep image
                                      // coordinates: the lines are below it, not over it)
constexpr int kStatusLines = 3;       // state, keys, message
constexpr int kFastForward = 10;      // frames skipped by 'f'
constexpr int kSummaryMillis = 2500;  // how long the learned summary stays up (any key closes)

struct MouseClicks {
  std::vector<cv::Point> points;
};

void onMouse(int event, int x, int y, int /*flags*/, void* data) {
  if (event == cv::EVENT_LBUTTONDOWN) static_cast<MouseClicks*>(data)->points.emplace_back(x, y);
}

// One status line, scaled down until it fits the window's width (a long key list is never cut).
void putFitted(cv::Mat& view, const std::string& text, int line, const cv::Scalar& color) {
  const int margin = 4;
  const int available = view.cols - 2 * margin;
  double scale = 0.5;
  int baseline = 0;
  for (; scale > 0.25; scale -= 0.025) {
    if (cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline).width <= available) {
      break;
    }
  }
  const int y = view.rows - kStatusLine * (kStatusLines - line) + kStatusLine - 5;
  cv::putText(view, text, {margin, y}, cv::FONT_HERSHEY_SIMPLEX, scale, color, 1, cv::LINE_AA);
}

// What the window shows: the frame with its segments (selecting: in track-ID colours with their
// boundaries, so every segment the user may click is visible; learning: the tracker's overlay with
// inconsistent segments hatched red, since only consistent ones give samples), the highlighted
// labels in yellow with a bright outline, and three status lines below the image.
void drawView(const RgbdFrame& frame, const PipelineResult& r, bool learning,
              const std::vector<int>& highlight, const std::string& state, const std::string& keys,
              const std::string& message, cv::Mat& overlay, cv::Mat& view) {
  if (learning) {
    drawTrackOverlay(frame.color, r, overlay);
  } else {
    const auto& tracked = r.tracked.segments;
    std::vector<std::int64_t> ids(tracked.size() + 1, 0);
    for (std::size_t s = 0; s < tracked.size(); ++s) ids[s + 1] = tracked[s].id;
    drawLabelOverlay(frame.color, r.segmentation.labels, &ids, 0.35, overlay);
  }
  std::vector<std::uint8_t> lit(static_cast<std::size_t>(r.segmentation.count()) + 1, 0);
  for (int l : highlight) {
    if (l > 0 && l <= r.segmentation.count()) lit[l] = 1;
  }
  const cv::Mat& labels = r.segmentation.labels;
  const auto isLit = [&](int y, int x) {
    const int l = labels.at<int>(y, x);
    return l > 0 && l <= r.segmentation.count() && lit[l] != 0;
  };
  for (int y = 0; y < labels.rows; ++y) {
    cv::Vec3b* o = overlay.ptr<cv::Vec3b>(y);
    for (int x = 0; x < labels.cols; ++x) {
      if (!isLit(y, x)) continue;
      const bool edge = x == 0 || y == 0 || x + 1 == labels.cols || y + 1 == labels.rows ||
                        !isLit(y, x - 1) || !isLit(y, x + 1) || !isLit(y - 1, x) ||
                        !isLit(y + 1, x);
      o[x] = edge ? cv::Vec3b(0, 255, 255)
                  : cv::Vec3b(static_cast<std::uint8_t>(o[x][0] / 4),
                              static_cast<std::uint8_t>(o[x][1] / 4 + 190),
                              static_cast<std::uint8_t>(o[x][2] / 4 + 190));
    }
  }
  view.create(overlay.rows + kStatusLine * kStatusLines, overlay.cols, CV_8UC3);
  view.setTo(cv::Scalar(30, 30, 30));
  overlay.copyTo(view(cv::Rect(0, 0, overlay.cols, overlay.rows)));
  putFitted(view, state, 0, cv::Scalar(255, 255, 255));
  putFitted(view, keys, 1, cv::Scalar(160, 160, 160));
  putFitted(view, message, 2, cv::Scalar(180, 220, 255));
}

bool isQuit(int key) {
  return key == 27 || key == 'q' || key == 'Q';
}
bool isEnter(int key) {
  return key == 13 || key == 10;
}

}  // namespace

void saveLearnedTemplate(const TemplateLearner& learner, const std::string& category,
                         int selection_frame, int last_frame, const std::string& reason,
                         const std::string& template_source, const std::string& input,
                         const std::string& store_path, TemplateStore& store) {
  std::printf(
      "%s: %d segment(s) selected on frame %d (%d lost before the first sample and dropped), "
      "%lld samples over frames %d-%d, %d re-association(s); stopped: %s\n",
      category.c_str(), learner.objectTemplate().segmentCount() + learner.dropped(),
      selection_frame, learner.dropped(), static_cast<long long>(learner.samples()),
      selection_frame, last_frame, learner.reassociations(), reason.c_str());
  std::fflush(stdout);  // before the error line, in order on a terminal
  if (learner.samples() == 0) {
    throw Error(input,
                "no sample learned (" + reason + "); store " + store_path + " left unchanged");
  }
  ObjectTemplate learned = learner.objectTemplate();
  learned.source = template_source;
  // Added to the store as it is now, under its lock: a concurrent learn keeps its templates.
  store = updateTemplateStore(store_path, [&](TemplateStore& s) {
    s.category(category).templates.push_back(std::move(learned));
  });
}

std::string learnWindowHelp() {
  return "Interactive selection (no --select*/--from-labels flag; needs a display): the window '" +
         std::string(kLearnWindowName) +
         "' shows the segments of the current frame with their boundaries (while learning,\n"
         "inconsistent segments hatched red: only consistent ones give samples).\n"
         "  left click   select / deselect the segment under the pointer (yellow)\n"
         "  n or space   next frame (the selection follows its track IDs)\n"
         "  f            10 frames forward\n"
         "  c            clear the selection\n"
         "  Enter        start learning: the window follows the selection and counts samples\n"
         "  q or Esc     quit; while learning: stop and save what was learned\n"
         "Learning also ends (and saves) when a selected segment is lost or the input ends; the\n"
         "window then shows what was learned for a moment (any key closes it).";
}

void runInteractiveLearning(const InteractiveLearning& session, const SourceOptions& source_options,
                            const Config& config, TemplateStore& store) {
  const char* display = std::getenv("DISPLAY");
  const char* wayland = std::getenv("WAYLAND_DISPLAY");
  if ((display == nullptr || *display == '\0') && (wayland == nullptr || *wayland == '\0')) {
    throw Error(session.input,
                "no display for the interactive selection (DISPLAY is not set); give "
                "--from-labels, --select, --select-box or --select-mask");
  }
  auto source = openSource(session.input, source_options);
  Pipeline pipeline(config);
  std::vector<MatchCandidate> candidates;
  RgbdFrame frame;
  int f = -1;
  const auto advance = [&]() {
    if (!source->next(frame)) return false;
    ++f;
    pipeline.process(frame);
    matchCandidates(pipeline.result(), candidates);
    return true;
  };
  while (f < session.first_frame) {
    if (!advance()) {
      throw Error(session.input, "frame " + std::to_string(session.first_frame) +
                                     " is beyond the sequence (" + std::to_string(f + 1) +
                                     " frame(s))");
    }
  }

  window::open(kLearnWindowName, cv::WINDOW_AUTOSIZE | cv::WINDOW_GUI_NORMAL);
  MouseClicks clicks;
  window::onMouse(kLearnWindowName, onMouse, &clicks);
  cv::Mat overlay, view;

  // Selection: segments are remembered by track ID, so the selection survives frame steps.
  std::vector<std::int64_t> selected;
  std::string message = "click the object's segments, then press Enter";
  const auto labelsOf = [&](const std::vector<std::int64_t>& ids) {
    std::vector<int> labels;
    for (const MatchCandidate& c : candidates) {
      if (std::find(ids.begin(), ids.end(), c.track_id) != ids.end()) labels.push_back(c.label);
    }
    return labels;
  };
  for (;;) {
    for (const cv::Point& p : clicks.points) {
      try {
        const cv::Point one[] = {p};
        const int label = selectAtPoints(pipeline.result().segmentation, one, session.input)[0];
        const std::int64_t id = candidates[label - 1].track_id;
        const auto it = std::find(selected.begin(), selected.end(), id);
        const bool add = it == selected.end();
        if (add) {
          selected.push_back(id);
        } else {
          selected.erase(it);
        }
        message = std::string(add ? "selected" : "deselected") + " segment " +
                  std::to_string(label) + " (track ID " + std::to_string(id) + ")";
        std::printf("frame %d: %s at %d,%d\n", f, message.c_str(), p.x, p.y);
        std::fflush(stdout);
      } catch (const Error& e) {
        message = e.reason();
      }
    }
    clicks.points.clear();
    drawView(frame, pipeline.result(), false, labelsOf(selected),
             "selecting " + session.category + ": frame " + std::to_string(f) + ", " +
                 std::to_string(selected.size()) + " segment(s) selected",
             "click: select/deselect   n/space: next frame   f: +10 frames   c: clear   "
             "Enter: learn   q/Esc: quit",
             message, overlay, view);
    window::show(kLearnWindowName, view);
    const int key = window::waitKey(30);
    if (key < 0) continue;
    if (isQuit(key)) {
      window::close(kLearnWindowName);
      std::printf("quit before learning; %s left unchanged\n", session.store_path.c_str());
      return;
    }
    if (isEnter(key)) {
      if (!selected.empty()) break;
      message = "nothing selected: click the object's segments first";
    } else if (key == 'n' || key == ' ' || key == 'f') {
      const int steps = key == 'f' ? kFastForward : 1;
      bool more = true;
      for (int i = 0; i < steps && more; ++i) more = advance();
      if (!more) message = "this is the last frame";
      const std::vector<std::int64_t> before = selected;
      std::erase_if(selected, [&](std::int64_t id) {
        return std::none_of(candidates.begin(), candidates.end(),
                            [id](const MatchCandidate& c) { return c.track_id == id; });
      });
      if (selected.size() != before.size()) message = "a selected segment vanished";
    } else if (key == 'c') {
      selected.clear();
      message = "selection cleared";
    }
  }

  // Learning: follow the selection frame by frame until it is lost, the input ends or q.
  TemplateLearner learner(candidates, labelsOf(selected), frame.world_from_camera, config.learner,
                          config.matcher.sigma, frame.timestamp);
  const int selection_frame = f;
  std::string reason;
  for (;;) {
    const bool stopped = learner.status() == TemplateLearner::Status::kStopped;
    if (stopped) reason = learner.stopReason();
    drawView(frame, pipeline.result(), true, learner.currentLabels(),
             "learning " + session.category + ": frame " + std::to_string(f) + ", " +
                 std::to_string(learner.samples()) + " samples",
             "q/Esc: stop and save",
             stopped ? "stopped: " + reason
                     : (learner.status() == TemplateLearner::Status::kWarmingUp
                            ? std::string("waiting for the selection to become consistent")
                            : std::string("sampling")),
             overlay, view);
    window::show(kLearnWindowName, view);
    const int key = window::waitKey(1);
    if (stopped) break;
    if (key >= 0 && isQuit(key)) {
      reason = "ended by the user";
      break;
    }
    if (!advance()) {
      reason = "end of the sequence";
      break;
    }
    learner.addFrame(candidates, frame.world_from_camera, frame.timestamp);
  }
  // What was learned, on the last frame, before the window closes.
  const long long samples = learner.samples();
  drawView(frame, pipeline.result(), true, learner.currentLabels(),
           "learned " + session.category + ": " +
               std::to_string(learner.objectTemplate().segmentCount()) + " segment(s), " +
               std::to_string(samples) + " samples over frames " + std::to_string(selection_frame) +
               "-" + std::to_string(f),
           "any key: close",
           "stopped: " + reason +
               (samples > 0 ? "; saving to " + session.store_path : "; nothing saved"),
           overlay, view);
  window::show(kLearnWindowName, view);
  window::waitKey(kSummaryMillis);
  window::close(kLearnWindowName);
  window::waitKey(1);
  saveLearnedTemplate(learner, session.category, selection_frame, f, reason,
                      session.input + " frames " + std::to_string(selection_frame) + "-" +
                          std::to_string(f) + " (interactive)",
                      session.input, session.store_path, store);
}

}  // namespace segcat::cli
