#include "segcat/config.hpp"

#include "segcat/core.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace segcat {
namespace {

// Rejects keys that the defaults do not have (a typo must not be silently ignored) and values whose
// JSON type differs from the default's.
void checkKeys(const nlohmann::json& given, const nlohmann::json& defaults, const std::string& path,
               const std::string& source) {
  if (!given.is_object()) {
    throw Error(source, (path.empty() ? std::string("the config") : "'" + path + "'") +
                            " must be a JSON object");
  }
  for (const auto& [key, value] : given.items()) {
    const std::string where = path.empty() ? key : path + "." + key;
    if (!defaults.contains(key)) {
      throw Error(source, "unknown parameter '" + where + "' (see `segcat config`)");
    }
    const auto& def = defaults.at(key);
    // null removes a category's σ (RFC 7386 merge patch), or with the whole map every one of them:
    // those categories then match with matcher.sigma.
    const bool removable = where == "matcher.category_sigma" || path == "matcher.category_sigma";
    if (value.is_null() && removable) continue;
    if (def.is_object()) {
      checkKeys(value, def, where, source);
    } else if (def.is_number_integer() && value.is_number_float()) {
      throw Error(source, "parameter '" + where + "' should be an integer, got " + value.dump());
    } else if (def.is_number() != value.is_number() || def.is_boolean() != value.is_boolean() ||
               def.is_string() != value.is_string() || def.is_array() != value.is_array()) {
      throw Error(source, "parameter '" + where + "' should be " + std::string(def.type_name()) +
                              ", got " + value.type_name());
    }
  }
}

// Parameters held as float print as 0.05 rather than 0.05000000074505806: each value that is
// exactly a float becomes the shortest decimal that reads back as the same float.
void shortenFloats(nlohmann::json& j) {
  if (j.is_structured()) {
    for (auto& item : j) shortenFloats(item);
    return;
  }
  if (!j.is_number_float()) return;
  const double v = j.get<double>();
  const auto f = static_cast<float>(v);
  if (static_cast<double>(f) != v) return;
  char text[32];
  for (int digits = 6; digits <= 9; ++digits) {
    std::snprintf(text, sizeof text, "%.*g", digits, v);
    if (std::strtof(text, nullptr) == f) break;
  }
  j = std::strtod(text, nullptr);
}

// The valid range of every numeric parameter (docs/reliability.md "Parameter ranges"). Bounds are
// what the algorithm can run with in bounded time and memory, not what is sensible: a threshold
// that is a share is [0, 1], an angle [0, 180] degrees, a count or size at least what the code
// needs and small enough that memory stays bounded (tracker.history 1e9 was a bad_alloc,
// segmenter.threads 100000 took 2.4 GB). A test checks that every parameter has an entry.
struct Range {
  const char* key;
  double min, max;
};
constexpr double kBig = 1e6;  // "no practical upper limit" for thresholds and floors
constexpr Range kRanges[] = {
    // segmenter (segmentation.hpp)
    {"segmenter.T", 0, 2},  // HSV-cone distances are in [0, 2]
    {"segmenter.k", 0, kBig},
    {"segmenter.A", 0, 2},
    {"segmenter.D", 0, kBig},
    {"segmenter.depth_threshold", 1e-6, 100},
    {"segmenter.depth_noise_coeff", 0, 100},
    {"segmenter.depth_threshold_min", 0, 100},
    {"segmenter.hsv_bins", 2, 1 << 20},
    {"segmenter.threads", 1, 256},
    {"segmenter.block", 1, 2},
    {"segmenter.border_band_min_valid", 0, 1},
    {"segmenter.border_band_max_share", 0, 0.5},
    {"segmenter.fill_gap", 0, 64},
    {"segmenter.crease_deg", 0, 180},
    {"segmenter.normal_radius", 1, 32},
    {"segmenter.merge_k", 0, kBig},
    {"segmenter.merge_edge_veto", 0, 2},
    {"segmenter.merge_edge_min_width", 0, 1000},
    {"segmenter.merge_enclosure_share", 0, 1},
    {"segmenter.merge_edge_contrast", 0, 2},
    {"segmenter.merge_edge_step_share", 0, 1},
    {"segmenter.merge_plane_coeff", 0, 100},
    {"segmenter.merge_plane_min", 0, 100},
    {"segmenter.merge_normal_deg", 0, 180},
    {"segmenter.merge_boundary", 0, 2},
    {"segmenter.merge_max_cut", 0, 1},
    {"segmenter.merge_prior_same", 0, 100},
    {"segmenter.merge_prior_different", 0, 0.99},
    // features (features.hpp)
    {"features.min_abs_cos", 0, 1},
    {"features.world_up", -kBig, kBig},  // any length: normalised
    {"features.floor_height", -kBig, kBig},
    // tracker (tracking.hpp)
    {"tracker.cell_size", 1, 1024},
    {"tracker.history", 1, 1000},  // M frames of votes per particle: memory is M x particles
    {"tracker.alpha", 0, 1},
    {"tracker.beta", 0, kBig},
    {"tracker.tau", 0, 1},
    {"tracker.min_lifetime", 0, kBig},
    {"tracker.new_id_below", 0, 1},
    {"tracker.seed", 0, 4294967295.0},
    {"tracker.floor_length", 0, kBig},
    {"tracker.floor_width", 0, kBig},
    {"tracker.floor_area", 0, kBig},
    {"tracker.floor_flatness", 0, kBig},
    {"tracker.floor_elongation", 0, kBig},
    {"tracker.floor_hue", 0, kBig},
    {"tracker.floor_sat", 0, kBig},
    {"tracker.floor_val", 0, kBig},
    {"tracker.floor_centroid", 0, kBig},
    {"tracker.floor_normal", 0, kBig},
    {"tracker.depth_tolerance", 0, 100},
    {"tracker.depth_tolerance_quadratic", 0, 100},
    // motion (motion.hpp)
    {"motion.odometry_width", 16, 4096},
    {"motion.odometry_iterations", 0, 1000},  // each pyramid level's
    {"motion.odometry_min_depth", 0, 100},
    {"motion.odometry_max_depth", 0, 100},
    {"motion.odometry_max_depth_diff", 0, 100},
    {"motion.odometry_points_part", 0, 1},
    {"motion.odometry_max_translation", 0, 1000},
    {"motion.odometry_max_rotation", 0, 180},
    // matcher (objects.hpp); matcher.category_sigma.NAME.* use matcher.sigma.*
    {"matcher.segment_match_threshold", 0, 1},
    {"matcher.edge_match_threshold", 0, 1},
    {"matcher.same_object_fraction", 0, 100},
    {"matcher.crease_max_normal_dot", 0, 1},
    {"matcher.crease_tolerance", 0, 10},
    {"matcher.face_max_length_ratio", 0, kBig},
    {"matcher.face_max_flatness", 0, 1},
    {"matcher.rim_min_normal_dot", 0, 1},
    {"matcher.rim_max_pixel_ratio", 0, kBig},
    {"matcher.rim_box_slack", 0, 100000},
    {"matcher.part_max_steps", 0, 1000},
    {"matcher.part_reach_fraction", 0, 100},
    {"matcher.part_max_pixel_ratio", 0, kBig},
    {"matcher.border_memory_frames", 0, 10000},
    {"matcher.border_min_sightings", 0, 10000},
    {"matcher.border_min_area_fraction", 0, 1},
    {"matcher.occluded_min_share", 0, 1},
    {"matcher.sigma.sigma_scale", 0, kBig},
    {"matcher.sigma.length_floor", 0, kBig},
    {"matcher.sigma.width_floor", 0, kBig},
    {"matcher.sigma.area_floor", 0, kBig},
    {"matcher.sigma.size_relative_floor", 0, kBig},
    {"matcher.sigma.flatness_floor", 0, kBig},
    {"matcher.sigma.elongation_floor", 0, kBig},
    {"matcher.sigma.hue_floor", 0, kBig},
    {"matcher.sigma.sat_floor", 0, kBig},
    {"matcher.sigma.val_floor", 0, kBig},
    {"matcher.sigma.distance_floor", 0, kBig},
    {"matcher.sigma.distance_relative_floor", 0, kBig},
    {"matcher.sigma.normal_dot_floor", 0, kBig},
    {"matcher.sigma.height_floor", 0, kBig},
    {"matcher.sigma.height_length_share", 0, kBig},
    {"matcher.sigma.tilt_floor", 0, 90},
    // learner (objects.hpp)
    {"learner.select_min_fraction", 0, 1},
    {"learner.max_warmup_frames", 0, kBig},
    {"learner.reassociate_min_score", 0, 1},
    {"learner.reassociate_max_motion", 0, 1000},
    {"learner.max_missing_frames", 0, kBig},
    {"learner.max_missing_seconds", 0, 3600},
    {"learner.max_samples", 0, 1e12},
    // object_map (object_map.hpp)
    {"object_map.merge_radius", 0, 1000},
    {"object_map.min_sightings", 1, 1e9},
    {"object_map.picture_size", 200, 8192},  // px: 1e6 would be a terabyte picture
    // label_learning (learning.hpp)
    {"label_learning.min_segment_width", 0, 1000},
    {"label_learning.border_margin", 0, 10000},
    {"label_learning.min_area_fraction", 0, 1},
    {"label_learning.min_depth_fraction", 0, 1},
    {"label_learning.min_segment_share", 0, 1},
    {"label_learning.max_segments", 1, 1000},
    {"label_learning.max_area_spread", 0, 1000},
    {"label_learning.restart_gap", 0, kBig},
    {"label_learning.min_samples", 0, 1e12},
    {"label_learning.min_selected_share", 0, 1},
    {"label_learning.max_frames", 0, 1e9},
    {"label_learning.max_templates", 0, 1000},  // 0 = one per object, no cap
    // synth (synth.hpp): camera, sensor model, paths
    {"synth.fx", 1, 1e5},
    {"synth.fy", 1, 1e5},
    {"synth.cx", -1e5, 1e5},
    {"synth.cy", -1e5, 1e5},
    {"synth.width", 16, 8192},
    {"synth.height", 16, 8192},
    {"synth.sensor.noise_a", 0, 10},
    {"synth.sensor.noise_b", 0, 10},
    {"synth.sensor.noise_z0", 0, 100},
    {"synth.sensor.noise_angle", 0, 10},
    {"synth.sensor.disparity_step", 0, 100},
    {"synth.sensor.disparity_focal", 1, 1e5},
    {"synth.sensor.disparity_baseline", 0, 10},
    {"synth.sensor.min_range", 0, 1000},
    {"synth.sensor.max_range", 0, 1000},
    {"synth.sensor.max_incidence_deg", 0, 90},
    {"synth.sensor.dark_dropout", 0, 1},
    {"synth.sensor.shiny_dropout", 0, 1},
    {"synth.sensor.shiny_mirror_deg", 0, 90},
    {"synth.sensor.projector_offset", 0, 10},
    {"synth.sensor.colour_read_sigma", 0, 255},
    {"synth.sensor.colour_shot_gain", 0, 100},
    {"synth.sensor.exposure_sigma", 0, 10},
    {"synth.sensor.exposure_period", 0, kBig},
    {"synth.path.fps", 1, 1000},
    {"synth.path.robot_speed", 0, 100},
    {"synth.path.height_min", -100, 100},
    {"synth.path.height_max", -100, 100},
    {"synth.path.pan_amplitude_deg", 0, 180},
    {"synth.path.pan_period", 0, kBig},
    {"synth.path.tilt_deg", -90, 90},
    {"synth.path.tilt_amplitude_deg", 0, 90},
    {"synth.path.tilt_period", 0, kBig},
    {"synth.path.handheld_speed", 0, 100},
    {"synth.path.handheld_wobble", 0, 100},
    {"synth.path.handheld_turn_deg", 0, 180},
    {"synth.path.orbit_period", 0, kBig},
};

// The key of kRanges that applies to the parameter at `path` (per-category sigmas share one).
std::string rangeKey(const std::string& path) {
  static const std::string category_sigma = "matcher.category_sigma.";
  if (path.compare(0, category_sigma.size(), category_sigma) != 0) return path;
  const std::size_t dot = path.find('.', category_sigma.size());
  return dot == std::string::npos ? path : "matcher.sigma" + path.substr(dot);
}

const Range* findRange(const std::string& key) {
  for (const Range& r : kRanges) {
    if (key == r.key) return &r;
  }
  return nullptr;
}

std::string numberText(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.10g", v);
  return text;
}

// Checks every numeric leaf of `j` (arrays element by element) against its range.
void checkRangesIn(const nlohmann::json& j, const std::string& path, const std::string& source) {
  if (j.is_object()) {
    for (const auto& [key, value] : j.items()) {
      checkRangesIn(value, path.empty() ? key : path + "." + key, source);
    }
    return;
  }
  if (j.is_array()) {
    for (const auto& value : j) checkRangesIn(value, path, source);
    return;
  }
  if (!j.is_number()) return;
  const double v = j.get<double>();
  const Range* r = findRange(rangeKey(path));
  if (r == nullptr) {
    if (!std::isfinite(v)) throw Error(source, "parameter '" + path + "' is not finite");
    return;
  }
  if (!(v >= r->min && v <= r->max)) {
    throw Error(source, "parameter '" + path + "' must be in [" + numberText(r->min) + ", " +
                            numberText(r->max) + "], got " + numberText(v));
  }
}

// `defaults` with an entry in matcher.category_sigma for every category `given` names that has
// none (a category the user taught): the global matcher.sigma, as given or by default, so that
// its fields can be set one by one like those of the built-in categories.
nlohmann::json withGivenCategories(const nlohmann::json& defaults, const nlohmann::json& given) {
  const auto matcher = given.find("matcher");
  if (matcher == given.end() || !matcher->is_object()) return defaults;
  const auto categories = matcher->find("category_sigma");
  if (categories == matcher->end() || !categories->is_object()) return defaults;
  nlohmann::json sigma = defaults.at("matcher").at("sigma");
  const auto given_sigma = matcher->find("sigma");
  if (given_sigma != matcher->end() && given_sigma->is_object()) sigma.merge_patch(*given_sigma);
  nlohmann::json out = defaults;
  nlohmann::json& known = out["matcher"]["category_sigma"];
  for (const auto& [name, value] : categories->items()) {
    if (!known.contains(name)) known[name] = sigma;
  }
  return out;
}

// Reads one stage's section when present; its missing keys keep their defaults.
template <class Params>
void readSection(const nlohmann::json& json, const char* key, Params& params) {
  if (json.contains(key)) json.at(key).get_to(params);
}

}  // namespace

