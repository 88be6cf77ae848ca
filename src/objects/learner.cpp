// Supervised learning from video (thesis 5.3.1): selection, following by track ID, sampling.
#include "segcat/core.hpp"
#include "segcat/objects.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace segcat {

namespace json_detail {
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(LearnerParams, select_min_fraction,
                                                max_warmup_frames, reassociate,
                                                reassociate_min_score, reassociate_max_motion,
                                                max_samples, max_missing_frames,
                                                max_missing_seconds, drop_lost_in_warmup)
}  // namespace json_detail

void to_json(nlohmann::json& j, const LearnerParams& p) {
  json_detail::to_json(j, p);
}
void from_json(const nlohmann::json& j, LearnerParams& p) {
  json_detail::from_json(j, p);
}

namespace {

std::string sizeText(const cv::Mat& m) {
  return std::to_string(m.cols) + "x" + std::to_string(m.rows);
}

// Labels whose share of pixels inside `inside` (CV_8U, non-zero = inside) exceeds min_fraction.
std::vector<int> labelsMostlyInside(const Segmentation& seg, const cv::Mat& inside,
                                    double min_fraction) {
  std::vector<int> counts(seg.segments.size() + 1, 0);
  for (int y = 0; y < seg.labels.rows; ++y) {
    const int* l = seg.labels.ptr<int>(y);
    const std::uint8_t* m = inside.ptr<std::uint8_t>(y);
    for (int x = 0; x < seg.labels.cols; ++x) {
      if (m[x] != 0 && l[x] > 0 && l[x] <= seg.count()) ++counts[l[x]];
    }
  }
  std::vector<int> out;
  for (int label = 1; label <= seg.count(); ++label) {
    const int pixels = seg.segments[label - 1].pixels;
    if (pixels > 0 && counts[label] > min_fraction * pixels) out.push_back(label);
  }
  return out;
}

}  // namespace

