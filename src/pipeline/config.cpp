#include "segcat/config.hpp"

#include "segcat/core.hpp"

#include <cstdio>
#include <cstdlib>
#include <fstream>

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

Config configFromJson(const nlohmann::json& json, const std::string& source) {
  Config config;
  checkKeys(json, configToJson(config), "", source);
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
  try {
    MotionEstimator check(config.motion);  // rejects unknown motion sources and odometry classes
  } catch (const Error& e) {
    throw Error(source, e.reason());
  }
  return config;
}

Config loadConfig(const std::string& path) {
  if (path.empty()) return Config{};
  std::ifstream in(path);
  if (!in) throw Error(path, "cannot open config file");
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(path, std::string("not valid JSON: ") + e.what());
  }
  return configFromJson(json, path);
}

}  // namespace segcat
