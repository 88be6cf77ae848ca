// Every algorithm parameter of segcat in one place: `segcat config` prints it, `--config FILE`
// loads it.
#pragma once

#include "segcat/features.hpp"
#include "segcat/learning.hpp"
#include "segcat/motion.hpp"
#include "segcat/object_map.hpp"
#include "segcat/objects.hpp"
#include "segcat/segmentation.hpp"
#include "segcat/synth.hpp"
#include "segcat/tracking.hpp"

#include <nlohmann/json.hpp>

#include <string>

namespace segcat {

// One member per stage's Params struct (each with documented in-class defaults in its own header).
struct Config {
  SegmenterParams segmenter;
  synth::SynthParams synth;  // `segcat synth`: camera, sensor model, paths (docs/synth.md)
  FeatureParams features;
  TrackerParams tracker;
  MotionParams motion;         // motion.hpp: camera motion for the tracker's particles
  MatcherParams matcher;       // objects.hpp: Algorithm 2 thresholds and σ floors
  LearnerParams learner;       // objects.hpp: supervised learning from video
  ObjectMapParams object_map;  // object_map.hpp: fusing detections into a map (detect --map, map)
  LabelLearningParams label_learning;  // learning.hpp: learning from ground-truth labels
};

// All parameters with their current values, grouped by stage.
nlohmann::json configToJson(const Config& config);

// How configFromJson treats the map matcher.category_sigma.
enum class MapValues {
  overlay,  // a config file: each given category's given fields change; the rest keep defaults
  replace,  // a whole Config (Python's): the given map is the map, missing fields take the
            // struct's defaults
};

// Parameters from JSON: missing keys keep their defaults (with `overlay`, inside
// matcher.category_sigma too, per category and field; a category without a default σ starts from
// matcher.sigma; null removes a category's σ or all of them), unknown keys or wrong types are an
// Error naming `source` and the key.
Config configFromJson(const nlohmann::json& json, const std::string& source,
                      MapValues maps = MapValues::overlay);

// Reads a config file ("" gives the defaults); throws Error naming the file on any problem.
Config loadConfig(const std::string& path);

// The valid range [min, max] of every numeric parameter, by its key in configToJson()
// ("segmenter.k"; the per-category matcher sigmas share matcher.sigma's): {"segmenter.k": [0, 1e6],
// ...}. `segcat config --ranges` prints it; docs/reliability.md explains the choices.
nlohmann::json parameterRanges();

// Throws Error(source, "parameter 'P' must be in [min, max], got V") for the first parameter of
// `config` outside its range (or NaN); configFromJson() calls it, so does every command that sets
// a parameter from a flag.
void checkParameterRanges(const Config& config, const std::string& source);

}  // namespace segcat