std::vector<int> selectAtPoints(const Segmentation& seg, std::span<const cv::Point> points,
                                const std::string& source) {
  std::vector<int> out;
  for (const cv::Point& p : points) {
    std::ostringstream where_text;
    where_text << '(' << p.x << ", " << p.y << ')';
    const std::string where = where_text.str();
    if (p.x < 0 || p.y < 0 || p.x >= seg.labels.cols || p.y >= seg.labels.rows) {
      throw Error(source,
                  "selected pixel " + where + " is outside the " + sizeText(seg.labels) + " image");
    }
    const int label = seg.labels.at<int>(p.y, p.x);
    if (label <= 0) {
      throw Error(source, "selected pixel " + where + " has no depth reading (no segment there)");
    }
    out.push_back(label);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<int> selectInBox(const Segmentation& seg, const cv::Rect& box, double min_fraction,
                             const std::string& source) {
  const cv::Rect image(0, 0, seg.labels.cols, seg.labels.rows);
  const cv::Rect clipped = box & image;
  std::ostringstream what_text;
  what_text << "selection box " << box.x << ',' << box.y << ',' << box.width << ',' << box.height;
  const std::string what = what_text.str();
  if (box.width <= 0 || box.height <= 0) throw Error(source, what + " is empty");
  if (clipped.area() == 0) {
    throw Error(source, what + " lies outside the " + sizeText(seg.labels) + " image");
  }
  cv::Mat inside = cv::Mat::zeros(seg.labels.size(), CV_8U);
  inside(clipped).setTo(1);
  std::vector<int> out = labelsMostlyInside(seg, inside, min_fraction);
  if (out.empty()) {
    throw Error(source, "no segment has most of its pixels inside the " + what);
  }
  return out;
}

std::vector<int> selectInMask(const Segmentation& seg, const cv::Mat& mask, double min_fraction,
                              const std::string& source) {
  if (mask.empty()) throw Error(source, "the selection mask is empty or unreadable");
  if (mask.size() != seg.labels.size()) {
    throw Error(source,
                "the selection mask is " + sizeText(mask) + ", the frame " + sizeText(seg.labels));
  }
  cv::Mat gray = mask;
  if (gray.channels() > 1) {
    std::vector<cv::Mat> planes;
    cv::split(mask, planes);
    gray = planes[0];
    for (std::size_t i = 1; i < planes.size(); ++i) gray = cv::max(gray, planes[i]);
  }
  cv::Mat inside = gray != 0;
  std::vector<int> out = labelsMostlyInside(seg, inside, min_fraction);
  if (out.empty()) throw Error(source, "no segment has most of its pixels inside the mask");
  return out;
}

TemplateLearner::TemplateLearner(std::span<const MatchCandidate> frame, std::span<const int> labels,
                                 const std::optional<Eigen::Isometry3d>& world_from_camera,
                                 LearnerParams params, TemplateParams sigma,
                                 std::optional<double> timestamp)
    : params_(params), sigma_(sigma) {
  if (labels.empty()) throw Error("", "no segment selected");
  for (int label : labels) {
    const auto it = std::find_if(frame.begin(), frame.end(),
                                 [label](const MatchCandidate& c) { return c.label == label; });
    if (it == frame.end()) {
      throw Error("", "selected label " + std::to_string(label) +
                          " is not a segment of the selection frame");
    }
    if (it->track_id < 0) {
      throw Error("", "selected segment " + std::to_string(label) + " has no track ID");
    }
    if (std::find(track_ids_.begin(), track_ids_.end(), it->track_id) != track_ids_.end()) {
      throw Error("", "segment " + std::to_string(label) + " was selected twice");
    }
    track_ids_.push_back(it->track_id);
    last_sfv_.push_back(it->sfv);
  }
  template_ = ObjectTemplate(static_cast<int>(track_ids_.size()));
  current_labels_.assign(track_ids_.size(), 0);
  sample_.resize(track_ids_.size());
  last_seen_pose_.assign(track_ids_.size(), world_from_camera);
  missing_.assign(track_ids_.size(), 0);
  last_seen_time_.assign(track_ids_.size(), std::nullopt);
  process(frame, world_from_camera, timestamp);
}

TemplateLearner::Status TemplateLearner::addFrame(
    std::span<const MatchCandidate> frame,
    const std::optional<Eigen::Isometry3d>& world_from_camera, std::optional<double> timestamp) {
  if (status_ != Status::kStopped) process(frame, world_from_camera, timestamp);
  return status_;
}

// Whether missing selected segment i is still waited for: up to max_missing_frames frames, and
// beyond that while it was last seen at most max_missing_seconds before this frame.
bool TemplateLearner::stillWaiting(std::size_t i, std::optional<double> timestamp) const {
  if (missing_[i] <= params_.max_missing_frames) return true;
  return times_usable_ && timestamp && last_seen_time_[i] &&
         *timestamp - *last_seen_time_[i] <= params_.max_missing_seconds;
}

void TemplateLearner::stop(std::string reason) {
  status_ = Status::kStopped;
  stop_reason_ = std::move(reason);
}

int TemplateLearner::reassociate(int selected, std::span<const MatchCandidate> frame,
                                 const std::optional<Eigen::Isometry3d>& world_from_camera,
                                 const std::vector<int>& found) const {
  // Where the lost segment should be now: its last centroid, moved by the camera motion since it
  // was seen when both frames have poses.
  Eigen::Vector3d predicted = last_sfv_[selected].centroid.cast<double>();
  const std::optional<Eigen::Isometry3d>& seen_from = last_seen_pose_[selected];
  if (seen_from && world_from_camera) {
    predicted = world_from_camera->inverse() * (*seen_from * predicted);
  }
  // Compare against the last observation and against the statistics gathered so far.
  ObjectTemplate last(static_cast<int>(last_sfv_.size()));
  last.addSample(last_sfv_);
  int best = -1;
  double best_score = params_.reassociate_min_score;
  for (int j = 0; j < static_cast<int>(frame.size()); ++j) {
    const MatchCandidate& c = frame[j];
    if (std::find(found.begin(), found.end(), j) != found.end()) continue;
    if (std::find(track_ids_.begin(), track_ids_.end(), c.track_id) != track_ids_.end()) continue;
    if ((c.sfv.centroid.cast<double>() - predicted).norm() > params_.reassociate_max_motion) {
      continue;
    }
    double score = segmentMatchScore(last.segments[selected], c.sfv, sigma_);
    if (template_.samples() > 0) {
      score = std::max(score, segmentMatchScore(template_.segments[selected], c.sfv, sigma_));
    }
    for (int k = 0; k < static_cast<int>(found.size()) && score > best_score; ++k) {
      if (k == selected || found[k] < 0) continue;
      const SegmentFeatureVector& other = frame[found[k]].sfv;
      double edge = edgeMatchScore(last.edge(selected, k), c.sfv, other, sigma_);
      if (template_.samples() > 0) {
        edge = std::max(edge, edgeMatchScore(template_.edge(selected, k), c.sfv, other, sigma_));
      }
      score *= edge;
    }
    if (score > best_score) {
      best_score = score;
      best = j;
    }
  }
  return best;
}

// Forgets selected segment i (no sample holds it yet: the template restarts with one ST fewer).
void TemplateLearner::dropSelected(std::size_t i) {
  const auto at = static_cast<std::ptrdiff_t>(i);
  track_ids_.erase(track_ids_.begin() + at);
  current_labels_.erase(current_labels_.begin() + at);
  last_sfv_.erase(last_sfv_.begin() + at);
  last_seen_pose_.erase(last_seen_pose_.begin() + at);
  last_seen_time_.erase(last_seen_time_.begin() + at);
  missing_.erase(missing_.begin() + at);
  sample_.erase(sample_.begin() + at);
  template_ = ObjectTemplate(static_cast<int>(track_ids_.size()));
  ++dropped_;
}

void TemplateLearner::process(std::span<const MatchCandidate> frame,
                              const std::optional<Eigen::Isometry3d>& world_from_camera,
                              std::optional<double> timestamp) {
  ++frames_;
  if (timestamp && !std::isfinite(*timestamp)) timestamp.reset();
  if (timestamp && previous_time_ && *timestamp <= *previous_time_) times_usable_ = false;
  if (timestamp) previous_time_ = timestamp;
  std::vector<int> found(track_ids_.size(), -1);
  for (int j = 0; j < static_cast<int>(frame.size()); ++j) {
    for (std::size_t i = 0; i < track_ids_.size(); ++i) {
      if (frame[j].track_id == track_ids_[i]) found[i] = j;
    }
  }
  bool usable = true;
  for (int i = 0; i < static_cast<int>(track_ids_.size());) {
    if (found[i] < 0 && params_.reassociate) {
      found[i] = reassociate(i, frame, world_from_camera, found);
      if (found[i] >= 0) {
        track_ids_[i] = frame[found[i]].track_id;
        ++reassociations_;
      }
    }
    if (found[i] < 0 && params_.drop_lost_in_warmup && template_.samples() == 0 &&
        track_ids_.size() > 1) {
      dropSelected(static_cast<std::size_t>(i));
      found.erase(found.begin() + i);
      continue;
    }
    if (found[i] < 0) {
      current_labels_[i] = 0;
      usable = false;
      ++missing_[i];
      if (!stillWaiting(static_cast<std::size_t>(i), timestamp)) {
        std::fill(current_labels_.begin(), current_labels_.end(), 0);
        stop("selected segment " + std::to_string(i) + " (track ID " +
             std::to_string(track_ids_[i]) + ") was lost after " +
             std::to_string(frames_ - missing_[i]) + " frame(s)" +
             (missing_[i] > 1 ? " (missing " + std::to_string(missing_[i]) + " frames in a row)"
                              : std::string()));
        return;
      }
      ++i;
      continue;
    }
    const MatchCandidate& c = frame[found[i]];
    missing_[i] = 0;
    current_labels_[i] = c.label;
    last_sfv_[i] = c.sfv;
    last_seen_pose_[i] = world_from_camera;
    last_seen_time_[i] = timestamp;
    sample_[i] = c.sfv;
    usable = usable && c.consistent && !c.touches_border;
    ++i;
  }
  if (usable) {
    template_.addSample(sample_);
    status_ = Status::kSampling;
    if (params_.max_samples > 0 && template_.samples() >= params_.max_samples) {
      stop("reached " + std::to_string(params_.max_samples) + " samples");
    }
  } else if (status_ == Status::kWarmingUp && frames_ > params_.max_warmup_frames) {
    stop("the selected segments were not all consistent and away from the border within " +
         std::to_string(params_.max_warmup_frames) + " frames");
  }
}

}  // namespace segcat