// Each stage adds one line to each of the two functions below (its header declares
// to_json/from_json for its Params; see docs/architecture.md).
nlohmann::json configToJson([[maybe_unused]] const Config& config) {
  nlohmann::json j = nlohmann::json::object();
  j["segmenter"] = config.segmenter;
  j["features"] = config.features;
  j["tracker"] = config.tracker;
  j["motion"] = config.motion;
  j["synth"] = config.synth;
  j["matcher"] = config.matcher;
  j["learner"] = config.learner;
  j["object_map"] = config.object_map;
  j["label_learning"] = config.label_learning;
  shortenFloats(j);
  return j;
}

Config configFromJson(const nlohmann::json& given, const std::string& source, MapValues maps) {
  Config config;
  const nlohmann::json defaults = withGivenCategories(configToJson(config), given);
  checkKeys(given, defaults, "", source);
  // With `overlay` the given values are laid over the defaults key by key, so a value left out
  // keeps its default even inside the map: one field of one category's σ leaves the other
  // categories' tuned σ alone.
  nlohmann::json json = given;
  if (maps == MapValues::overlay) {
    json = defaults;
    json.merge_patch(given);
    if (given.contains("matcher") && given["matcher"].contains("category_sigma") &&
        given["matcher"]["category_sigma"].is_null()) {
      json["matcher"]["category_sigma"] = nlohmann::json::object();
    }
  }
  try {
    [[maybe_unused]] auto read = [&json](const char* key, auto& params) {
      readSection(json, key, params);
    };
    read("segmenter", config.segmenter);
    read("features", config.features);
    read("tracker", config.tracker);
    read("motion", config.motion);
    read("synth", config.synth);
    read("matcher", config.matcher);
    read("learner", config.learner);
    read("object_map", config.object_map);
    read("label_learning", config.label_learning);
  } catch (const nlohmann::json::exception& e) {
    throw Error(source, e.what());
  }
  checkParameterRanges(config, source);
  try {
    MotionEstimator check(config.motion);  // rejects unknown motion sources and odometry classes
  } catch (const Error& e) {
    throw Error(source, e.reason());
  }
  return config;
}

nlohmann::json parameterRanges() {
  nlohmann::json j = nlohmann::json::object();
  for (const Range& r : kRanges) j[r.key] = {r.min, r.max};
  return j;
}

void checkParameterRanges(const Config& config, const std::string& source) {
  checkRangesIn(configToJson(config), "", source);
}

Config loadConfig(const std::string& path) {
  if (path.empty()) return Config{};
  const std::string text = readInputFile(path, kMaxConfigBytes, "config file");
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(path, std::string("not valid JSON: ") + e.what());
  }
  return configFromJson(json, path);
}

}  // namespace segcat
